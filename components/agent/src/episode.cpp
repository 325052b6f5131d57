#include "episode.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "spacemind/codec/hash.hpp"
#include "spacemind/vlm/json_text.hpp"

namespace sm::agent {

namespace {

std::string seconds(double s) {
  char b[32];
  std::snprintf(b, sizeof b, "%g s", s);
  return b;
}

double elapsed(std::chrono::steady_clock::time_point a, std::chrono::steady_clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

}  // namespace

std::optional<Ledger> Ledger::from_json(const json& j) {
  if (!j.is_object() || !j.contains("used") || !j["used"].is_number() || !j.contains("unit") || !j["unit"].is_string()) return std::nullopt;
  Ledger l;
  l.used = j["used"].get<double>();
  l.unit = j["unit"].get<std::string>();
  l.budget = j.contains("budget") && j["budget"].is_number() ? j["budget"].get<double>() : 0.0;
  l.motions = j.contains("motions") && j["motions"].is_number_unsigned() ? j["motions"].get<unsigned>() : 0u;
  l.last_command_id =
      j.contains("last_command_id") && j["last_command_id"].is_number_unsigned() ? j["last_command_id"].get<std::uint64_t>() : 0u;
  return l;
}

json Ledger::to_json() const {
  return {{"used", used}, {"unit", unit}, {"budget", budget}, {"motions", motions}, {"last_command_id", last_command_id}};
}

json Route::to_json() const {
  return {{"task_skill", task_skill}, {"helper_skills", helpers}, {"reason", reason}, {"fallback_used", fallback_used}};
}

EpisodeRunner::EpisodeRunner(EpisodeConfig config, const skills::Manifest& manifest, const std::vector<skills::Skill>& catalogue,
                             const tools::ToolProfiles& profiles, Interfaces io)
    : cfg_(std::move(config)), manifest_(manifest), catalogue_(catalogue), profiles_(profiles), io_(io) {}

namespace {
::sm::EpisodeStatus status_of(const EpisodeConfig& cfg, ::sm::EpisodeState state, unsigned step, const std::string& failure,
                              const json& summary, const std::optional<Ledger>& ledger) {
  ::sm::EpisodeStatus s;
  s.episode_id(cfg.episode_id);
  s.task(cfg.task);
  s.satellite(cfg.satellite);
  s.mode(cfg.mode);
  s.condition(cfg.condition);
  s.state(state);
  s.step(step);
  s.failure(failure);
  s.summary_json(summary.dump());
  s.delta_v_used(ledger ? ledger->used : 0.0);
  s.delta_v_unit(ledger ? ledger->unit : std::string("m"));
  return s;
}
}  // namespace

::sm::EpisodeStatus aborted_status(const EpisodeConfig& config, const std::string& detail) {
  return status_of(config, ::sm::EPISODE_ABORTED, 0, "aborted", {{"detail", detail}, {"terminated", false}}, std::nullopt);
}

::sm::EpisodeStatus EpisodeRunner::make_status(::sm::EpisodeState state, unsigned step, const std::string& failure,
                                               const json& summary) const {
  return status_of(cfg_, state, step, failure, summary, ledger_);
}

::sm::EpisodeStatus EpisodeRunner::finish(::sm::EpisodeState state, const std::string& failure, const std::string& detail, json summary) {
  summary["detail"] = detail;
  summary["steps"] = step_;
  summary["last_observation_stamp_ns"] = last_obs_stamp_;
  if (ledger_) summary["delta_v"] = ledger_->to_json();
  summary.emplace("terminated", false);
  ::sm::EpisodeStatus s = make_status(state, step_, failure, summary);
  io_.sink.status(s);
  io_.sink.event(
      state == ::sm::EPISODE_ABORTED ? ::sm::Severity::SEVERITY_ERROR : ::sm::Severity::SEVERITY_INFO, "episode_ended",
      cfg_.episode_id + ": " + (failure.empty() ? "terminated by the agent" : failure) + (detail.empty() ? "" : " (" + detail + ")"));
  return s;
}

// ---------------------------------------------------------------- the bounds

double EpisodeRunner::startup_left() const { return std::max(0.0, cfg_.startup_timeout_s - elapsed(t0_, io_.clock.now())); }
bool EpisodeRunner::over_time() const { return cfg_.max_wall_s > 0 && elapsed(t0_, io_.clock.now()) > cfg_.max_wall_s; }
double EpisodeRunner::wall_left() const {
  return cfg_.max_wall_s > 0 ? std::max(0.01, cfg_.max_wall_s - elapsed(t0_, io_.clock.now())) : 0.0;
}
::sm::EpisodeStatus EpisodeRunner::wall_exceeded(json summary) {
  char b[96];
  std::snprintf(b, sizeof b, "the episode ran past its %g s wall-clock limit", cfg_.max_wall_s);
  return finish(::sm::EPISODE_FAILED, "wall_time_exceeded", b, std::move(summary));
}
::sm::EpisodeStatus EpisodeRunner::aborted(const std::string& detail, json summary) {
  return finish(::sm::EPISODE_ABORTED, "aborted", detail, std::move(summary));
}

// ---------------------------------------------------------------- the episode, phase by phase

::sm::EpisodeStatus EpisodeRunner::run(const std::atomic<bool>& abort) {
  step_ = 0;
  last_obs_stamp_ = 0;
  ledger_.reset();
  t0_ = io_.clock.now();
  // the wall-clock bound, from the start: a model call in flight is cancelled when it passes
  io_.model.set_cancel([this, &abort] { return abort.load() || over_time(); });
  Setup setup;
  if (auto end = wait_for_services()) return *end;
  if (auto end = first_observation(abort, setup)) return *end;
  if (auto end = visible_tools(setup)) return *end;
  if (auto end = route_and_prompts(setup)) return *end;
  announce(setup);
  return steps(abort, setup);
}

std::optional<::sm::EpisodeStatus> EpisodeRunner::wait_for_services() {
  const json none = json::object();
  if (!io_.tools.ready(startup_left())) return aborted("no tools endpoint (tools.Tools)", none);
  if (!io_.memory.ready(startup_left())) return aborted("no memory component", none);
  if (!io_.sink.ready(startup_left())) return aborted("nobody records the steps", none);
  if (!io_.routing.ready(startup_left())) return aborted("no skill gateway", none);
  return std::nullopt;
}

// A backend that captures on motion (AirSim) has nothing to show until commanded: after a short
// wait, a zero motion through the tool layer asks it for a frame (not a step, not the model's).
std::optional<::sm::EpisodeStatus> EpisodeRunner::first_observation(const std::atomic<bool>& abort, Setup& setup) {
  auto first = io_.observations.next(0, std::min(2.0, startup_left()));
  if (!first && !abort) {
    ToolOutcome o = io_.tools.call("set_position", {{"dx", 0.0}, {"dy", 0.0}, {"dz", 0.0}});
    if (!o.ok) io_.sink.event(::sm::Severity::SEVERITY_WARNING, "capture_request_failed", o.text);
    first = io_.observations.next(0, startup_left());
  }
  if (abort) return aborted("abort requested", json::object());
  if (!first) return aborted("sensor_loss: no camera frame within " + seconds(cfg_.startup_timeout_s) + " of start", json::object());
  ledger_ = io_.observations.ledger();
  setup.first = std::move(*first);
  return std::nullopt;
}

// The visible tools, from the tool registry through tools.Tools, filtered by the profile.
std::optional<::sm::EpisodeStatus> EpisodeRunner::visible_tools(Setup& setup) {
  const std::string& task = cfg_.task;
  setup.spec = task.empty() ? nullptr : &manifest_.tasks.at(task);
  setup.profile_name = !cfg_.tool_profile.empty() ? cfg_.tool_profile
                       : setup.spec               ? setup.spec->default_tool_profile
                                                  : manifest_.free_task_tool_profile;
  setup.profile = profiles_.find(setup.profile_name);
  if (!setup.profile) return aborted("unknown tool profile '" + setup.profile_name + "'", json::object());
  const auto listed = io_.tools.list(std::max(10.0, startup_left()));  // still the startup: its bound, at least 10 s
  if (!listed || !listed->is_object() || !listed->contains("tools")) return aborted("tools/list failed", json::object());
  for (const auto& t : (*listed)["tools"])
    if (setup.profile->allows(t.value("name", ""))) setup.mcp_tools.push_back(t), setup.visible.push_back(t.value("name", ""));
  std::sort(setup.visible.begin(), setup.visible.end());
  return std::nullopt;
}

// Skill routing: one call through the gateway, which owns the rules and the fallback; then the
// prompts of the mode from the routed, core, mode and learned skills.
std::optional<::sm::EpisodeStatus> EpisodeRunner::route_and_prompts(Setup& setup) {
  const std::string& mode = cfg_.mode;
  setup.user_task = setup.spec ? setup.spec->user_task : cfg_.user_task;
  std::string route_error;
  // bounded by what the wall-clock limit leaves (a little past it, so that a route that never came
  // is then seen as the limit it is)
  const double route_bound = cfg_.max_wall_s > 0 ? wall_left() + 0.05 : 0.0;
  std::vector<std::string> learned_names;
  for (const auto& l : cfg_.learned) learned_names.push_back(l.name + "@" + std::to_string(l.version));
  auto route = io_.routing.route(RouteQuery{cfg_.episode_id, cfg_.task, setup.user_task, mode, setup.profile_name, setup.visible,
                                            !cfg_.route, route_bound, learned_names},
                                 &route_error);
  if (over_time()) return wall_exceeded(json::object());
  if (!route) return aborted("no skill route: " + route_error, json::object());
  setup.route = *route;
  std::vector<std::string> routed{route->task_skill};
  routed.insert(routed.end(), route->helpers.begin(), route->helpers.end());
  std::vector<const skills::Skill*> learned;
  for (const auto& l : cfg_.learned) learned.push_back(&l);
  if (mode == "prospective") {
    setup.prompts.planner = episode_prompt(manifest_, catalogue_, mode, "planner", routed, learned, setup.mcp_tools);
    setup.prompts.selector = episode_prompt(manifest_, catalogue_, mode, "selector", routed, learned, setup.mcp_tools);
    setup.prompts.main.tools = openai_tools(setup.mcp_tools);  // the actions' schemas
  } else {
    setup.prompts.main = episode_prompt(manifest_, catalogue_, mode, "main", routed, learned, setup.mcp_tools);
  }
  return std::nullopt;
}

// The starting status: what the episode is, with the provenance of every number it produces (which
// prompt, system texts and tool schemas, and which model).
void EpisodeRunner::announce(Setup& setup) {
  json learned_json = json::array();
  for (std::size_t i = 0; i < cfg_.learned.size(); ++i)
    learned_json.push_back({{"name", cfg_.learned[i].name},
                            {"version", cfg_.learned[i].version},
                            {"score", i < cfg_.learned_scores.size() ? json(cfg_.learned_scores[i]) : json(nullptr)}});
  codec::Fnv1a prompt_hash;
  for (const auto* part : {&setup.prompts.main, &setup.prompts.planner, &setup.prompts.selector})
    prompt_hash.add(part->system).add(part->tools.dump());
  setup.start = {{"route", setup.route.to_json()}, {"tool_profile", setup.profile_name}, {"model", cfg_.model_alias},
                 {"model_id", cfg_.model_id},      {"prompt_hash", prompt_hash.hex()},   {"learned_skills", learned_json}};
  io_.model.prepare(setup.first.image);  // before the first step, not during it
  ::sm::EpisodeStatus starting = make_status(::sm::EPISODE_STARTING, 0, "", setup.start);
  io_.sink.status(starting);
  io_.sink.event(::sm::Severity::SEVERITY_INFO, "episode_started",
                 cfg_.episode_id + ": " + cfg_.task + " / " + cfg_.mode + ", skills " + setup.route.task_skill +
                     (setup.route.fallback_used ? " (fallback)" : ""));
}

// The step loop: observe, ask the model, act, record; until the model terminates or a limit ends it.
::sm::EpisodeStatus EpisodeRunner::steps(const std::atomic<bool>& abort, Setup& setup) {
  StepRunner runner(io_.model, [this](const std::string& t, const json& a) { return io_.tools.call(t, a); });
  Loop loop;
  loop.obs = setup.first;
  loop.t_prev_ready = io_.clock.now();
  loop.summary = setup.start;
  for (int step = 1; step <= cfg_.max_steps; ++step) {
    if (abort) return aborted("abort requested", loop.summary);
    if (over_time()) return wall_exceeded(loop.summary);
    if (auto end = observe(abort, loop)) return *end;
    step_ = static_cast<unsigned>(step);
    last_obs_stamp_ = loop.obs.stamp;
    StepInput si = step_input(setup, loop, static_cast<unsigned>(step));
    // framework overhead: the wall time from the previous step's prompt being ready to this one's,
    // minus the model's own time (HTTP round trips) in between: tool execution, capture,
    // transport, memory, prompt and image preparation
    const auto t_ready = io_.clock.now();
    loop.timing.overhead_s = step > 1 ? elapsed(loop.t_prev_ready, t_ready) - loop.prev_model_s : std::nan("");
    loop.timing.tool_s = loop.prev_tool_s, loop.timing.client_s = loop.prev_client_s;
    StepResult r = runner.run(si);
    loop.t_prev_ready = t_ready;
    loop.prev_model_s = r.model_latency_s, loop.prev_tool_s = r.tool_s, loop.prev_client_s = r.client_prep_s;
    loop.prompt_bytes_total += r.prompt_bytes;
    // control's ledger, as the motion's reply gives it
    for (const auto& c : r.calls)
      if (is_motion(c.tool) && c.outcome.structured.is_object() && c.outcome.structured.contains("delta_v"))
        if (auto l = Ledger::from_json(c.outcome.structured["delta_v"])) ledger_ = l;
    ::sm::StepRecord rec = record(setup, loop, r, static_cast<unsigned>(step));
    io_.sink.step(rec);
    // every status says what the episode is (the route too), so a late follower knows it
    json now = setup.start;
    now["tool"] = rec.tool();
    ::sm::EpisodeStatus running = make_status(::sm::EPISODE_RUNNING, static_cast<unsigned>(step), "", now);
    io_.sink.status(running);
    io_.sink.count("steps");
    if (over_time()) return wall_exceeded(loop.summary);  // the step's model calls may have been cut short
    if (auto end = act(setup, loop, r, si)) return *end;
  }
  loop.summary["prompt_bytes_mean"] = loop.mean_prompt(step_);
  return finish(::sm::EPISODE_FAILED, "timeout", "the " + std::to_string(cfg_.max_steps) + "-step limit was reached", loop.summary);
}

// The step's observation: the one that stands (nothing moved), or a new one newer than the last
// motion, within the observation timeout.
std::optional<::sm::EpisodeStatus> EpisodeRunner::observe(const std::atomic<bool>& abort, Loop& loop) {
  const auto t_observe = io_.clock.now();
  loop.fresh = !loop.have_obs;  // a new frame was needed (the previous step moved)
  if (!loop.have_obs) {
    auto o = io_.observations.next(loop.after, cfg_.observation_timeout_s);
    if (!o) {
      if (abort) return aborted("abort requested", loop.summary);
      if (over_time()) return wall_exceeded(loop.summary);
      return aborted("sensor_loss: no new observation within " + seconds(cfg_.observation_timeout_s) + "; holding", loop.summary);
    }
    loop.obs = std::move(*o);
  }
  loop.have_obs = false;
  loop.lidar = io_.observations.lidar_for(loop.obs.stamp);  // its scan (may wait briefly): part of observing
  loop.timing.observe_s = elapsed(t_observe, io_.clock.now());
  // the backend's share: capture stamp -> frame here (render, encode, Redis, gateway), when its
  // stamps are this host's wall clock (the simulator's and AirSim's are)
  const double capture_age_s = (loop.obs.arrival_wall_ns - static_cast<std::int64_t>(loop.obs.stamp)) / 1e9;
  loop.timing.capture_s = !loop.fresh ? 0.0 : (capture_age_s >= 0 && capture_age_s < 60) ? capture_age_s : std::nan("");
  return std::nullopt;
}

// What the model is given this step: the task text (with the LiDAR block, the budget, warnings),
// memory through the previous step, the image, the prompts.
StepInput EpisodeRunner::step_input(const Setup& setup, Loop& loop, unsigned step) {
  std::string memory_text;
  if (step > 1) {
    if (auto m = io_.memory.context(cfg_.episode_id, step - 1))
      memory_text = *m;
    else
      io_.sink.event(::sm::Severity::SEVERITY_WARNING, "memory_timeout", "no memory context for step " + std::to_string(step));
  }
  StepContext ctx;
  ctx.user_task = setup.user_task;
  ctx.lidar_text = setup.profile->passive_lidar_text;
  ctx.lidar = loop.lidar;
  ctx.code_guidance = setup.profile->code_guidance;
  if (loop.sensing_run >= cfg_.sensing_warn_after) ctx.sensing_warning_tool = loop.last_sensing_tool, ctx.sensing_count = loop.sensing_run;
  if (ledger_) ctx.delta_v_budget = ledger_->budget, ctx.delta_v_used = ledger_->used, ctx.delta_v_unit = ledger_->unit;
  StepInput si;
  si.step = step;
  si.mode = cfg_.mode;
  si.task_text = task_text(ctx);
  si.memory = memory_text;
  si.image = loop.obs.image;
  si.prompts = &setup.prompts;
  si.sensing_blocked = loop.sensing_run >= cfg_.sensing_limit;
  si.metadata = {{"episode_id", cfg_.episode_id},
                 {"step", step},
                 {"task_name", cfg_.task},
                 {"run_mode", cfg_.mode},
                 {"tool_profile", setup.profile_name},
                 {"activated_skills", cfg_.mode == "prospective" ? setup.prompts.planner.skill_names : setup.prompts.main.skill_names}};
  if (step == 1 || step % cfg_.keyframe_every == 0) io_.sink.key_frame(step, loop.obs);
  return si;
}

// The step's record for memory, the referee, the ground and steps.jsonl.
::sm::StepRecord EpisodeRunner::record(const Setup& setup, const Loop& loop, const StepResult& r, unsigned step) const {
  ::sm::StepRecord rec;
  rec.episode_id(cfg_.episode_id);
  rec.step(step);
  rec.mode(cfg_.mode);
  rec.range_m(loop.lidar && loop.lidar->nearest_m ? *loop.lidar->nearest_m : std::nan(""));
  rec.range_visible(setup.profile->passive_lidar_text);  // memory repeats a range only to a model that saw it
  rec.model_latency_s(r.model_latency_s);
  rec.prompt_tokens(r.prompt_tokens);
  rec.completion_tokens(r.completion_tokens);
  rec.reasoning(r.analysis.substr(0, 1000));
  rec.prompt_bytes(static_cast<std::uint32_t>(r.prompt_bytes));
  rec.image_bytes(static_cast<std::uint32_t>(loop.obs.image.bytes.size()));
  const bool later = step > 1;
  rec.overhead_s(loop.timing.overhead_s);
  rec.overhead_tool_s(later ? loop.timing.tool_s : std::nan(""));
  rec.overhead_observe_s(later ? loop.timing.observe_s : std::nan(""));
  rec.overhead_client_s(later ? loop.timing.client_s : std::nan(""));
  rec.overhead_capture_s(later ? loop.timing.capture_s : std::nan(""));
  rec.delta_v_used(ledger_ ? ledger_->used : 0.0);
  rec.delta_v_unit(ledger_ ? ledger_->unit : std::string("m"));
  std::string result_text;
  if (r.action) {
    rec.tool(r.action->tool);
    rec.arguments_json(r.action->arguments.dump());
    rec.tool_ok(r.action->outcome.ok);
    result_text = r.action->outcome.text;
  } else {
    rec.tool("");
    rec.arguments_json("{}");
    rec.tool_ok(false);
    result_text = r.hold_reason;
  }
  for (const auto& ref : r.refusals) result_text += (result_text.empty() ? "" : " | ") + ref;
  rec.result_text(result_text.substr(0, 1000));
  return rec;
}

// What the step's action means for the episode: no action (too many in a row end it), the
// termination (an inspection's report first), a motion (the next observation must be newer; the
// budget), or sensing (the same observation stands; too many in a row are warned).
std::optional<::sm::EpisodeStatus> EpisodeRunner::act(const Setup& setup, Loop& loop, const StepResult& r, const StepInput& si) {
  if (!r.action) {
    ++loop.idle_run;
    if (r.model_failed) io_.sink.count("model_failures");
    if (loop.idle_run >= cfg_.no_action_limit) {
      io_.sink.key_frame(step_, loop.obs);
      return finish(::sm::EPISODE_FAILED, "no_tool_calls",
                    std::to_string(loop.idle_run) + " consecutive steps without an action (last: " + r.hold_reason + ")", loop.summary);
    }
    loop.have_obs = true;  // nothing moved: the same observation stands
    return std::nullopt;
  }
  loop.idle_run = 0;
  const std::string tool = r.action->tool;
  if (is_terminate(tool)) {
    io_.sink.key_frame(step_, loop.obs);
    loop.summary["terminated"] = true;
    loop.summary["termination_reason"] = r.action->arguments.value("reason", "");
    // an inspection (the task's evaluation profile, lab-inspection too) ends with the structured report
    if (setup.spec && setup.spec->evaluation_profile == skills::kInspectionProfile)
      loop.summary["report"] = inspection_report(setup.prompts, si, loop.summary["termination_reason"]);
    loop.summary["prompt_bytes_mean"] = loop.mean_prompt(step_);
    return finish(::sm::EPISODE_SUCCEEDED, "", "terminated by the agent", loop.summary);
  }
  // a motion, or an exposure change: the next observation must be a frame taken after it (the
  // result of either carries that frame's stamp when the backend captured on command)
  if (is_motion(tool) || tool == "set_exposure") {
    if (is_motion(tool)) {
      loop.sensing_run = 0;
    } else {
      ++loop.sensing_run;
      loop.last_sensing_tool = tool;
    }
    const auto& st = r.action->outcome.structured;
    const std::uint64_t seen = st.is_object() ? st.value("observation_stamp_ns", 0ull) : 0ull;
    const bool sent_unobserved = st.is_object() && st.value("sent", false) && !st.value("completed", true);
    if (r.action->outcome.ok)
      loop.after = std::max(loop.obs.stamp, seen > 0 ? seen - 1 : loop.obs.stamp);
    else if (sent_unobserved)
      loop.after = loop.obs.stamp;  // it went out but nothing was seen: wait for a frame
    else
      loop.have_obs = true;  // refused: nothing moved
    if (ledger_ && ledger_->budget > 0 && ledger_->used > ledger_->budget) {
      loop.summary["prompt_bytes_mean"] = loop.mean_prompt(step_);
      return finish(::sm::EPISODE_FAILED, "delta_v_exceeded", "control's delta-v ledger exceeds the budget", loop.summary);
    }
    return std::nullopt;
  }
  ++loop.sensing_run;  // any sensing tool: the model must move or terminate after a few
  loop.last_sensing_tool = tool;
  loop.have_obs = true;  // sensing does not move the spacecraft
  return std::nullopt;
}

// The structured five-field inspection report, asked once after termination.
json EpisodeRunner::inspection_report(const ModePrompts& prompts, const StepInput& si, const std::string& reason) {
  vlm::ChatRequest r =
      si.request("inspection_report", prompts.main.system.empty() ? prompts.planner.system : prompts.main.system,
                 "You ended the inspection with: " + reason +
                     "\n\nWrite the inspection report as JSON with five string fields: type (what kind of spacecraft), components "
                     "(each component you saw, with counts), appearance (colours, shape, surfaces), function (its mission), status "
                     "(intact or damaged, and what you saw). Report only what you observed or were told by the knowledge base.");
  r.schema_name = "inspection_report";
  r.response_schema = report_schema();
  auto resp = io_.model.chat(r);
  auto j = resp.ok ? vlm::extract_json_object(resp.content) : std::nullopt;
  json report = json::object();
  for (const char* k : {"type", "components", "appearance", "function", "status"})
    report[k] = j && j->contains(k) ? ((*j)[k].is_string() ? (*j)[k].get<std::string>() : (*j)[k].dump()) : std::string();
  if (!j) report["note"] = "the model gave no JSON report; fields are empty (termination reason: " + reason + ")";
  return report;
}

}  // namespace sm::agent
