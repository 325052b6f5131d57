// What the console shows, built from the samples the capture takes: components and their health,
// the event log, the current episode (steps, route, learned skills, verdict, mutations), control's
// ledger, the latest camera frame and LiDAR scan, the commands sent from the ground with their acks,
// and (only when asked) the referee's truth. Every change is also an SSE event for the browser.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "capture.hpp"

namespace sm::ground {

struct SseEvent {
  std::uint64_t id;
  std::string name;
  std::string data;  // JSON
};

struct ConsoleOptions {
  int domain = 0;
  std::string recording;        // the recorder's folder, shown on the system page ("" when not recording)
  bool campaign = false;        // a campaign database is attached (/api/campaign)
  double silent_after_s = 3.0;  // a component whose heartbeat is older is shown SILENT
  double command_timeout_s = 5.0;
  std::string requester;  // the Command.requester of this console's commands
};

class ConsoleState {
 public:
  explicit ConsoleState(ConsoleOptions options);

  void on_sample(const CapturedSample& s);  // the capture's thread
  nlohmann::json snapshot(bool truth) const;
  // The latest camera frame as an image file (PNG, or JPEG as it came); false when there is none.
  bool frame(std::string& content_type, std::string& bytes) const;

  // Commands this console sends: registered before the send, acked from sm/hk/command/reply.
  void command_sent(std::uint64_t correlation_id, const std::string& target, const std::string& name, const nlohmann::json& args,
                    const std::string& origin);
  void command_failed(std::uint64_t correlation_id, const std::string& why);
  void expire_commands();  // pending past the timeout -> "timeout" (call often)
  // The link to the vehicle: when no component's heartbeat has come for silent_after_s, a gap opens
  // (from the last heartbeat; "link" SSE event and a console event); the next heartbeat closes it.
  // Samples written during it (source stamp from its start to its end) that come after it was seen
  // are counted per topic as caught up: what DDS durability kept (step records, verdicts) comes
  // late, the rest is lost. Call often.
  void watch_link();
  std::optional<nlohmann::json> command(std::uint64_t correlation_id) const;

  // SSE: the events after `after`, waiting up to `wait` for one; the oldest kept are 4096 back.
  std::vector<SseEvent> events_after(std::uint64_t after, std::chrono::milliseconds wait) const;
  std::uint64_t last_event_id() const;
  void publish(const std::string& name, const nlohmann::json& data);  // also used by replay's reset

  void reset_episode();  // forgets the episode (a replay restarting)

 private:
  struct Component {
    nlohmann::json last;                                  // the heartbeat as JSON (null until the first)
    nlohmann::json telemetry = nlohmann::json::object();  // name -> latest point
    std::chrono::steady_clock::time_point seen;
    long pid = 0;
    int restarts = 0;
  };
  struct Episode {
    nlohmann::json header = nlohmann::json::object();
    std::map<std::uint32_t, nlohmann::json> steps;
    nlohmann::json verdict;
    nlohmann::json route;
    std::vector<nlohmann::json> mutations;
  };
  struct Frame {
    std::string encoding, name, bytes;
    std::uint32_t width = 0, height = 0, step = 0;
    std::uint64_t stamp_ns = 0, seq = 0;
    mutable std::mutex png_mu;  // a raw frame is encoded once, by the first page that asks for it
    mutable std::string png;
  };
  struct Command {
    nlohmann::json json;
    std::chrono::steady_clock::time_point sent;
  };
  struct Gap {
    std::uint64_t from_ns = 0;             // the last heartbeat before it (this host's clock)
    std::uint64_t detected_ns = 0;         // when the console saw it
    std::uint64_t to_ns = 0;               // the first heartbeat after it (0: still open)
    std::map<std::string, int> caught_up;  // topic -> samples written during the gap, received after it was seen
  };

  void on_heartbeat(const void* sample);
  void on_event(const void* sample);
  void on_telemetry(const void* sample);
  void on_status(const void* sample);
  void on_step(const void* sample);
  void on_route(const void* sample);
  void on_result(const void* sample);
  void on_mutation(const void* sample);
  void on_ledger(const void* sample);
  void on_image(const void* sample);
  void on_lidar(const void* sample);
  void on_truth(const void* sample);
  void on_ack(const void* sample);
  void on_approval(const void* sample);
  void on_stop(const void* sample);
  nlohmann::json operator_json() const;
  Episode* episode_for(const std::string& episode_id);  // nullptr for an empty id
  bool is_current(const Episode* e) const;
  nlohmann::json component_json(const Component& c, std::chrono::steady_clock::time_point now) const;
  nlohmann::json episode_json(const Episode& e, bool with_lists) const;
  nlohmann::json frame_json() const;
  nlohmann::json link_json() const;
  void console_event(const std::string& severity, const std::string& id, const std::string& message);
  void publish_locked(const std::string& name, const nlohmann::json& data);

  ConsoleOptions options_;
  mutable std::mutex mu_;
  mutable std::condition_variable cv_;
  std::map<std::string, Component> components_;
  std::deque<nlohmann::json> events_;
  std::map<std::string, Episode> episodes_;  // the last few, by id
  std::deque<std::string> order_;            // first seen first; the back is the current episode
  nlohmann::json ledger_, lidar_, truth_;
  std::shared_ptr<const Frame> frame_;  // shared: served (and encoded) outside mu_
  std::map<std::uint64_t, Command> commands_;
  std::vector<Gap> gaps_;  // the last kMaxGaps
  std::uint64_t last_heartbeat_ns_ = 0;
  std::chrono::steady_clock::time_point last_heartbeat_;
  // the operator in the loop: control's motions waiting for approval (and the last decisions), its
  // e-stop, and the episode the referee waits on for an operator verdict
  std::map<std::uint64_t, nlohmann::json> approvals_;  // command id -> the latest MotionApproval
  nlohmann::json estop_;
  std::string awaiting_verdict_;
  std::deque<SseEvent> sse_;
  std::uint64_t next_event_ = 1;
};

}  // namespace sm::ground
