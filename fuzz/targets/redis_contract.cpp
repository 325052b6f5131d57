// Every Redis payload parser of the contract (libs/redis contract.hpp). The first byte picks the
// parser, the rest is the payload, as a backend or the gateway would receive it. What parses is
// formatted again and must parse again (what one side writes, the other side reads).
#include <cstddef>
#include <cstdint>
#include <string>

#include "spacemind/redis/contract.hpp"

namespace c = sm::contract;

namespace {
// Stops the fuzzer: a value the contract formatted that it cannot read back.
void must(bool ok) {
  if (!ok) __builtin_trap();
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const std::string payload(reinterpret_cast<const char*>(data) + 1, size - 1);
  std::string error;
  switch (data[0] % 10) {
    case 0: (void)c::parse_stamp(payload); break;
    case 1:
      if (auto p = c::parse_pose_change(payload, &error)) must(c::parse_pose_change(c::pose_change_message(*p), &error).has_value());
      break;
    case 2:
      if (auto p = c::parse_pose(payload, &error)) must(c::parse_pose(c::pose_message(*p), &error).has_value());
      break;
    case 3: (void)c::parse_exposure(payload, &error); break;
    case 4:
      if (auto s = c::parse_stop(payload, &error)) must(c::parse_stop(c::stop_message(*s), &error).has_value());
      break;
    case 5:
      if (auto m = c::parse_image_message(payload, &error))
        must(c::parse_image_message(c::image_message(m->name, m->stamp_ns, m->width, m->height, m->png), &error).has_value());
      break;
    case 6:
      if (auto m = c::parse_lidar_message(payload, &error)) (void)c::lidar_message(*m);
      break;
    case 7:
      if (auto t = c::parse_pose_truth(payload, &error)) {
        (void)t->range();
        (void)c::pose_truth_message(*t);
      }
      break;
    case 8:
      if (auto r = c::parse_scene_reset(payload, &error)) must(c::parse_scene_reset(c::scene_reset_message(*r), &error).has_value());
      break;
    case 9:
      if (auto r = c::parse_scene_reset_reply(payload, &error))
        must(c::parse_scene_reset_reply(c::scene_reset_reply_message(*r), &error).has_value());
      break;
  }
  return 0;
}
