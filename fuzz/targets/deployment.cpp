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
// From deployment/*.xml and tests/data/*.xml: every component type and the params set on it (and
// the names of <defaults>, which every type takes here).
const std::vector<FakeType> kTypes = {
    {"agent.Agent",
     {"auto_start", "base_url", "condition", "episode_dir", "episode_id", "learned_workspace", "max_steps", "max_wall_s", "mode", "model",
      "model_id", "observation_timeout_s", "route", "satellite", "task", "tool_profile", "tool_timeout_s", "trace_dir"}},
    {"control.Control",
     {"approval", "approval_timeout_s", "base_url", "completion", "condition", "degrees_of_freedom", "delta_v_budget", "dynamics",
      "episode_dir", "keep_out_m", "max_rotation_deg", "max_translation_m", "model", "model_id", "observation_timeout_s", "satellite",
      "tool_profile", "trace_dir"}},
    {"demo.FrameCounter",
     {"base_url", "condition", "episode_dir", "model", "model_id", "observation_timeout_s", "redis_port", "satellite", "tool_profile",
      "trace_dir"}},
    {"demo.FramePublisher",
     {"base_url", "condition", "episode_dir", "height", "model", "model_id", "observation_timeout_s", "rate_hz", "satellite",
      "tool_profile", "trace_dir", "width"}},
    {"demo.SensorLogger",
     {"base_url", "condition", "episode_dir", "model", "model_id", "observation_timeout_s", "satellite", "tool_profile", "trace_dir"}},
    {"evolution.Evolution",
     {"base_url", "condition", "episode_dir", "mode", "model", "model_id", "observation_timeout_s", "satellite", "task", "tool_profile",
      "trace_dir", "workspace"}},
    {"gateway.Redis",
     {"base_url", "condition", "episode_dir", "key_prefix", "model", "model_id", "observation_timeout_s", "redis_host",
      "redis_password_env", "redis_password_file", "redis_port", "satellite", "tool_profile", "trace_dir"}},
    {"gateway.Ros2",
     {"angular_degps", "base_url", "camera_format", "camera_topic", "cmd_vel_topic", "condition", "episode_dir", "linear_mps", "model",
      "model_id", "observation_timeout_s", "satellite", "scan_topic", "settle_s", "tool_profile", "trace_dir"}},
    {"health.Monitor",
     {"base_url", "condition", "episode_dir", "model", "model_id", "observation_timeout_s", "satellite", "tool_profile", "trace_dir",
      "watch"}},
    {"knowledge.Knowledge",
     {"base_url", "condition", "enabled", "episode_dir", "model", "model_id", "observation_timeout_s", "satellite", "tool_profile",
      "trace_dir"}},
    {"memory.Memory",
     {"base_url", "condition", "enabled", "episode_dir", "memory_steps", "model", "model_id", "observation_timeout_s", "satellite",
      "summary", "tool_profile", "trace_dir"}},
    {"perception.Perception",
     {"base_url", "condition", "episode_dir", "hfov_deg", "model", "model_id", "observation_timeout_s", "satellite", "tool_profile",
      "trace_dir"}},
    {"referee.Referee",
     {"anomaly", "base_url", "condition", "episode_dir", "judge", "model", "model_id", "observation_timeout_s", "satellite", "tool_profile",
      "trace_dir", "verdict"}},
    {"skill_gateway.Gateway",
     {"base_url", "condition", "episode_dir", "model", "model_id", "observation_timeout_s", "satellite", "tool_profile", "trace_dir"}},
    {"tools.Tools",
     {"base_url", "call_timeout_s", "condition", "episode_dir", "model", "model_id", "observation_timeout_s", "satellite", "tool_profile",
      "trace_dir"}},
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
    for (const char* p : t.params) info.params.push_back(sm::ParamSpec::String(p, "", "fuzz"));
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
