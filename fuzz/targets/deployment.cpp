// The deployment XML loader and ${...} substitution (cli/src/launch/deployment.cpp). Each input is
// written as a deployment file into a private folder that also holds copies of the shipped
// deployment files, so extends="episode.xml" finds its base; a name outside that folder is not
// tried (extends resolves against the file's folder: an input naming another folder, /dev/stdin
// say, is skipped). Component types are those the shipped files use, with the params they set.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include "deployment.hpp"
#include "spacemind/core/registry.hpp"

namespace {

struct FakeType {
  const char* type;
  std::vector<const char*> params;
};
// From deployment/*.xml and tests/data/*.xml: every component type and the params set on it; each
// also takes the names of <defaults> (kDefaults).
const std::vector<const char*> kDefaults = {"base_url",  "condition",    "episode_dir", "model", "model_id", "observation_timeout_s",
                                            "satellite", "tool_profile", "trace_dir"};
const std::vector<FakeType> kTypes = {
    {"agent.Agent",
     {"auto_start", "episode_id", "learned_workspace", "max_steps", "max_wall_s", "mode", "route", "task", "tool_timeout_s"}},
    {"control.Control",
     {"approval", "approval_timeout_s", "completion", "degrees_of_freedom", "delta_v_budget", "dynamics", "keep_out_m", "max_rotation_deg",
      "max_translation_m"}},
    {"demo.FrameCounter", {"redis_port"}},
    {"demo.FramePublisher", {"height", "rate_hz", "width"}},
    {"demo.SensorLogger", {}},
    {"evolution.Evolution", {"mode", "task", "workspace"}},
    {"gateway.Redis", {"key_prefix", "redis_host", "redis_password_env", "redis_password_file", "redis_port"}},
    {"gateway.Ros2", {"angular_degps", "camera_format", "camera_topic", "cmd_vel_topic", "linear_mps", "scan_topic", "settle_s"}},
    {"health.Monitor", {"watch"}},
    {"knowledge.Knowledge", {"enabled"}},
    {"memory.Memory", {"enabled", "memory_steps", "summary"}},
    {"perception.Perception", {"hfov_deg"}},
    {"referee.Referee", {"anomaly", "judge", "verdict"}},
    {"skill_gateway.Gateway", {}},
    {"tools.Tools", {"call_timeout_s"}},
};

std::string& fuzz_dir() {
  static std::string dir;
  return dir;
}

void setup() {
  namespace fs = std::filesystem;
  char tmpl[] = "/tmp/sm-fuzz-deployment-XXXXXX";
  const char* made = mkdtemp(tmpl);
  if (!made) std::abort();
  fuzz_dir() = made;
  for (const auto& e : fs::directory_iterator(fs::path(SM_FUZZ_SOURCE_DIR) / "deployment"))
    if (e.path().extension() == ".xml") fs::copy_file(e.path(), fs::path(made) / e.path().filename());
  for (const auto& t : kTypes) {
    sm::ComponentInfo info;
    info.type = t.type;
    info.description = "fuzz stand-in";
    for (const auto* list : {&kDefaults, &t.params})
      for (const char* p : *list) info.params.push_back(sm::ParamSpec::String(p, "", "fuzz"));
    sm::Registry::instance().add(std::move(info), nullptr);
  }
}

// Every extends="..." names a file of the fuzz folder only: no '/', no "..", no entity that could
// spell them.
bool extends_stays_inside(const std::string& text) {
  auto space = [](char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r'; };
  for (std::size_t at = text.find("extends"); at != std::string::npos; at = text.find("extends", at + 1)) {
    std::size_t i = at + 7;
    while (i < text.size() && space(text[i])) ++i;
    if (i >= text.size() || text[i] != '=') continue;
    ++i;
    while (i < text.size() && space(text[i])) ++i;
    if (i >= text.size() || (text[i] != '"' && text[i] != '\'')) continue;
    const std::size_t end = text.find(text[i], i + 1);
    const std::string value = text.substr(i + 1, end == std::string::npos ? std::string::npos : end - i - 1);
    if (value.find('/') != std::string::npos || value.find("..") != std::string::npos || value.find('&') != std::string::npos ||
        value.find('\\') != std::string::npos)
      return false;
  }
  return true;
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  setup();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  if (!extends_stays_inside(text)) return 0;
  const std::string file = fuzz_dir() + "/fuzz-input.xml";
  {
    std::ofstream out(file, std::ios::binary | std::ios::trunc);
    out << text;
  }
  // Overrides as the CLI passes them (one known, one unknown name).
  const std::map<std::string, std::string> overrides =
      size & 1 ? std::map<std::string, std::string>{{"task", "${redis.port}"}} : std::map<std::string, std::string>{};
  const sm::LoadResult r = sm::load_deployment(file, sm::Registry::instance(), overrides);
  (void)r.report();
  if (r.ok()) {
    const auto vars = sm::service_vars(*r.deployment, {}, "/fuzz/bin");
    for (const auto& p : r.deployment->processes)
      for (const auto& c : p.components)
        for (const auto& kv : c.params) {
          std::string unknown;
          (void)sm::substitute(kv.second, vars, &unknown);
        }
  }
  // substitute() alone, on the raw text, with the placeholder service variables.
  std::string unknown;
  (void)sm::substitute(text, {{"redis.port", "6379"}, {"redis.host", "127.0.0.1"}, {"arg.task", "${arg.task}"}}, &unknown);
  return 0;
}
