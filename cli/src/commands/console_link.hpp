// `spacemind run --console`: the ground console beside an episode, and the episode's start
// through it (so that its recording holds the episode from the first step).
#pragma once

#include <sys/types.h>

#include <atomic>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace sm::cli {

// sm-ground console on the episode's domain, recording into <out>/recording/; prints its URL (with
// the command token) once it serves. -1 when it does not start within 20 s (its log says why).
pid_t start_console(const std::string& self_exe, int domain, const std::filesystem::path& out, const std::string& port,
                    std::string* url_out);

// The episode starts only once the console has seen the heartbeats of the components that fly it
// (active), then through a command via the console, as an operator would send it. False and *why
// when it cannot; stop ends the waiting.
bool start_through_console(const std::string& url, const std::vector<std::string>& components, const std::string& starter, double timeout_s,
                           const std::atomic<bool>& stop, std::string* why);

// The console's URL, as it writes it: http://HOST:PORT/#token=TOKEN.
struct ConsoleAddress {
  std::string host;
  int port = 0;
  std::string token;
};
std::optional<ConsoleAddress> console_address(const std::string& url);

}  // namespace sm::cli
