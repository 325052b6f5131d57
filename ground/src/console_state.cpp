#include "console_state.hpp"

#include <cmath>

#include "enum_names.hpp"
#include "spacemind/core/topics.hpp"
#include "spacemind/record/episode_record.hpp"

extern "C" {
#include <smtypes_c/Agent.h>
#include <smtypes_c/Commands.h>
#include <smtypes_c/Housekeeping.h>
#include <smtypes_c/Sensors.h>
}

namespace sm::ground {

using nlohmann::json;

namespace {

constexpr std::size_t kMaxEvents = 500;
constexpr std::size_t kMaxSse = 4096;
constexpr std::size_t kKeptEpisodes = 8;  // the current one and the last few (late records still land)

std::string str(const char* s) { return s ? s : ""; }
json num(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

template <class Seq>
json strings(const Seq& seq) {
  json a = json::array();
  for (uint32_t i = 0; i < seq._length; ++i) a.push_back(str(seq._buffer[i]));
  return a;
}

// A JSON text from the flight side, parsed; kept as a string when it does not parse.
json parsed(const char* text) {
  const std::string s = str(text);
  if (s.empty()) return json::object();
  json j = json::parse(s, nullptr, false);
  return j.is_discarded() ? json(s) : j;
}

bool ended(const std::string& state) { return state == "SUCCEEDED" || state == "FAILED" || state == "ABORTED"; }

}  // namespace

ConsoleState::ConsoleState(ConsoleOptions options) : options_(std::move(options)) {}

void ConsoleState::on_sample(const CapturedSample& s) {
  const std::string& t = s.topic->name;
  const void* p = s.sample();
  if (!p) return;  // bytes that do not decode: recorded, not shown
  std::lock_guard<std::mutex> lock(mu_);
  if (!gaps_.empty()) {  // written while the link was down (after the last heartbeat before it), come late
    Gap& g = gaps_.back();
    if (s.source_ns >= g.from_ns && (g.to_ns == 0 || s.source_ns < g.to_ns) && s.receive_ns >= g.detected_ns) ++g.caught_up[t];
  }
  if (t == topics::kHeartbeat)
    on_heartbeat(p);
  else if (t == topics::kEvent)
    on_event(p);
  else if (t == topics::kEpisodeStatus)
    on_status(p);
  else if (t == topics::kStepRecord)
    on_step(p);
  else if (t == topics::kSkillRoute)
    on_route(p);
  else if (t == topics::kEpisodeResult)
    on_result(p);
  else if (t == topics::kMutationRecord)
    on_mutation(p);
  else if (t == topics::kDeltaVLedger)
    on_ledger(p);
  else if (t == topics::kImage)
    on_image(p);
  else if (t == topics::kLidar)
    on_lidar(p);
  else if (t == topics::kPoseTruth)
    on_truth(p);
  else if (t == topics::kTelemetry)
    on_telemetry(p);
  else if (t == std::string(topics::kCommandService) + "/reply")
    on_ack(p);
  else if (t == topics::kMotionApproval)
    on_approval(p);
  else if (t == topics::kMotionStop)
    on_stop(p);
}

void ConsoleState::on_approval(const void* sample) {
  const auto& m = *static_cast<const sm_MotionApproval*>(sample);
  approvals_[m.command_id] = {{"command_id", m.command_id},    {"state", str(m.state)},           {"summary", str(m.summary)},
                              {"timeout_s", num(m.timeout_s)}, {"decided_by", str(m.decided_by)}, {"reason", str(m.reason)},
                              {"stamp_ns", m.header.stamp_ns}};
  while (approvals_.size() > 16) approvals_.erase(approvals_.begin());  // the pending one is always the newest
  publish_locked("operator", operator_json());
}

void ConsoleState::on_stop(const void* sample) {
  const auto& m = *static_cast<const sm_MotionStop*>(sample);
  estop_ = {{"engaged", m.engaged},
            {"engagements", m.engagements},
            {"reason", str(m.reason)},
            {"cancelled_command_id", m.cancelled_command_id},
            {"stamp_ns", m.header.stamp_ns}};
  publish_locked("operator", operator_json());
}

json ConsoleState::operator_json() const {
  json pending = json::array(), decided = json::array();
  for (const auto& [id, a] : approvals_) (a["state"] == "pending" ? pending : decided).push_back(a);
  return {{"pending", pending},
          {"decided", decided},
          {"estop", estop_.is_null() ? json(nullptr) : estop_},
          {"awaiting_verdict", awaiting_verdict_.empty() ? json(nullptr) : json(awaiting_verdict_)}};
}

void ConsoleState::on_heartbeat(const void* sample) {
  const auto& h = *static_cast<const sm_Heartbeat*>(sample);
  const std::string name = str(h.header.source);
  Component& c = components_[name];
  if (c.pid != 0 && c.pid != h.pid) ++c.restarts;  // the launcher restarted its process
  c.pid = h.pid;
  c.seen = std::chrono::steady_clock::now();
  last_heartbeat_ = c.seen;
  last_heartbeat_ns_ = wall_ns();
  if (!gaps_.empty() && gaps_.back().to_ns == 0) {
    Gap& g = gaps_.back();
    g.to_ns = last_heartbeat_ns_;
    console_event("info", "link_restored",
                  "heard " + name + " again after " + std::to_string(static_cast<int>((g.to_ns - g.from_ns) / 1000000000ull)) +
                      " s without any heartbeat");
    publish_locked("link", link_json());
  }
  json counters = json::object();
  for (uint32_t i = 0; i < h.counters._length; ++i) counters[str(h.counters._buffer[i].name)] = h.counters._buffer[i].value;
  c.last = {{"name", name},
            {"type", str(h.component_type)},
            {"process", str(h.process)},
            {"pid", h.pid},
            {"state", component_state_name(h.state)},
            {"uptime_s", h.uptime_s},
            {"commands_accepted", h.commands_accepted},
            {"commands_rejected", h.commands_rejected},
            {"events_emitted", h.events_emitted},
            {"errors", h.errors},
            {"counters", counters},
            {"stamp_ns", h.header.stamp_ns}};
  publish_locked("heartbeat", component_json(c, c.seen));
}

// The latest value of each telemetry point, shown with its component (no event of its own: points
// can come at any rate; the component's next heartbeat carries them to the page).
void ConsoleState::on_telemetry(const void* sample) {
  const auto& tp = *static_cast<const sm_TelemetryPoint*>(sample);
  components_[str(tp.header.source)].telemetry[str(tp.name)] = {
      {"value", num(tp.value)}, {"unit", str(tp.unit)}, {"stamp_ns", tp.header.stamp_ns}};
}

void ConsoleState::on_event(const void* sample) {
  const auto& e = *static_cast<const sm_Event*>(sample);
  json j = {{"stamp_ns", e.header.stamp_ns}, {"source", str(e.header.source)}, {"severity", severity_name(e.severity)}, {"id", str(e.id)},
            {"message", str(e.message)},     {"subject", str(e.subject)}};
  events_.push_back(j);
  while (events_.size() > kMaxEvents) events_.pop_front();
  publish_locked("event", j);
  const std::string id = str(e.id);
  if (id == "awaiting_operator_verdict" || id == "episode_judged") {  // the referee waits for the operator, or no longer
    const std::string msg = str(e.message);
    const std::string episode = msg.substr(0, msg.find_first_of(" :"));
    if (id == "awaiting_operator_verdict")
      awaiting_verdict_ = episode;
    else if (episode == awaiting_verdict_)
      awaiting_verdict_.clear();
    publish_locked("operator", operator_json());
  }
}

// An id not seen before is a new episode and becomes the current one; a late sample of an earlier
// episode (a reflection's mutation, history re-delivered) updates that one without switching.
ConsoleState::Episode* ConsoleState::episode_for(const std::string& episode_id) {
  if (episode_id.empty()) return nullptr;
  auto it = episodes_.find(episode_id);
  if (it != episodes_.end()) return &it->second;
  Episode& e = episodes_[episode_id];
  e.header = {{"episode_id", episode_id}};
  order_.push_back(episode_id);
  while (order_.size() > kKeptEpisodes) {
    episodes_.erase(order_.front());
    order_.pop_front();
  }
  publish_locked("reset", json::object());
  return &e;
}

bool ConsoleState::is_current(const Episode* e) const { return e && !order_.empty() && &episodes_.at(order_.back()) == e; }

void ConsoleState::on_status(const void* sample) {
  const auto& s = *static_cast<const sm_EpisodeStatus*>(sample);
  Episode* e = episode_for(str(s.episode_id));
  if (!e) return;
  json& h = e->header;
  const std::string state = episode_state_name(s.state);
  // a late status never takes an ended episode back (transient-local history arrives in any order)
  if (h.contains("state") && ended(h["state"].get<std::string>()) && !ended(state)) return;
  h = {{"episode_id", str(s.episode_id)},
       {"task", str(s.task)},
       {"satellite", str(s.satellite)},
       {"mode", str(s.mode)},
       {"condition", str(s.condition)},
       {"state", state},
       {"step", s.step},
       {"failure", str(s.failure)},
       {"summary", parsed(s.summary_json)},
       {"delta_v_used", num(s.delta_v_used)},
       {"delta_v_unit", str(s.delta_v_unit)}};
  if (is_current(e)) publish_locked("episode", episode_json(*e, false));
}

void ConsoleState::on_step(const void* sample) {
  const auto& r = *static_cast<const sm_StepRecord*>(sample);
  Episode* e = episode_for(str(r.episode_id));
  if (!e) return;
  json j = {{"step", r.step},
            {"mode", str(r.mode)},
            {"tool", str(r.tool)},
            {"arguments", parsed(r.arguments_json)},
            {"result", str(r.result_text)},
            {"reasoning", str(r.reasoning)},
            {"tool_ok", r.tool_ok},
            {"range_m", num(r.range_m)},
            {"delta_v_used", num(r.delta_v_used)},
            {"delta_v_unit", str(r.delta_v_unit)},
            {"model_latency_s", num(r.model_latency_s)},
            {"stamp_ns", r.header.stamp_ns}};
  const bool fresh = e->steps.emplace(r.step, j).second;
  if (!fresh || !is_current(e)) return;  // the same record again (history of a reader that rejoined)
  j["episode_id"] = str(r.episode_id);
  publish_locked("step", j);
}

void ConsoleState::on_route(const void* sample) {
  const auto& r = *static_cast<const sm_SkillRoute*>(sample);
  Episode* e = episode_for(str(r.episode_id));
  if (!e) return;
  e->route = {{"task_skill", str(r.task_skill)},
              {"helper_skills", strings(r.helper_skills)},
              {"mode_skills", strings(r.mode_skills)},
              {"learned_skills", strings(r.learned_skills)},
              {"reason", str(r.reason)},
              {"fallback_used", r.fallback_used},
              {"tool_profile", str(r.tool_profile)},
              {"error", str(r.error)}};
  if (is_current(e)) publish_locked("episode", episode_json(*e, false));
}

void ConsoleState::on_result(const void* sample) {
  const auto& r = *static_cast<const sm_EpisodeResult*>(sample);
  Episode* e = episode_for(str(r.episode_id));
  if (!e) return;
  e->verdict = {{"success", r.success},
                {"failure", str(r.failure)},
                {"detail", str(r.detail)},
                {"steps", r.steps},
                {"final_surface_distance_m", num(r.final_surface_distance_m)},
                {"inspection_score", num(r.inspection_score)},
                {"delta_v_used", num(r.delta_v_used)},
                {"delta_v_unit", str(r.delta_v_unit)}};
  // the whole verdict, as the episode record's summary (libs/record: the same schema as summary.json)
  if (const auto summary = record::summary_from_json(json::parse(str(r.result_json), nullptr, false), nullptr))
    e->verdict["summary"] = record::to_json(*summary);
  json j = e->verdict;
  j["episode_id"] = str(r.episode_id);
  if (is_current(e)) publish_locked("verdict", j);
}

void ConsoleState::on_mutation(const void* sample) {
  const auto& m = *static_cast<const sm_MutationRecord*>(sample);
  Episode* e = episode_for(str(m.episode_id));
  if (!e) return;
  json j = {{"action", str(m.action)}, {"skill_name", str(m.skill_name)},   {"version", m.version}, {"parent", str(m.parent)},
            {"reason", str(m.reason)}, {"gate_result", str(m.gate_result)}, {"applied", m.applied}};
  e->mutations.push_back(j);
  j["episode_id"] = str(m.episode_id);
  if (is_current(e)) publish_locked("mutation", j);
}

void ConsoleState::on_ledger(const void* sample) {
  const auto& l = *static_cast<const sm_DeltaVLedger*>(sample);
  ledger_ = {{"used", num(l.used)}, {"unit", str(l.unit)}, {"budget", num(l.budget)}, {"motions", l.motions}};
  publish_locked("ledger", ledger_);
}

void ConsoleState::on_image(const void* sample) {
  const auto& img = *static_cast<const sm_Image*>(sample);
  auto f = std::make_shared<Frame>();
  f->encoding = str(img.encoding);
  f->name = str(img.name);
  f->width = img.width;
  f->height = img.height;
  f->step = img.step;
  f->stamp_ns = img.header.stamp_ns;
  f->seq = frame_ ? frame_->seq + 1 : 1;
  f->bytes.assign(reinterpret_cast<const char*>(img.data._buffer), img.data._length);
  frame_ = std::move(f);
  publish_locked("frame", frame_json());
}

void ConsoleState::on_lidar(const void* sample) {
  const auto& l = *static_cast<const sm_Lidar*>(sample);
  json points = json::array();
  for (uint32_t i = 0; i + 2 < l.xyz._length; i += 3) points.push_back({l.xyz._buffer[i], l.xyz._buffer[i + 1]});
  lidar_ = {{"stamp_ns", l.header.stamp_ns}, {"points", points}, {"total_points", l.total_points}};
  publish_locked("lidar", lidar_);
}

void ConsoleState::on_truth(const void* sample) {
  const auto& t = *static_cast<const sm_PoseTruth*>(sample);
  // kept, never published as an SSE event: truth is shown only to a page that asks for it
  truth_ = {{"label", "TRUTH (referee only, never shown to the model)"},
            {"stamp_ns", t.header.stamp_ns},
            {"target", str(t.target_name)},
            {"distance_m", num(t.distance)},
            {"surface_distance_m", num(t.surface_distance_m)},
            {"azimuth_deg", num(t.azimuth_deg)},
            {"elevation_deg", num(t.elevation_deg)},
            {"collision_count", t.collision_count},
            {"delta_v_used_mps", num(t.delta_v_used_mps)}};
}

void ConsoleState::on_ack(const void* sample) {
  const auto& a = *static_cast<const sm_CommandAck*>(sample);
  auto it = commands_.find(a.correlation_id);
  if (it == commands_.end()) return;  // someone else's command
  json& c = it->second.json;
  json ack = {{"responder", str(a.responder)}, {"accepted", a.accepted}, {"message", str(a.message)}};
  for (const json& seen : c["acks"])
    if (seen["responder"] == ack["responder"]) return;  // the same ack again
  c["acks"].push_back(ack);
  const bool all_accepted = c["status"] != "refused" && a.accepted;
  c["status"] = all_accepted ? "accepted" : "refused";
  c["responder"] = str(a.responder);
  c["message"] = str(a.message);
  c["ack_ns"] = wall_ns();
  c["round_trip_ms"] = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - it->second.sent).count();
  publish_locked("command", c);
}

void ConsoleState::command_sent(std::uint64_t correlation_id, const std::string& target, const std::string& name, const json& args,
                                const std::string& origin) {
  std::lock_guard<std::mutex> lock(mu_);
  Command& c = commands_[correlation_id];
  c.sent = std::chrono::steady_clock::now();
  c.json = {{"correlation_id", correlation_id},
            {"target", target},
            {"name", name},
            {"args", args},
            {"origin", origin},
            {"sent_ns", wall_ns()},
            {"status", "pending"},
            {"responder", ""},
            {"message", ""},
            {"ack_ns", nullptr},
            {"acks", json::array()}};
  publish_locked("command", c.json);
}

void ConsoleState::command_failed(std::uint64_t correlation_id, const std::string& why) {
  std::lock_guard<std::mutex> lock(mu_);
  auto it = commands_.find(correlation_id);
  if (it == commands_.end()) return;
  it->second.json["status"] = "refused";
  it->second.json["message"] = why;
  publish_locked("command", it->second.json);
}

void ConsoleState::console_event(const std::string& severity, const std::string& id, const std::string& message) {
  json j = {{"stamp_ns", wall_ns()}, {"source", "console"}, {"severity", severity}, {"id", id}, {"message", message}, {"subject", "link"}};
  events_.push_back(j);
  while (events_.size() > kMaxEvents) events_.pop_front();
  publish_locked("event", j);
}

void ConsoleState::watch_link() {
  constexpr std::size_t kMaxGaps = 64;
  std::lock_guard<std::mutex> lock(mu_);
  if (last_heartbeat_ns_ == 0 || (!gaps_.empty() && gaps_.back().to_ns == 0)) return;  // nothing heard yet, or already open
  const double age = std::chrono::duration<double>(std::chrono::steady_clock::now() - last_heartbeat_).count();
  if (age <= options_.silent_after_s) return;
  Gap g;
  g.from_ns = last_heartbeat_ns_;
  g.detected_ns = wall_ns();
  gaps_.push_back(g);
  while (gaps_.size() > kMaxGaps) gaps_.erase(gaps_.begin());
  console_event("warning", "link_lost", "no heartbeat from any component for " + std::to_string(static_cast<int>(age)) + " s");
  publish_locked("link", link_json());
}

void ConsoleState::expire_commands() {
  std::lock_guard<std::mutex> lock(mu_);
  const auto now = std::chrono::steady_clock::now();
  for (auto& [id, c] : commands_) {
    if (c.json["status"] != "pending") continue;
    if (std::chrono::duration<double>(now - c.sent).count() < options_.command_timeout_s) continue;
    c.json["status"] = "timeout";
    c.json["message"] = "no acknowledgement within " + std::to_string(static_cast<int>(options_.command_timeout_s)) + " s";
    publish_locked("command", c.json);
  }
}

std::optional<json> ConsoleState::command(std::uint64_t correlation_id) const {
  std::lock_guard<std::mutex> lock(mu_);
  auto it = commands_.find(correlation_id);
  if (it == commands_.end()) return std::nullopt;
  return it->second.json;
}

void ConsoleState::publish_locked(const std::string& name, const json& data) {
  sse_.push_back({next_event_++, name, data.dump(-1, ' ', false, json::error_handler_t::replace)});
  while (sse_.size() > kMaxSse) sse_.pop_front();
  cv_.notify_all();
}

void ConsoleState::publish(const std::string& name, const json& data) {
  std::lock_guard<std::mutex> lock(mu_);
  publish_locked(name, data);
}

void ConsoleState::reset_episode() {
  std::lock_guard<std::mutex> lock(mu_);
  episodes_.clear();
  order_.clear();
  publish_locked("reset", json::object());
}

std::vector<SseEvent> ConsoleState::events_after(std::uint64_t after, std::chrono::milliseconds wait) const {
  std::unique_lock<std::mutex> lock(mu_);
  cv_.wait_for(lock, wait, [&] { return next_event_ - 1 > after; });
  std::vector<SseEvent> out;
  for (const SseEvent& e : sse_)
    if (e.id > after) out.push_back(e);
  return out;
}

std::uint64_t ConsoleState::last_event_id() const {
  std::lock_guard<std::mutex> lock(mu_);
  return next_event_ - 1;
}

}  // namespace sm::ground
