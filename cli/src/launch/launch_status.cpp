#include "launch_status.hpp"

#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "spacemind/atomic_file.hpp"

namespace sm {

using nlohmann::json;

std::string launch_status_json(const LaunchStatus& s) {
  json children = json::array();
  for (const auto& c : s.children)
    children.push_back({{"name", c.name},
                        {"kind", c.kind},
                        {"state", c.state},
                        {"pid", c.pid},
                        {"exits", c.exits},
                        {"restarts", c.restarts},
                        {"last_exit", c.last_exit},
                        {"required", c.required},
                        {"killed_for", c.killed_for}});
  json peers = json::array();
  for (const auto& p : s.peers)
    peers.push_back({{"name", p.name}, {"address", p.address}, {"reachable", p.reachable}, {"rtt_ms", p.rtt_ms}});
  json ended = nullptr;
  if (s.ended_by)
    ended = {{"kind", s.ended_by->kind}, {"name", s.ended_by->name}, {"detail", s.ended_by->detail}, {"why", s.ended_by->why}};
  return json{{"schema", kLaunchStatusSchema},
              {"deployment", s.deployment},
              {"launcher_pid", s.launcher_pid},
              {"state", s.state},
              {"ended_by", ended},
              {"host", s.host},
              {"peers", peers},
              {"children", children}}
             .dump(2) +
         "\n";
}

bool write_launch_status(const std::string& path, const LaunchStatus& s, std::string* error) {
  return files::write_atomic(path, launch_status_json(s), error);
}

std::optional<LaunchStatus> read_launch_status(const std::string& path, std::string* error) {
  std::ifstream in(path);
  if (!in) {
    if (error) *error = path + ": no launcher status (was the deployment launched with --status?)";
    return std::nullopt;
  }
  std::stringstream text;
  text << in.rdbuf();
  const json j = json::parse(text.str(), nullptr, false);
  if (!j.is_object() || j.value("schema", "") != kLaunchStatusSchema) {
    if (error) *error = path + ": not a launcher status of schema " + kLaunchStatusSchema;
    return std::nullopt;
  }
  try {
    LaunchStatus s;
    s.deployment = j.value("deployment", "");
    s.launcher_pid = j.value("launcher_pid", 0L);
    s.state = j.value("state", "");
    if (j.contains("ended_by") && j["ended_by"].is_object()) {
      const auto& e = j["ended_by"];
      s.ended_by = LaunchEnd{e.value("kind", ""), e.value("name", ""), e.value("detail", ""), e.value("why", "")};
    }
    for (const auto& c : j.value("children", json::array()))
      s.children.push_back({c.value("name", ""), c.value("kind", ""), c.value("state", ""), c.value("pid", 0L), c.value("exits", 0),
                            c.value("restarts", 0), c.value("last_exit", ""), c.value("required", true), c.value("killed_for", "")});
    s.host = j.value("host", "");
    for (const auto& p : j.value("peers", json::array()))
      s.peers.push_back({p.value("name", ""), p.value("address", ""), p.value("reachable", "unchecked"), p.value("rtt_ms", -1.0)});
    return s;
  } catch (const json::exception& e) {
    if (error) *error = path + ": " + e.what();
    return std::nullopt;
  }
}

std::optional<std::string> launch_failure_text(const LaunchStatus& s) {
  if (!s.ended_by) return std::nullopt;
  const LaunchEnd& e = *s.ended_by;
  if (e.kind == "service_failed")
    return "service " + e.name + " stopped unexpectedly (" + e.detail + "); the launcher stopped the deployment";
  if (e.kind == "process_failed")
    return "required process " + e.name + " failed (" + e.detail + "), " + e.why + "; the launcher stopped the deployment";
  if (e.kind == "start_failed") return "the deployment did not start: " + e.detail;
  if (e.kind == "invalid") return "the deployment was refused: " + e.detail;
  return std::nullopt;
}

}  // namespace sm
