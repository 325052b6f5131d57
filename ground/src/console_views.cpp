// The console's views: what a page reads of the state the samples wrote (console_state.cpp): the
// snapshot, its components, the current episode and the latest camera frame as an image.
#include "console_state.hpp"
#include "spacemind/codec/png.hpp"
#include "spacemind/core/topics.hpp"

namespace sm::ground {

using nlohmann::json;

json ConsoleState::component_json(const Component& c, std::chrono::steady_clock::time_point now) const {
  json j = c.last;
  j["telemetry"] = c.telemetry;
  const double age = std::chrono::duration<double>(now - c.seen).count();
  j["heartbeat_age_s"] = age;
  j["silent"] = age > options_.silent_after_s;
  j["restarts"] = c.restarts;
  return j;
}

json ConsoleState::episode_json(const Episode& e, bool with_lists) const {
  json j = e.header;
  j["route"] = e.route.is_null() ? json(nullptr) : e.route;
  j["verdict"] = e.verdict.is_null() ? json(nullptr) : e.verdict;
  if (with_lists) {
    json steps = json::array();
    for (const auto& [n, s] : e.steps) steps.push_back(s);
    j["steps"] = steps;
    j["mutations"] = e.mutations;
  }
  return j;
}

json ConsoleState::frame_json() const {
  if (!frame_) return nullptr;
  return {{"seq", frame_->seq},       {"stamp_ns", frame_->stamp_ns}, {"width", frame_->width},
          {"height", frame_->height}, {"encoding", frame_->encoding}, {"name", frame_->name}};
}

json ConsoleState::snapshot(bool truth) const {
  std::lock_guard<std::mutex> lock(mu_);
  const auto now = std::chrono::steady_clock::now();
  json components = json::array();
  for (const auto& [name, c] : components_)
    if (!c.last.is_null()) components.push_back(component_json(c, now));  // telemetry alone: no heartbeat yet
  json commands = json::array();
  for (const auto& [id, c] : commands_) commands.push_back(c.json);
  json j = {{"ground",
             {{"domain", options_.domain},
              {"vendor", "Cyclone DDS"},
              {"now_ns", wall_ns()},
              {"recording", options_.recording.empty() ? json(nullptr) : json(options_.recording)},
              {"campaign", options_.campaign},
              {"commands_enabled", true}}},
            {"components", components},
            {"events", json(std::vector<json>(events_.begin(), events_.end()))},
            {"episode", order_.empty() ? json(nullptr) : episode_json(episodes_.at(order_.back()), true)},
            {"ledger", ledger_.is_null() ? json(nullptr) : ledger_},
            {"frame", frame_json()},
            {"lidar", lidar_.is_null() ? json(nullptr) : lidar_},
            {"commands", commands},
            {"operator", operator_json()},
            {"link", link_json()}};
  if (truth) j["truth"] = truth_.is_null() ? json(nullptr) : truth_;
  return j;
}

// The link to the vehicle: up (heartbeats coming), down (a gap is open) or unknown (none heard yet),
// and the gaps with what came late from each.
json ConsoleState::link_json() const {
  json gaps = json::array();
  for (const Gap& g : gaps_) {
    json j = {{"from_ns", g.from_ns}, {"detected_ns", g.detected_ns}, {"caught_up", g.caught_up}};
    j["to_ns"] = g.to_ns ? json(g.to_ns) : json(nullptr);
    j["duration_s"] = g.to_ns ? json((g.to_ns - g.from_ns) / 1e9) : json(nullptr);
    gaps.push_back(j);
  }
  const char* state = last_heartbeat_ns_ == 0 ? "unknown" : (!gaps_.empty() && gaps_.back().to_ns == 0) ? "down" : "up";
  return {{"state", state}, {"gaps", gaps}};
}

// Outside mu_: the capture thread never waits for a page's copy or a PNG encode.
bool ConsoleState::frame(std::string& content_type, std::string& bytes) const {
  std::shared_ptr<const Frame> latest;
  {
    std::lock_guard<std::mutex> lock(mu_);
    latest = frame_;
  }
  if (!latest) return false;
  const Frame& f = *latest;
  if (f.encoding == "png" || f.encoding == "jpeg") {
    content_type = f.encoding == "png" ? "image/png" : "image/jpeg";
    bytes = f.bytes;
    return true;
  }
  const int channels = f.encoding == "mono8" ? 1 : f.encoding == "rgb8" ? 3 : f.encoding == "rgba8" ? 4 : 0;
  if (channels == 0 || f.step != f.width * static_cast<std::uint32_t>(channels) ||
      f.bytes.size() < static_cast<std::size_t>(f.step) * f.height)
    return false;  // bgr and padded rows are not shown
  std::lock_guard<std::mutex> lock(f.png_mu);
  if (f.png.empty()) {
    const auto png = codec::encode_png(reinterpret_cast<const std::uint8_t*>(f.bytes.data()), static_cast<int>(f.width),
                                       static_cast<int>(f.height), channels);
    f.png.assign(png.begin(), png.end());
  }
  content_type = "image/png";
  bytes = f.png;
  return true;
}

}  // namespace sm::ground
