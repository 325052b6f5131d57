#include "console_link.hpp"

#include <signal.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <set>
#include <thread>

#include <httplib.h>
#include <nlohmann/json.hpp>

#include "child_process.hpp"

namespace sm::cli {

namespace fs = std::filesystem;

std::optional<ConsoleAddress> console_address(const std::string& url) {
  static const std::string scheme = "http://", token = "/#token=";
  if (url.rfind(scheme, 0) != 0) return std::nullopt;
  const auto colon = url.find(':', scheme.size()), mark = url.find(token);
  if (colon == std::string::npos || mark == std::string::npos || mark < colon) return std::nullopt;
  ConsoleAddress a;
  a.host = url.substr(scheme.size(), colon - scheme.size());
  const std::string port = url.substr(colon + 1, mark - colon - 1);
  a.token = url.substr(mark + token.size());
  if (a.host.empty() || port.empty() || port.size() > 5 || port.find_first_not_of("0123456789") != std::string::npos || a.token.empty() ||
      a.token.find_first_not_of("0123456789abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ") != std::string::npos)
    return std::nullopt;
  a.port = std::stoi(port);
  if (a.port < 1 || a.port > 65535) return std::nullopt;
  return a;
}

pid_t start_console(const std::string& self_exe, int domain, const fs::path& out, const std::string& port, std::string* url_out) {
  const fs::path url_file = out / "console.url";
  const std::string exe = (fs::path(self_exe).parent_path() / "sm-ground").string();
  SpawnOptions so;
  so.log = (out / "console.log").string();
  so.parent_death_signal = SIGTERM;
  const pid_t pid = spawn({exe, "console", "--domain", std::to_string(domain), "--port", port, "--record", (out / "recording").string(),
                           "--url-file", url_file.string()},
                          so);
  const auto by = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  int status = 0;
  bool exited = pid < 0;
  while (!exited && !fs::exists(url_file) && std::chrono::steady_clock::now() < by) exited = wait_exit(pid, &status, 0.05);
  std::string url;
  if (std::ifstream in(url_file); in) std::getline(in, url);
  if (url.empty()) {
    std::fprintf(stderr, "spacemind run: the ground console did not start; see %s\n", so.log.c_str());
    if (!exited) stop_child(pid, 5);
    return -1;
  }
  std::printf("  console %s\n  recording %s (open it in Foxglove)\n", url.c_str(), (out / "recording").c_str());
  std::fflush(stdout);
  *url_out = url;
  return pid;
}

// With the console: the episode starts only once the console has seen the heartbeats of the
// components that fly it, so that its recording holds the episode from the start (discovery of a
// deployment's participants can take seconds on a loaded machine, and a short episode is over by
// then). The start is a command through the console, as an operator would send it.
bool start_through_console(const std::string& url, const std::vector<std::string>& components, const std::string& starter, double timeout_s,
                           const std::atomic<bool>& g_interrupted, std::string* why) {
  const auto address = console_address(url);
  if (!address) {
    *why = "cannot read the console's URL '" + url + "'";
    return false;
  }
  httplib::Client c(address->host, address->port);
  c.set_connection_timeout(2, 0);
  c.set_read_timeout(5, 0);
  const auto by = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  std::set<std::string> seen;
  while (seen.size() < components.size() && std::chrono::steady_clock::now() < by && !g_interrupted) {
    if (auto r = c.Get("/api/state"); r && r->status == 200) {
      const auto j = nlohmann::json::parse(r->body, nullptr, false);
      if (j.is_object())
        for (const auto& comp : j.value("components", nlohmann::json::array()))
          if (comp.value("state", "") == "ACTIVE" &&  // an episode starts only on active components
              std::find(components.begin(), components.end(), comp.value("name", "")) != components.end())
            seen.insert(comp.value("name", ""));
    }
    if (seen.size() < components.size()) std::this_thread::sleep_for(std::chrono::milliseconds(100));  // polling the console, bounded
  }
  if (seen.size() < components.size()) {
    *why = "the console had not seen every component of the episode within " + std::to_string(static_cast<long>(timeout_s)) + " s";
    return false;
  }
  // the start, until the agent acknowledges it (a command can reach a reader that matched late)
  const std::string body = nlohmann::json{{"target", starter}, {"name", "start_episode"}, {"args", nlohmann::json::object()}}.dump();
  std::string last = "no answer";
  for (int attempt = 0; attempt < 10 && !g_interrupted; ++attempt) {
    auto r = c.Post("/api/command", httplib::Headers{{"Authorization", "Bearer " + address->token}}, body, "application/json");
    if (!r || r->status != 202) {
      *why = "the console did not take the start command" + (r ? ": " + r->body : std::string());
      return false;
    }
    const auto id = nlohmann::json::parse(r->body, nullptr, false).value("correlation_id", 0ull);
    const auto answer_by = std::chrono::steady_clock::now() + std::chrono::seconds(10);  // the console times a command out after 5 s
    while (std::chrono::steady_clock::now() < answer_by && !g_interrupted) {
      std::this_thread::sleep_for(std::chrono::milliseconds(100));  // polling the console's command log, bounded
      auto s = c.Get(("/api/command/" + std::to_string(id)).c_str());
      if (!s || s->status != 200) continue;
      const auto j = nlohmann::json::parse(s->body, nullptr, false);
      const std::string status = j.is_object() ? j.value("status", "") : "";
      if (status == "pending") continue;
      last = status + (j.value("message", "").empty() ? "" : ": " + j.value("message", ""));
      if (status == "accepted" || j.value("message", "") == "an episode is running") return true;
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(500));  // back-off before asking again
  }
  *why = "the agent did not start the episode (" + last + ")";
  return false;
}

}  // namespace sm::cli
