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
  l.last_command_id = j.contains("last_command_id") && j["last_command_id"].is_number_unsigned() ? j["last_command_id"].get<std::uint64_t>() : 0u;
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

::sm::EpisodeStatus EpisodeRunner::make_status(::sm::EpisodeState state, unsigned step, const std::string& failure, const json& summary) const {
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
  io_.sink.event(state == ::sm::EPISODE_ABORTED ? ::sm::Severity::SEVERITY_ERROR : ::sm::Severity::SEVERITY_INFO, "episode_ended",
                 cfg_.episode_id + ": " + (failure.empty() ? "terminated by the agent" : failure) + (detail.empty() ? "" : " (" + detail + ")"));
  return s;
}

::sm::EpisodeStatus EpisodeRunner::run(const std::atomic<bool>& abort) {
  step_ = 0;
  last_obs_stamp_ = 0;
  ledger_.reset();
  const std::string& task = cfg_.task;
  const std::string& mode = cfg_.mode;
  const auto t0 = io_.clock.now();
  auto left = [&] { return std::max(0.0, cfg_.startup_timeout_s - elapsed(t0, io_.clock.now())); };
  const json none = json::object();
  // the wall-clock bound, from the start: a model call in flight is cancelled when it passes
  auto over_time = [this, t0] { return cfg_.max_wall_s > 0 && elapsed(t0, io_.clock.now()) > cfg_.max_wall_s; };
  auto wall_left = [this, t0] { return cfg_.max_wall_s > 0 ? std::max(0.01, cfg_.max_wall_s - elapsed(t0, io_.clock.now())) : 0.0; };
  auto wall_exceeded = [&](json summary) {
    char b[96];
    std::snprintf(b, sizeof b, "the episode ran past its %g s wall-clock limit", cfg_.max_wall_s);
    return finish(::sm::EPISODE_FAILED, "wall_time_exceeded", b, std::move(summary));
  };
  io_.model.set_cancel([&abort, over_time] { return abort.load() || over_time(); });

  // the services, within the startup timeout
  if (!io_.tools.ready(left())) return finish(::sm::EPISODE_ABORTED, "aborted", "no tools endpoint (tools.Tools)", none);
  if (!io_.memory.ready(left())) return finish(::sm::EPISODE_ABORTED, "aborted", "no memory component", none);
  if (!io_.sink.ready(left())) return finish(::sm::EPISODE_ABORTED, "aborted", "nobody records the steps", none);
  if (!io_.routing.ready(left())) return finish(::sm::EPISODE_ABORTED, "aborted", "no skill gateway", none);
  // A backend that captures on motion (AirSim) has nothing to show until commanded: after a short
  // wait, a zero motion through the tool layer asks it for a frame (not a step, not the model's).
  auto first = io_.observations.next(0, std::min(2.0, left()));
  if (!first && !abort) {
    ToolOutcome o = io_.tools.call("set_position", {{"dx", 0.0}, {"dy", 0.0}, {"dz", 0.0}});
    if (!o.ok) io_.sink.event(::sm::Severity::SEVERITY_WARNING, "capture_request_failed", o.text);
    first = io_.observations.next(0, left());
  }
  if (abort) return finish(::sm::EPISODE_ABORTED, "aborted", "abort requested", none);
  if (!first) return finish(::sm::EPISODE_ABORTED, "aborted", "sensor_loss: no camera frame within " + seconds(cfg_.startup_timeout_s) + " of start", none);
  ledger_ = io_.observations.ledger();

  // the visible tools, from the tool registry through tools.Tools, filtered by the profile
  const skills::TaskSpec* spec = task.empty() ? nullptr : &manifest_.tasks.at(task);
  const std::string profile_name = !cfg_.tool_profile.empty() ? cfg_.tool_profile
                                   : spec                      ? spec->default_tool_profile
                                                               : manifest_.free_task_tool_profile;
  const tools::ToolProfile* profile = profiles_.find(profile_name);
  if (!profile) return finish(::sm::EPISODE_ABORTED, "aborted", "unknown tool profile '" + profile_name + "'", none);
  const auto listed = io_.tools.list(std::max(10.0, left()));  // still the startup: its bound, at least 10 s
  if (!listed || !listed->is_object() || !listed->contains("tools")) return finish(::sm::EPISODE_ABORTED, "aborted", "tools/list failed", none);
  json mcp_tools = json::array();
  std::vector<std::string> visible;
  for (const auto& t : (*listed)["tools"])
    if (profile->allows(t.value("name", ""))) mcp_tools.push_back(t), visible.push_back(t.value("name", ""));
  std::sort(visible.begin(), visible.end());

  // skill routing: one call through the gateway, which owns the rules and the fallback
  const std::string user_task = spec ? spec->user_task : cfg_.user_task;
  std::string route_error;
  // bounded by what the wall-clock limit leaves (a little past it, so that a route that never came
  // is then seen as the limit it is)
  const double route_bound = cfg_.max_wall_s > 0 ? wall_left() + 0.05 : 0.0;
  std::vector<std::string> learned_names;
  for (const auto& l : cfg_.learned) learned_names.push_back(l.name + "@" + std::to_string(l.version));
  auto route = io_.routing.route(RouteQuery{cfg_.episode_id, task, user_task, mode, profile_name, visible, !cfg_.route, route_bound, learned_names},
                                 &route_error);
  if (over_time()) return wall_exceeded(none);
  if (!route) return finish(::sm::EPISODE_ABORTED, "aborted", "no skill route: " + route_error, none);
  std::vector<std::string> routed{route->task_skill};
  routed.insert(routed.end(), route->helpers.begin(), route->helpers.end());
  std::vector<const skills::Skill*> learned;
  json learned_json = json::array();
  for (std::size_t i = 0; i < cfg_.learned.size(); ++i) {
    learned.push_back(&cfg_.learned[i]);
    learned_json.push_back({{"name", cfg_.learned[i].name}, {"version", cfg_.learned[i].version},
                            {"score", i < cfg_.learned_scores.size() ? json(cfg_.learned_scores[i]) : json(nullptr)}});
  }
  ModePrompts prompts;
  if (mode == "prospective") {
    prompts.planner = episode_prompt(manifest_, catalogue_, mode, "planner", routed, learned, mcp_tools);
    prompts.selector = episode_prompt(manifest_, catalogue_, mode, "selector", routed, learned, mcp_tools);
    prompts.main.tools = openai_tools(mcp_tools);  // the actions' schemas
  } else {
    prompts.main = episode_prompt(manifest_, catalogue_, mode, "main", routed, learned, mcp_tools);
  }
  StepRunner runner(io_.model, [this](const std::string& t, const json& a) { return io_.tools.call(t, a); });
  io_.model.prepare(first->image);  // before the first step, not during it

  const json route_json = route->to_json();
  // provenance of every number the episode produces: which prompt (system texts and tool schemas)
  // and which model
  codec::Fnv1a prompt_hash;
  for (const auto* part : {&prompts.main, &prompts.planner, &prompts.selector}) prompt_hash.add(part->system).add(part->tools.dump());
  json start = {{"route", route_json}, {"tool_profile", profile_name}, {"model", cfg_.model_alias}, {"model_id", cfg_.model_id},
                {"prompt_hash", prompt_hash.hex()}, {"learned_skills", learned_json}};
  ::sm::EpisodeStatus starting = make_status(::sm::EPISODE_STARTING, 0, "", start);
  io_.sink.status(starting);
  io_.sink.event(::sm::Severity::SEVERITY_INFO, "episode_started",
                 cfg_.episode_id + ": " + task + " / " + mode + ", skills " + route->task_skill + (route->fallback_used ? " (fallback)" : ""));

  int sensing_run = 0, idle_run = 0;
  std::string last_sensing_tool;
  std::uint64_t after = 0;  // the next observation must be newer than this
  Observation obs = *first;
  bool have_obs = true;
  std::size_t prompt_bytes_total = 0;
  auto t_prev_ready = io_.clock.now();
  double prev_model_s = 0, prev_tool_s = 0, prev_client_s = 0;
  json summary = start;
  auto mean_prompt = [&](unsigned steps) { return prompt_bytes_total / static_cast<std::size_t>(std::max(1u, steps)); };
  for (int step = 1; step <= cfg_.max_steps; ++step) {
    if (abort) return finish(::sm::EPISODE_ABORTED, "aborted", "abort requested", summary);
    if (over_time()) return wall_exceeded(summary);
    const auto t_observe = io_.clock.now();
    const bool fresh = !have_obs;  // a new frame was needed (the previous step moved)
    if (!have_obs) {
      auto o = io_.observations.next(after, cfg_.observation_timeout_s);
      if (!o) {
        if (abort) return finish(::sm::EPISODE_ABORTED, "aborted", "abort requested", summary);
        if (over_time()) return wall_exceeded(summary);
        return finish(::sm::EPISODE_ABORTED, "aborted",
                      "sensor_loss: no new observation within " + seconds(cfg_.observation_timeout_s) + "; holding", summary);
      }
      obs = std::move(*o);
    }
    have_obs = false;
    step_ = static_cast<unsigned>(step);
    last_obs_stamp_ = obs.stamp;
    const auto lidar = io_.observations.lidar_for(obs.stamp);
    const double observe_s = elapsed(t_observe, io_.clock.now());
    // the backend's share: capture stamp -> frame here (render, encode, Redis, gateway), when its
    // stamps are this host's wall clock (the simulator's and AirSim's are)
    const double capture_age_s = (obs.arrival_wall_ns - static_cast<std::int64_t>(obs.stamp)) / 1e9;
    const double capture_s = !fresh ? 0.0 : (capture_age_s >= 0 && capture_age_s < 60) ? capture_age_s : std::nan("");
    // memory through the previous step
    std::string memory_text;
    if (step > 1) {
      if (auto m = io_.memory.context(cfg_.episode_id, static_cast<unsigned>(step - 1))) memory_text = *m;
      else io_.sink.event(::sm::Severity::SEVERITY_WARNING, "memory_timeout", "no memory context for step " + std::to_string(step));
    }
    StepContext ctx;
    ctx.user_task = user_task;
    ctx.lidar_text = profile->passive_lidar_text;
    ctx.lidar = lidar;
    ctx.code_guidance = profile->code_guidance;
    if (sensing_run >= cfg_.sensing_warn_after) ctx.sensing_warning_tool = last_sensing_tool, ctx.sensing_count = sensing_run;
    if (ledger_) ctx.delta_v_budget = ledger_->budget, ctx.delta_v_used = ledger_->used, ctx.delta_v_unit = ledger_->unit;
    StepInput si;
    si.step = static_cast<unsigned>(step);
    si.mode = mode;
    si.task_text = task_text(ctx);
    si.memory = memory_text;
    si.image = obs.image;
    si.prompts = &prompts;
    si.sensing_blocked = sensing_run >= cfg_.sensing_limit;
    si.metadata = {{"episode_id", cfg_.episode_id}, {"step", step}, {"task_name", task}, {"run_mode", mode}, {"tool_profile", profile_name},
                   {"activated_skills", mode == "prospective" ? prompts.planner.skill_names : prompts.main.skill_names}};
    if (step == 1 || step % cfg_.keyframe_every == 0) io_.sink.key_frame(static_cast<unsigned>(step), obs);
    // framework overhead: the wall time from the previous step's prompt being ready to this one's,
    // minus the model's own time (HTTP round trips) in between: tool execution, capture,
    // transport, memory, prompt and image preparation
    const auto t_ready = io_.clock.now();
    const double overhead_s = step > 1 ? elapsed(t_prev_ready, t_ready) - prev_model_s : std::nan("");
    StepResult r = runner.run(si);
    t_prev_ready = t_ready;
    const double tool_s = prev_tool_s, client_s = prev_client_s;
    prev_model_s = r.model_latency_s;
    prev_tool_s = r.tool_s;
    prev_client_s = r.client_prep_s;
    prompt_bytes_total += r.prompt_bytes;
    // control's ledger, as the motion's reply gives it
    for (const auto& c : r.calls)
      if (is_motion(c.tool) && c.outcome.structured.is_object() && c.outcome.structured.contains("delta_v"))
        if (auto l = Ledger::from_json(c.outcome.structured["delta_v"])) ledger_ = l;

    ::sm::StepRecord rec;
    rec.episode_id(cfg_.episode_id);
    rec.step(static_cast<std::uint32_t>(step));
    rec.mode(mode);
    rec.range_m(lidar && lidar->nearest_m ? *lidar->nearest_m : std::nan(""));
    rec.range_visible(profile->passive_lidar_text);  // memory repeats a range only to a model that saw it
    rec.model_latency_s(r.model_latency_s);
    rec.prompt_tokens(r.prompt_tokens);
    rec.completion_tokens(r.completion_tokens);
    rec.reasoning(r.analysis.substr(0, 1000));
    rec.prompt_bytes(static_cast<std::uint32_t>(r.prompt_bytes));
    rec.image_bytes(static_cast<std::uint32_t>(obs.image.bytes.size()));
    rec.overhead_s(overhead_s);
    rec.overhead_tool_s(step > 1 ? tool_s : std::nan(""));
    rec.overhead_observe_s(step > 1 ? observe_s : std::nan(""));
    rec.overhead_client_s(step > 1 ? client_s : std::nan(""));
    rec.overhead_capture_s(step > 1 ? capture_s : std::nan(""));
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
    io_.sink.step(rec);
    // every status says what the episode is (the route too), so a late follower knows it
    json now = start;
    now["tool"] = rec.tool();
    ::sm::EpisodeStatus running = make_status(::sm::EPISODE_RUNNING, static_cast<unsigned>(step), "", now);
    io_.sink.status(running);
    io_.sink.count("steps");
    if (over_time()) return wall_exceeded(summary);  // the step's model calls may have been cut short

    if (!r.action) {
      ++idle_run;
      if (r.model_failed) io_.sink.count("model_failures");
      if (idle_run >= cfg_.no_action_limit) {
        io_.sink.key_frame(static_cast<unsigned>(step), obs);
        return finish(::sm::EPISODE_FAILED, "no_tool_calls",
                      std::to_string(idle_run) + " consecutive steps without an action (last: " + r.hold_reason + ")", summary);
      }
      have_obs = true;  // nothing moved: the same observation stands
      continue;
    }
    idle_run = 0;
    const std::string tool = r.action->tool;
    if (is_terminate(tool)) {
      io_.sink.key_frame(static_cast<unsigned>(step), obs);
      summary["terminated"] = true;
      summary["termination_reason"] = r.action->arguments.value("reason", "");
      // an inspection (the task's evaluation profile, lab-inspection too) ends with the structured report
      if (spec && spec->evaluation_profile == skills::kInspectionProfile) summary["report"] = inspection_report(prompts, si, summary["termination_reason"]);
      summary["prompt_bytes_mean"] = mean_prompt(step_);
      return finish(::sm::EPISODE_SUCCEEDED, "", "terminated by the agent", summary);
    }
    if (is_motion(tool)) {
      sensing_run = 0;
      const auto& st = r.action->outcome.structured;
      const std::uint64_t seen = st.is_object() ? st.value("observation_stamp_ns", 0ull) : 0ull;
      const bool sent_unobserved = st.is_object() && st.value("sent", false) && !st.value("completed", true);
      if (r.action->outcome.ok) after = std::max(obs.stamp, seen > 0 ? seen - 1 : obs.stamp);
      else if (sent_unobserved) after = obs.stamp;  // it went out but nothing was seen: wait for a frame
      else have_obs = true;                         // refused: nothing moved
      if (ledger_ && ledger_->budget > 0 && ledger_->used > ledger_->budget) {
        summary["prompt_bytes_mean"] = mean_prompt(step_);
        return finish(::sm::EPISODE_FAILED, "delta_v_exceeded", "control's delta-v ledger exceeds the budget", summary);
      }
    } else {
      ++sensing_run;  // any sensing tool: the model must move or terminate after a few
      last_sensing_tool = tool;
      have_obs = true;  // sensing does not move the spacecraft
    }
  }
  summary["prompt_bytes_mean"] = mean_prompt(step_);
  return finish(::sm::EPISODE_FAILED, "timeout", "the " + std::to_string(cfg_.max_steps) + "-step limit was reached", summary);
}

// The structured five-field inspection report, asked once after termination.
json EpisodeRunner::inspection_report(const ModePrompts& prompts, const StepInput& si, const std::string& reason) {
  vlm::ChatRequest r;
  r.call_type = "inspection_report";
  r.system = prompts.main.system.empty() ? prompts.planner.system : prompts.main.system;
  if (!si.memory.empty()) r.text.push_back(si.memory);
  r.text.push_back("You ended the inspection with: " + reason +
                   "\n\nWrite the inspection report as JSON with five string fields: type (what kind of spacecraft), components "
                   "(each component you saw, with counts), appearance (colours, shape, surfaces), function (its mission), status "
                   "(intact or damaged, and what you saw). Report only what you observed or were told by the knowledge base.");
  r.images = {si.image};
  r.schema_name = "inspection_report";
  r.response_schema = report_schema();
  r.metadata = si.metadata;
  auto resp = io_.model.chat(r);
  auto j = resp.ok ? vlm::extract_json_object(resp.content) : std::nullopt;
  json report = json::object();
  for (const char* k : {"type", "components", "appearance", "function", "status"})
    report[k] = j && j->contains(k) ? ((*j)[k].is_string() ? (*j)[k].get<std::string>() : (*j)[k].dump()) : std::string();
  if (!j) report["note"] = "the model gave no JSON report; fields are empty (termination reason: " + reason + ")";
  return report;
}

}  // namespace sm::agent
