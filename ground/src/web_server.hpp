// The console's HTTP server (cpp-httplib): the page and its scripts (embedded), the state as JSON,
// live updates as server-sent events, the latest camera frame, the campaign database, and commands.
// Binds 127.0.0.1 by default; reading needs nothing, commanding needs the token (Bearer), and a
// command from another origin is refused.
#pragma once

#include <memory>
#include <string>

#include "commander.hpp"
#include "console_state.hpp"

namespace sm::ground {

struct WebOptions {
  std::string bind = "127.0.0.1";
  int port = 0;              // 0: any free port
  std::string token;         // required for POST /api/command
  std::string campaign_dir;  // a campaign's output folder (results.sqlite), or empty
};

class WebServer {
 public:
  // commander may be null (a console over a replay can still command whatever listens).
  WebServer(WebOptions options, ConsoleState& state, Commander* commander);
  ~WebServer();
  int start();  // binds and serves on its own thread; returns the port; throws std::runtime_error
  void stop();
  std::string url() const;  // http://HOST:PORT/ (the token goes in the fragment: url() + "#token=...")

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// {"available": false} or the campaign's progress and groups, read from <dir>/results.sqlite.
nlohmann::json campaign_json(const std::string& dir);

}  // namespace sm::ground
