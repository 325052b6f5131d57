#include "commander.hpp"

#include "dds_entities.hpp"

#include <dds/dds.h>

#include <stdexcept>

#include "spacemind/core/topics.hpp"

extern "C" {
#include <smtypes_c/Housekeeping.h>
}

namespace sm::ground {

Commander::Commander(int participant, ConsoleState& state, std::string requester)
    : state_(state), requester_(std::move(requester)), next_id_(wall_ns() / 1000) {  // microseconds: never a flight CLI's small ids
  writer_ = make_writer(participant, &sm_Command_desc, std::string(topics::kCommandService) + "/request", bus::request_qos());
}

std::uint64_t Commander::send(const std::string& target, const std::string& name, const nlohmann::json& args, const std::string& origin) {
  if (target.empty()) throw std::invalid_argument("a command needs a target (a component name, or \"*\")");
  if (name.empty()) throw std::invalid_argument("a command needs a name");
  if (!args.is_object()) throw std::invalid_argument("a command's args must be a JSON object");
  const std::uint64_t id = next_id_++;
  const std::string args_text = args.dump();
  const std::string requester = requester_ + " (" + origin + ")";
  state_.command_sent(id, target, name, args, origin);
  sm_Command c{};
  c.header.stamp_ns = wall_ns();
  c.header.source = const_cast<char*>(requester_.c_str());
  c.header.seq = id;
  c.correlation_id = id;
  c.requester = const_cast<char*>(requester.c_str());
  c.target = const_cast<char*>(target.c_str());
  c.name = const_cast<char*>(name.c_str());
  c.args_json = const_cast<char*>(args_text.c_str());
  std::lock_guard<std::mutex> lock(mu_);
  const dds_return_t rc = dds_write(writer_, &c);
  if (rc < 0) state_.command_failed(id, std::string("not sent: ") + dds_strretcode(-rc));
  return id;
}

}  // namespace sm::ground
