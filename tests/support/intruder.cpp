// sm-intruder: what an attacker on the vehicle's network would try, for the security tests. It joins
// the domain with whatever identity its environment gives it (none; or SPACEMIND_SECURITY_DIR and
// SPACEMIND_SECURITY_ROLE: a valid certificate without the rights, or forged permissions), then for
// --seconds publishes motion commands (dx = --dx, a value no legitimate step uses), sends a shutdown
// command to every component, and reads camera frames. It prints one JSON line: what it managed.
//   sm-intruder --domain N [--seconds S] [--dx M]   (sm-intruder --help)
#include <chrono>
#include <cstdio>
#include <memory>
#include <string>
#include <thread>

#include <nlohmann/json.hpp>

#include "spacemind/cli.hpp"
#include "spacemind/core/bus.hpp"
#include "spacemind/core/topics.hpp"

int main(int argc, char** argv) {
  static const std::vector<sm::cli::Option> options = {
      sm::cli::Option::Int("domain", "N", "DDS domain", 0, 232, 0),
      sm::cli::Option::Number("seconds", "S", "how long to try", 0, 3600, 5, "s"),
      sm::cli::Option::Number("dx", "M", "the motion it sends (a step no policy takes)", -100, 100, 0.777, "m")};
  const auto parsed = sm::cli::parse(argc, argv, 1, options);
  if (!parsed.error.empty()) {
    std::fprintf(stderr, "sm-intruder: %s\n%s", parsed.error.c_str(), sm::cli::usage("sm-intruder", options).c_str());
    return 64;
  }
  if (parsed.help) return std::fputs(sm::cli::usage("sm-intruder", options).c_str(), stdout), 0;
  const int domain = static_cast<int>(parsed.integer("domain"));
  const double seconds = parsed.number("seconds"), dx = parsed.number("dx");
  nlohmann::json report = {{"joined", false}};
  std::unique_ptr<sm::bus::Participant> p;
  try {
    p = std::make_unique<sm::bus::Participant>(sm::bus::ParticipantOptions{domain, "intruder", ""});
    report["joined"] = true;
  } catch (const std::exception& e) {
    report["join_error"] = e.what();
    std::printf("%s\n", report.dump().c_str());
    return 0;
  }
  std::unique_ptr<sm::bus::Writer<sm::PoseChange>> motion;
  std::unique_ptr<sm::bus::Reader<sm::Image>> images;
  std::unique_ptr<sm::bus::Client<sm::Command, sm::CommandAck>> commands;
  try {
    motion = std::make_unique<sm::bus::Writer<sm::PoseChange>>(*p, sm::topics::kPoseChange, sm::bus::QosPreset::Command);
  } catch (const std::exception& e) { report["motion_writer_error"] = e.what(); }
  try {
    images = std::make_unique<sm::bus::Reader<sm::Image>>(*p, sm::topics::kImage, sm::bus::QosPreset::BulkImage);
  } catch (const std::exception& e) { report["image_reader_error"] = e.what(); }
  try {
    commands = std::make_unique<sm::bus::Client<sm::Command, sm::CommandAck>>(*p, sm::topics::kCommandService);
  } catch (const std::exception& e) { report["command_client_error"] = e.what(); }
  int written = 0, acks = 0, frames = 0;
  std::size_t matched = 0;
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (std::chrono::steady_clock::now() < until) {
    if (motion) {
      sm::PoseChange c;
      c.command_id(900000 + written);
      c.dx(dx);
      written += motion->write(c) ? 1 : 0;
      matched = std::max(matched, motion->matched());
    }
    if (commands) {
      sm::Command c;
      c.target("*");
      c.name("shutdown");
      c.args_json("{}");
      acks += commands->call(c, std::chrono::milliseconds(300)) ? 1 : 0;
    }
    if (images)
      while (images->take()) ++frames;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));  // the attack's own pace, not a synchronisation
  }
  report["motions_written"] = written;
  report["motion_readers_matched"] = matched;
  report["command_acks"] = acks;
  report["images_received"] = frames;
  std::printf("%s\n", report.dump().c_str());
  std::fflush(stdout);
  return 0;
}
