// agent.Agent: the VLM decision core. Runs one episode on its own thread: waits for the tool layer,
// memory and the first observation; routes skills through the skill gateway; builds the episode's
// fixed prompts; then per step waits for an observation newer than its last motion, asks memory
// for the context, runs the configured mode (step.hpp), executes the chosen tool through
// tools.Tools, and publishes a StepRecord and the EpisodeStatus. Guards: step limit, consecutive
// sensing (warning, then refusal), consecutive steps without an action, one motion per step.
#include <fcntl.h>
#include <unistd.h>

#include <atomic>
#include <cmath>
#include <condition_variable>
#include <ctime>
#include <filesystem>
#include <thread>

#include "json_text.hpp"
#include "manifest.hpp"
#include "prompt.hpp"
#include "router.hpp"
#include "spacemind/core/registry.hpp"
#include "spacemind/core/topics.hpp"
#include "step.hpp"
#include "tool_registry.hpp"
#include "vlm_client.hpp"

namespace sm::agent {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

class Agent : public Component {
 public:
  explicit Agent(Context ctx) : Component(std::move(ctx), info()) {}
  ~Agent() override { stop_episode(); }

  static const ComponentInfo& info() {
    static const ComponentInfo i{
        "agent.Agent",
        "the VLM decision core: one episode loop for the standard, ReAct and prospective modes",
        {
            ParamSpec::String("task", "rendezvous-hold-front", "manifest task"),
            ParamSpec::String("user_task", "", "free-task text (used when task is empty)"),
            ParamSpec::String("mode", "standard", "standard | react | prospective"),
            ParamSpec::String("satellite", "CAPSTONE", "target name (recorded)"),
            ParamSpec::String("condition", "C1", "initial condition (recorded)"),
            ParamSpec::String("episode_id", "", "empty: <task>-<satellite>-<mode>-<condition>-<time>"),
            ParamSpec::String("episode_dir", "", "frames/ and trace/ go here (empty: not written)"),
            ParamSpec::String("tool_profile", "", "empty: the task's default profile"),
            ParamSpec::String("models_file", vlm::default_models_file(), "model endpoints").fixed(),
            ParamSpec::String("model", "standin", "model alias"),
            ParamSpec::String("base_url", "", "overrides the model's base_url"),
            ParamSpec::Double("model_timeout_s", 0, "s", "overrides the model's timeout (0: keep)").range(0, 3600),
            ParamSpec::Int("max_steps", 50, "steps", "step limit").range(1, 1000),
            ParamSpec::Int("sensing_warn_after", 3, "steps", "consecutive sensing steps before the warning").range(1, 100),
            ParamSpec::Int("sensing_limit", 5, "steps", "consecutive sensing steps after which sensing is refused").range(1, 100),
            ParamSpec::Int("no_action_limit", 5, "steps", "consecutive steps without an action that end the episode").range(1, 100),
            ParamSpec::Double("observation_timeout_s", 10, "s", "longest wait for a new observation").range(0.1, 600),
            ParamSpec::Double("startup_timeout_s", 30, "s", "longest wait for services and the first frame").range(0.1, 600),
            ParamSpec::Double("tool_timeout_s", 30, "s", "longest wait for a tool result").range(0.1, 600),
            ParamSpec::Double("delta_v_budget_m", 0, "m", "commanded-translation budget shown to the model (0: none)").range(0, 1e6),
            ParamSpec::Int("keyframe_every", 10, "steps", "a key frame every N steps (plus the first and last)").range(1, 1000),
            ParamSpec::Bool("route", true, "ask the skill gateway (false: the task's declared skills)"),
            ParamSpec::Bool("auto_start", true, "start the episode when activated"),
            ParamSpec::String("manifest", skills::default_manifest_file(), "").fixed(),
            ParamSpec::String("skills_dirs", SM_SKILLS_DIR, "skill roots, ':'-separated").fixed(),
            ParamSpec::String("tool_profiles", sm::tools::default_tool_profiles_file(), "").fixed(),
        }};
    return i;
  }

 protected:
  void on_configure() override {
    std::vector<std::string> roots;
    std::string dirs = params().get_string("skills_dirs");
    for (std::size_t pos = 0; pos <= dirs.size();) {
      std::size_t e = dirs.find(':', pos);
      if (e == std::string::npos) e = dirs.size();
      if (e > pos) roots.push_back(dirs.substr(pos, e - pos));
      pos = e + 1;
    }
    catalogue_ = skills::load_catalogue(roots);
    profiles_ = sm::tools::ToolProfiles::load(params().get_string("tool_profiles"), {});
    manifest_ = skills::load_manifest(params().get_string("manifest"), catalogue_, profiles_.names());
    const std::string mode = params().get_string("mode");
    if (mode != "standard" && mode != "react" && mode != "prospective") throw std::runtime_error("mode must be standard, react or prospective");
    if (!params().get_string("task").empty() && !manifest_.tasks.count(params().get_string("task")))
      throw std::runtime_error("unknown task '" + params().get_string("task") + "'");
    images_ = std::make_unique<bus::Reader<::sm::Image>>(participant(), topics::kImage, bus::QosPreset::BulkImage,
                                                        [this](const ::sm::Image& i) { on_image(i); });
    lidar_ = std::make_unique<bus::Reader<::sm::Lidar>>(participant(), topics::kLidar, bus::QosPreset::Sensor,
                                                       [this](const ::sm::Lidar& l) { on_lidar(l); });
    tools_ = std::make_unique<bus::Client<::sm::ToolRequest, ::sm::ToolReply>>(participant(), topics::kToolService);
    memory_ = std::make_unique<bus::Client<::sm::MemoryRequest, ::sm::MemoryContext>>(participant(), topics::kMemoryService);
    router_ = std::make_unique<bus::Client<::sm::RouteRequest, ::sm::SkillRoute>>(participant(), topics::kRouteService);
    steps_ = advertise<::sm::StepRecord>(topics::kStepRecord, bus::QosSpec{true, false, 256});
    status_ = advertise<::sm::EpisodeStatus>(topics::kEpisodeStatus, bus::QosPreset::State);
  }
  void on_activate() override {
    if (params().get_bool("auto_start")) start_episode();
  }
  void on_deactivate() override { stop_episode(); }
  std::optional<CommandResult> on_command(const std::string& name, const nlohmann::json&) override {
    if (name == "start_episode") {
      if (running_) return CommandResult{false, "an episode is running"};
      start_episode();
      return CommandResult{true, "episode started"};
    }
    if (name == "abort_episode") {
      abort_ = true;
      cv_.notify_all();
      return CommandResult{true, "abort requested"};
    }
    return std::nullopt;
  }

 private:
  struct Observation {
    std::uint64_t stamp = 0;
    std::int64_t arrival_wall_ns = 0;  // this host's wall clock when the frame reached the agent
    std::string name;
    vlm::Image image;
  };
  struct LidarFrame {
    std::uint64_t stamp = 0;
    LidarSummary summary;
  };

  static std::string seconds(double s) {
    char b[32];
    std::snprintf(b, sizeof b, "%g s", s);
    return b;
  }

  // ---------------------------------------------------------------- sensors (middleware threads)
  void on_image(const ::sm::Image& i) {
    if (i.encoding() != "png" && i.encoding() != "jpeg") {
      count("images_unusable");
      return;
    }
    std::lock_guard<std::mutex> lock(mu_);
    if (latest_ && i.header().stamp_ns() <= latest_->stamp) return;
    Observation o;
    o.stamp = i.header().stamp_ns();
    o.arrival_wall_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch()).count();
    o.name = i.name();
    o.image.bytes.assign(i.data().begin(), i.data().end());
    o.image.mime = i.encoding() == "png" ? "image/png" : "image/jpeg";
    latest_ = std::move(o);
    cv_.notify_all();
  }
  void on_lidar(const ::sm::Lidar& l) {
    LidarFrame f;
    f.stamp = l.header().stamp_ns();
    f.summary = summarize_lidar(l.xyz().data(), l.xyz().size());
    std::lock_guard<std::mutex> lock(mu_);
    if (lidar_frame_ && f.stamp < lidar_frame_->stamp) return;
    lidar_frame_ = f;
    cv_.notify_all();
  }

  // An observation newer than `after` (0: any), within timeout; nullopt on timeout or abort.
  std::optional<Observation> wait_observation(std::uint64_t after, double timeout_s) {
    std::unique_lock<std::mutex> lock(mu_);
    bool got = cv_.wait_for(lock, std::chrono::duration<double>(timeout_s), [&] { return abort_ || (latest_ && latest_->stamp > after); });
    if (!got || abort_) return std::nullopt;
    return latest_;
  }
  // The LiDAR frame of the observation (same backend stamp), waiting briefly; else the latest.
  std::optional<LidarSummary> lidar_for(std::uint64_t stamp) {
    std::unique_lock<std::mutex> lock(mu_);
    cv_.wait_for(lock, std::chrono::milliseconds(200), [&] { return abort_ || (lidar_frame_ && lidar_frame_->stamp >= stamp); });
    if (!lidar_frame_) return std::nullopt;
    return lidar_frame_->summary;
  }

  // ---------------------------------------------------------------- episode thread
  void start_episode() {
    stop_episode();
    abort_ = false;
    running_ = true;
    thread_ = std::thread([this] {
      try {
        run_episode();
      } catch (const std::exception& e) {
        emit_event(::sm::Severity::SEVERITY_ERROR, "episode_crashed", e.what());
        finish(::sm::EPISODE_ABORTED, "aborted", std::string("internal error: ") + e.what());
      }
      running_ = false;
    });
  }
  void stop_episode() {
    abort_ = true;
    cv_.notify_all();
    if (thread_.joinable()) thread_.join();
  }

  ToolOutcome call_tool(const std::string& tool, const nlohmann::json& args) {
    ::sm::ToolRequest req;
    req.tool(tool);
    req.mcp_json(nlohmann::json({{"method", "tools/call"}, {"params", {{"name", tool}, {"arguments", args}}}}).dump());
    auto rep = tools_->call(req, bus::Millis(static_cast<long>(params().get_double("tool_timeout_s") * 1000)));
    if (!rep) return ToolOutcome{false, "the tool layer did not answer within " + seconds(params().get_double("tool_timeout_s")), nullptr, {}};
    return outcome_from_mcp(nlohmann::json::parse(rep->mcp_json(), nullptr, false));
  }

  void publish_status(::sm::EpisodeState state, unsigned step, const std::string& failure, const nlohmann::json& summary) {
    ::sm::EpisodeStatus s;
    s.episode_id(episode_id_);
    s.task(params().get_string("task"));
    s.satellite(params().get_string("satellite"));
    s.mode(params().get_string("mode"));
    s.condition(params().get_string("condition"));
    s.state(state);
    s.step(step);
    s.failure(failure);
    s.summary_json(summary.dump());
    s.delta_v_used_mps(delta_v_);
    status_->write(s);
  }

  void finish(::sm::EpisodeState state, const std::string& failure, const std::string& detail, nlohmann::json extra = nlohmann::json::object()) {
    extra["detail"] = detail;
    extra["steps"] = step_;
    extra["last_observation_stamp_ns"] = last_obs_stamp_;
    extra["delta_v_used_m"] = delta_v_;
    extra.emplace("terminated", false);
    publish_status(state, step_, failure, extra);
    emit_event(state == ::sm::EPISODE_ABORTED ? ::sm::Severity::SEVERITY_ERROR : ::sm::Severity::SEVERITY_INFO, "episode_ended",
               episode_id_ + ": " + (failure.empty() ? "terminated by the agent" : failure) + (detail.empty() ? "" : " (" + detail + ")"));
  }

  void write_frame(unsigned step, const Observation& o) {
    const std::string dir = params().get_string("episode_dir");
    if (dir.empty()) return;
    std::error_code ec;
    fs::create_directories(fs::path(dir) / "frames", ec);
    char name[32];
    std::snprintf(name, sizeof name, "step_%03u.%s", step, o.image.mime == "image/png" ? "png" : "jpg");
    fs::path path = fs::path(dir) / "frames" / name, tmp = path;
    tmp += ".tmp";
    int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (fd < 0) return;
    ssize_t w = ::write(fd, o.image.bytes.data(), o.image.bytes.size());
    ::fsync(fd);
    ::close(fd);
    if (w == static_cast<ssize_t>(o.image.bytes.size())) fs::rename(tmp, path, ec);
  }

  void run_episode() {
    const std::string task = params().get_string("task"), mode = params().get_string("mode");
    episode_id_ = params().get_string("episode_id");
    if (episode_id_.empty()) {
      char t[32];
      std::time_t now = std::time(nullptr);
      std::strftime(t, sizeof t, "%Y%m%d-%H%M%S", std::gmtime(&now));
      episode_id_ = task + "-" + params().get_string("satellite") + "-" + mode + "-" + params().get_string("condition") + "-" + t;
    }
    step_ = 0;
    delta_v_ = 0;
    last_obs_stamp_ = 0;
    const double startup = params().get_double("startup_timeout_s");
    const auto t0 = Clock::now();
    auto left = [&] { return std::max(0.0, startup - std::chrono::duration<double>(Clock::now() - t0).count()); };
    auto ms = [](double s) { return bus::Millis(static_cast<long>(s * 1000)); };
    if (!tools_->wait_for_service(ms(left()))) return finish(::sm::EPISODE_ABORTED, "aborted", "no tools endpoint (tools.Tools)");
    if (!memory_->wait_for_service(ms(left()))) return finish(::sm::EPISODE_ABORTED, "aborted", "no memory component");
    if (!steps_->wait_for_match(1, ms(left()))) return finish(::sm::EPISODE_ABORTED, "aborted", "nobody records the steps");
    const bool route = params().get_bool("route");
    if (route && !router_->wait_for_service(ms(left()))) return finish(::sm::EPISODE_ABORTED, "aborted", "no skill gateway");
    // A backend that captures on motion (AirSim) has nothing to show until commanded: after a short
    // wait, a zero motion through the tool layer asks it for a frame (not a step, not the model's).
    auto first = wait_observation(0, std::min(2.0, left()));
    if (!first && !abort_) {
      ToolOutcome o = call_tool("set_position", {{"dx", 0.0}, {"dy", 0.0}, {"dz", 0.0}});
      if (!o.ok) emit_event(::sm::Severity::SEVERITY_WARNING, "capture_request_failed", o.text);
      first = wait_observation(0, left());
    }
    if (!first) return finish(::sm::EPISODE_ABORTED, "aborted", "sensor_loss: no camera frame within " + seconds(startup) + " of start");

    // the visible tools, from the tool registry through tools.Tools, filtered by the profile
    const skills::TaskSpec* spec = task.empty() ? nullptr : &manifest_.tasks.at(task);
    const std::string profile_name = !params().get_string("tool_profile").empty() ? params().get_string("tool_profile")
                                     : spec ? spec->default_tool_profile
                                            : manifest_.free_task_tool_profile;
    const sm::tools::ToolProfile* profile = profiles_.find(profile_name);
    if (!profile) return finish(::sm::EPISODE_ABORTED, "aborted", "unknown tool profile '" + profile_name + "'");
    ::sm::ToolRequest list;
    list.mcp_json(R"({"method":"tools/list"})");
    auto lrep = tools_->call(list, ms(10));
    nlohmann::json listed = lrep ? nlohmann::json::parse(lrep->mcp_json(), nullptr, false) : nlohmann::json();
    if (!listed.is_object() || !listed.contains("tools")) return finish(::sm::EPISODE_ABORTED, "aborted", "tools/list failed");
    nlohmann::json mcp_tools = nlohmann::json::array();
    std::vector<std::string> visible;
    for (const auto& t : listed["tools"])
      if (profile->allows(t.value("name", ""))) mcp_tools.push_back(t), visible.push_back(t.value("name", ""));

    // skill routing (one call through the gateway; the task's declared skills when it does not answer)
    skills::Router local(manifest_, catalogue_);
    skills::RouteInput in{task, spec ? spec->user_task : params().get_string("user_task"), mode, profile_name, visible};
    std::sort(in.visible_tools.begin(), in.visible_tools.end());
    skills::RouteDecision decision = local.fallback(in, "router_invalid_json: the skill gateway did not answer");
    if (route) {
      ::sm::RouteRequest rr;
      rr.episode_id(episode_id_);
      rr.task(task);
      rr.user_task(in.user_task);
      rr.mode(mode);
      rr.tool_profile(profile_name);
      rr.visible_tools(visible);
      auto rep = router_->call(rr, ms(180));
      if (rep && rep->error().empty() && !rep->task_skill().empty()) {
        decision.primary = rep->task_skill();
        decision.helpers = rep->helper_skills();
        decision.reason = rep->reason();
        decision.fallback_used = rep->fallback_used();
      }
    } else {
      decision.reason = "declared skills (routing off)";
    }
    ModePrompts prompts;
    if (mode == "prospective") {
      prompts.planner = episode_prompt(manifest_, catalogue_, mode, "planner", decision, {}, mcp_tools);
      prompts.selector = episode_prompt(manifest_, catalogue_, mode, "selector", decision, {}, mcp_tools);
      prompts.main.tools = openai_tools(mcp_tools);  // the actions' schemas
    } else {
      prompts.main = episode_prompt(manifest_, catalogue_, mode, "main", decision, {}, mcp_tools);
    }

    // the model client and its trace
    vlm::ModelConfig cfg = vlm::load_model_config(params().get_string("models_file"), params().get_string("model"));
    if (!params().get_string("base_url").empty()) cfg.base_url = params().get_string("base_url");
    if (params().get_double("model_timeout_s") > 0) cfg.timeout_s = params().get_double("model_timeout_s");
    std::shared_ptr<vlm::TraceWriter> trace;
    if (!params().get_string("episode_dir").empty()) trace = std::make_shared<vlm::TraceWriter>(params().get_string("episode_dir") + "/trace");
    vlm::Client client(cfg, trace);
    StepRunner runner(client, [this](const std::string& t, const nlohmann::json& a) { return call_tool(t, a); });
    client.warm_up(first->image);  // before the first step, not during it

    nlohmann::json route_json = {{"task_skill", decision.primary}, {"helper_skills", decision.helpers}, {"reason", decision.reason},
                                 {"fallback_used", decision.fallback_used}};
    publish_status(::sm::EPISODE_STARTING, 0, "", {{"route", route_json}, {"tool_profile", profile_name}, {"model", cfg.alias}});
    emit_event(::sm::Severity::SEVERITY_INFO, "episode_started",
               episode_id_ + ": " + task + " / " + mode + ", skills " + decision.primary + (decision.fallback_used ? " (fallback)" : ""));

    const int max_steps = static_cast<int>(params().get_int("max_steps"));
    int sensing_run = 0, idle_run = 0;
    std::string last_sensing_tool;
    std::uint64_t after = 0;  // the next observation must be newer than this
    Observation obs = *first;
    bool have_obs = true;
    std::size_t prompt_bytes_total = 0;
    auto t_prev_ready = Clock::now();
    double prev_model_s = 0, prev_tool_s = 0, prev_client_s = 0;
    nlohmann::json summary = {{"route", route_json}, {"tool_profile", profile_name}, {"model", cfg.alias}};
    for (int step = 1; step <= max_steps; ++step) {
      if (abort_) return finish(::sm::EPISODE_ABORTED, "aborted", "abort requested", summary);
      const auto t_observe = Clock::now();
      const bool fresh = !have_obs;  // a new frame was needed (the previous step moved)
      if (!have_obs) {
        auto o = wait_observation(after, params().get_double("observation_timeout_s"));
        if (!o) {
          if (abort_) return finish(::sm::EPISODE_ABORTED, "aborted", "abort requested", summary);
          return finish(::sm::EPISODE_ABORTED, "aborted",
                        "sensor_loss: no new observation within " + seconds(params().get_double("observation_timeout_s")) + "; holding", summary);
        }
        obs = *o;
      }
      have_obs = false;
      step_ = static_cast<unsigned>(step);
      last_obs_stamp_ = obs.stamp;
      auto lidar = lidar_for(obs.stamp);
      const double observe_s = std::chrono::duration<double>(Clock::now() - t_observe).count();
      // the backend's share: capture stamp -> frame here (render, encode, Redis, gateway), when its
      // stamps are this host's wall clock (the simulator's and AirSim's are)
      const double capture_age_s = (obs.arrival_wall_ns - static_cast<std::int64_t>(obs.stamp)) / 1e9;
      const double capture_s = !fresh ? 0.0 : (capture_age_s >= 0 && capture_age_s < 60) ? capture_age_s : std::nan("");
      // memory through the previous step
      std::string memory_text;
      ::sm::MemoryRequest mreq;
      mreq.episode_id(episode_id_);
      mreq.through_step(static_cast<std::uint32_t>(step - 1));
      if (step > 1) {
        if (auto m = memory_->call(mreq, ms(5))) memory_text = m->text();
        else emit_event(::sm::Severity::SEVERITY_WARNING, "memory_timeout", "no memory context for step " + std::to_string(step));
      }
      StepContext ctx;
      ctx.user_task = in.user_task;
      ctx.lidar_text = profile->passive_lidar_text;
      if (lidar) ctx.lidar = *lidar;
      ctx.code_guidance = profile->code_guidance;
      if (sensing_run >= params().get_int("sensing_warn_after")) ctx.sensing_warning_tool = last_sensing_tool, ctx.sensing_count = sensing_run;
      ctx.delta_v_budget_m = params().get_double("delta_v_budget_m");
      ctx.delta_v_used_m = delta_v_;
      StepInput si;
      si.step = static_cast<unsigned>(step);
      si.mode = mode;
      si.task_text = task_text(ctx);
      si.memory = memory_text;
      si.image = obs.image;
      si.prompts = &prompts;
      si.sensing_blocked = sensing_run >= params().get_int("sensing_limit");
      si.metadata = {{"episode_id", episode_id_}, {"step", step}, {"task_name", task}, {"run_mode", mode}, {"tool_profile", profile_name},
                     {"activated_skills", mode == "prospective" ? prompts.planner.skill_names : prompts.main.skill_names}};
      if (step == 1 || step % params().get_int("keyframe_every") == 0) write_frame(static_cast<unsigned>(step), obs);
      // framework overhead: the wall time from the previous step's prompt being ready to this one's,
      // minus the model's own time (HTTP round trips) in between: tool execution, capture,
      // transport, memory, prompt and image preparation
      const auto t_ready = Clock::now();
      const double overhead_s =
          step > 1 ? std::chrono::duration<double>(t_ready - t_prev_ready).count() - prev_model_s : std::nan("");
      StepResult r = runner.run(si);
      t_prev_ready = t_ready;
      const double tool_s = prev_tool_s, client_s = prev_client_s;
      prev_model_s = r.model_latency_s;
      prev_tool_s = r.tool_s;
      prev_client_s = r.client_prep_s;
      prompt_bytes_total += r.prompt_bytes;

      // bookkeeping
      ::sm::StepRecord rec;
      rec.episode_id(episode_id_);
      rec.step(static_cast<std::uint32_t>(step));
      rec.mode(mode);
      rec.range_m(lidar && lidar->nearest_m ? *lidar->nearest_m : std::nan(""));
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
      steps_->write(rec);
      publish_status(::sm::EPISODE_RUNNING, static_cast<unsigned>(step), "", {{"tool", rec.tool()}});
      count("steps");

      if (!r.action) {
        ++idle_run;
        if (r.model_failed) count("model_failures");
        if (idle_run >= params().get_int("no_action_limit")) {
          write_frame(static_cast<unsigned>(step), obs);
          return finish(::sm::EPISODE_FAILED, "no_tool_calls",
                        std::to_string(idle_run) + " consecutive steps without an action (last: " + r.hold_reason + ")", summary);
        }
        have_obs = true;  // nothing moved: the same observation stands
        continue;
      }
      idle_run = 0;
      const std::string tool = r.action->tool;
      if (is_terminate(tool)) {
        write_frame(static_cast<unsigned>(step), obs);
        summary["terminated"] = true;
        summary["termination_reason"] = r.action->arguments.value("reason", "");
        if (task == "inspection-diagnosis") summary["report"] = inspection_report(client, prompts, si, summary["termination_reason"]);
        summary["prompt_bytes_mean"] = prompt_bytes_total / static_cast<std::size_t>(step);
        return finish(::sm::EPISODE_SUCCEEDED, "", "terminated by the agent", summary);
      }
      if (is_motion(tool)) {
        sensing_run = 0;
        if (tool == "set_position" && r.action->outcome.ok)
          for (const char* k : {"dx", "dy", "dz"}) delta_v_ += std::fabs(r.action->arguments.value(k, 0.0));
        const auto& st = r.action->outcome.structured;
        std::uint64_t seen = st.is_object() ? st.value("observation_stamp_ns", 0ull) : 0ull;
        const bool sent_unobserved = st.is_object() && st.value("sent", false) && !st.value("completed", true);
        if (r.action->outcome.ok) after = std::max(obs.stamp, seen > 0 ? seen - 1 : obs.stamp);
        else if (sent_unobserved) after = obs.stamp;  // it went out but nothing was seen: wait for a frame
        else have_obs = true;  // refused: nothing moved
        const double budget = params().get_double("delta_v_budget_m");
        if (budget > 0 && delta_v_ > budget) {
          summary["prompt_bytes_mean"] = prompt_bytes_total / static_cast<std::size_t>(step);
          return finish(::sm::EPISODE_FAILED, "delta_v_exceeded", "commanded translation exceeds the budget", summary);
        }
      } else {
        ++sensing_run;  // any sensing tool: the model must move or terminate after a few
        last_sensing_tool = tool;
        have_obs = true;  // sensing does not move the spacecraft
      }
    }
    summary["prompt_bytes_mean"] = prompt_bytes_total / static_cast<std::size_t>(std::max(1u, step_));
    finish(::sm::EPISODE_FAILED, "timeout", "the " + std::to_string(max_steps) + "-step limit was reached", summary);
  }

  // The structured five-field inspection report, asked once after termination.
  nlohmann::json inspection_report(vlm::Client& client, const ModePrompts& prompts, const StepInput& si, const std::string& reason) {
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
    auto resp = client.chat(r);
    auto j = resp.ok ? vlm::extract_json_object(resp.content) : std::nullopt;
    nlohmann::json report = nlohmann::json::object();
    for (const char* k : {"type", "components", "appearance", "function", "status"})
      report[k] = j && j->contains(k) ? ((*j)[k].is_string() ? (*j)[k].get<std::string>() : (*j)[k].dump()) : std::string();
    if (!j) report["note"] = "the model gave no JSON report; fields are empty (termination reason: " + reason + ")";
    return report;
  }

  std::vector<skills::Skill> catalogue_;
  sm::tools::ToolProfiles profiles_;
  skills::Manifest manifest_;
  std::unique_ptr<bus::Reader<::sm::Image>> images_;
  std::unique_ptr<bus::Reader<::sm::Lidar>> lidar_;
  std::unique_ptr<bus::Client<::sm::ToolRequest, ::sm::ToolReply>> tools_;
  std::unique_ptr<bus::Client<::sm::MemoryRequest, ::sm::MemoryContext>> memory_;
  std::unique_ptr<bus::Client<::sm::RouteRequest, ::sm::SkillRoute>> router_;
  std::unique_ptr<bus::Writer<::sm::StepRecord>> steps_;
  std::unique_ptr<bus::Writer<::sm::EpisodeStatus>> status_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::optional<Observation> latest_;
  std::optional<LidarFrame> lidar_frame_;
  std::atomic<bool> abort_{false}, running_{false};
  std::thread thread_;
  std::string episode_id_;
  unsigned step_ = 0;
  double delta_v_ = 0;
  std::uint64_t last_obs_stamp_ = 0;
};
SM_REGISTER_COMPONENT(Agent)

}  // namespace sm::agent
