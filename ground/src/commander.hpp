// Commands from the ground: a Command sample on sm/hk/command/request (the flight components'
// built-in command service), registered with the console first so its ack (or its timeout) shows.
#pragma once

#include <atomic>
#include <cstdint>
#include <mutex>
#include <string>

#include <nlohmann/json.hpp>

#include "console_state.hpp"

namespace sm::ground {

class Commander {
 public:
  // participant: the capture's (Cyclone); requester: the Command.requester this console signs with.
  Commander(int participant, ConsoleState& state, std::string requester);
  // Sends one command; returns its correlation id. Throws std::invalid_argument for an empty target
  // or name, or args that are not a JSON object.
  std::uint64_t send(const std::string& target, const std::string& name, const nlohmann::json& args, const std::string& origin);

 private:
  int writer_ = 0;
  ConsoleState& state_;
  std::string requester_;
  std::atomic<std::uint64_t> next_id_;
  std::mutex mu_;
};

}  // namespace sm::ground
