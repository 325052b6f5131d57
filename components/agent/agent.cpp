// agent.Agent: the VLM decision core, as DDS wiring around the episode logic (src/episode.hpp).
// It implements the episode's interfaces on the bus: observations (camera, LiDAR, control's
// delta-v ledger), the tool endpoint, memory, the skill gateway, and a sink that publishes
// StepRecord and EpisodeStatus and writes key frames. One episode runs on its own thread.
#include <atomic>
#include <condition_variable>
#include <ctime>
#include <filesystem>
#include <thread>

#include "episode.hpp"
#include "spacemind/core/registry.hpp"
#include "spacemind/core/topics.hpp"
#include "spacemind/evolution/store.hpp"
#include "spacemind/paths.hpp"
#include "spacemind/record/episode_record.hpp"
#include "spacemind/skills/modes.hpp"
#include "spacemind/vlm/endpoint.hpp"

namespace sm::agent {

namespace {
bus::Millis ms(double s) { return bus::Millis(static_cast<long>(s * 1000)); }
}  // namespace

class Agent : public Component {
 public:
  explicit Agent(Context ctx) : Component(std::move(ctx), info()) {}
  ~Agent() override { stop_episode(); }

  static const ComponentInfo& info() {
    static const ComponentInfo i{
        "agent.Agent",
        "the VLM decision core: one episode loop for the standard, ReAct and prospective modes",
        vlm::with_endpoint_params({
            ParamSpec::String("task", "rendezvous-hold-front", "manifest task"),
            ParamSpec::String("user_task", "", "free-task text (used when task is empty)"),
            ParamSpec::String("mode", "standard", "standard | react | prospective").one_of(skills::reasoning_modes()),
            ParamSpec::String("satellite", "CAPSTONE", "target name (recorded)"),
            ParamSpec::String("condition", "C1", "initial condition (recorded)"),
            ParamSpec::String("episode_id", "", "empty: <task>-<satellite>-<mode>-<condition>-<time>"),
            ParamSpec::String("episode_dir", "", "frames/ go here (empty: not written)"),
            ParamSpec::String("tool_profile", "", "empty: the task's default profile"),
            ParamSpec::Int("max_steps", 50, "steps", "step limit").range(1, 1000),
            ParamSpec::Int("sensing_warn_after", 3, "steps", "consecutive sensing steps before the warning").range(1, 100),
            ParamSpec::Int("sensing_limit", 5, "steps", "consecutive sensing steps after which sensing is refused").range(1, 100),
            ParamSpec::Int("no_action_limit", 5, "steps", "consecutive steps without an action that end the episode").range(1, 100),
            ParamSpec::Double("observation_timeout_s", 10, "s", "longest wait for a new observation").range(0.1, 600),
            ParamSpec::Double("startup_timeout_s", 30, "s", "longest wait for services and the first frame").range(0.1, 600),
            ParamSpec::Double("tool_timeout_s", 30, "s", "longest wait for a tool result").range(0.1, 600),
            ParamSpec::Double("route_timeout_s", 180, "s", "longest wait for the skill gateway's route").range(0.1, 3600),
            ParamSpec::Double("max_wall_s", 0, "s", "wall-clock limit of an episode, ended as wall_time_exceeded (0: none)")
                .range(0, 86400),
            ParamSpec::Int("keyframe_every", 10, "steps", "a key frame every N steps (plus the first and last)").range(1, 1000),
            ParamSpec::Bool("route", true, "ask the skill gateway to route (false: it gives the task's declared skills)"),
            ParamSpec::Bool("auto_start", true, "start the episode when activated"),
            ParamSpec::String("learned_workspace", "",
                              "self-evolution: the learned-skill workspace whose skills this episode may apply (empty: none)"),
            ParamSpec::Int("learned_top_k", 3, "", "self-evolution: learned skills applied at most").range(0, 20),
            ParamSpec::String("manifest", "", "the manifest (empty: the shipped config/manifest.json)").fixed(),
            ParamSpec::String("skills_dirs", "", "skill roots, ':'-separated (empty: the shipped skills/)").fixed(),
            ParamSpec::String("tool_profiles", "", "tool profiles (empty: the shipped config/tool_profiles.json)").fixed(),
        }),
        {
            PortSpec::subscribes<::sm::Image>(topics::kImage, bus::QosPreset::BulkImage, "the observation (kept as it came, PNG or JPEG)"),
            PortSpec::subscribes<::sm::Lidar>(topics::kLidar, bus::QosPreset::State, "the scan of each observation"),
            PortSpec::subscribes<::sm::DeltaVLedger>(topics::kDeltaVLedger, bus::QosPreset::State,
                                                     "control's ledger (the prompt's budget line)"),
            PortSpec::subscribes<::sm::MotionStop>(topics::kMotionStop, bus::QosPreset::State,
                                                   "control's e-stop: no decision while it is engaged"),
            PortSpec::calls<::sm::ToolRequest, ::sm::ToolReply>(topics::kToolService, "tools/list and tools/call through tools.Tools"),
            PortSpec::calls<::sm::MemoryRequest, ::sm::MemoryContext>(topics::kMemoryService, "the memory context before each step"),
            PortSpec::calls<::sm::RouteRequest, ::sm::SkillRoute>(topics::kRouteService, "the episode's skills"),
            PortSpec::publishes<::sm::StepRecord>(topics::kStepRecord, bus::QosPreset::Record, "one record per decision step"),
            PortSpec::publishes<::sm::EpisodeStatus>(topics::kEpisodeStatus, bus::QosPreset::State, "starting, each step, the ending"),
        },
        {{"start_episode", "{}", "starts an episode (refused while one runs)"},
         {"abort_episode", "{}", "ends the running episode as aborted"}},
        {{"episode_started", ::sm::Severity::SEVERITY_INFO, "routing done, the first step follows"},
         {"episode_ended", ::sm::Severity::SEVERITY_INFO, "terminated, failed (INFO) or aborted (ERROR)"},
         {"episode_crashed", ::sm::Severity::SEVERITY_ERROR, "an internal error ended the episode"},
         {"capture_request_failed", ::sm::Severity::SEVERITY_WARNING, "the zero motion asking a backend for its first frame failed"},
         {"memory_timeout", ::sm::Severity::SEVERITY_WARNING, "memory did not answer; the step runs without context"},
         {"persist_failed", ::sm::Severity::SEVERITY_ERROR, "a key frame could not be written"},
         {"paused_for_estop", ::sm::Severity::SEVERITY_WARNING,
          "the operator's e-stop is engaged: the episode waits (no model call, no step) until it is released"}},
        {{"steps", "", "decision steps"},
         {"model_failures", "", "steps whose model call failed"},
         {"images_unusable", "", "frames neither PNG nor JPEG"}},
        {roles::kStartsEpisodes},
    };
    return i;
  }

 protected:
  void on_configure() override {
    catalogue_ = skills::load_catalogue(params().get_string("skills_dirs"));
    profiles_ = tools::ToolProfiles::load(paths::or_default(params().get_string("tool_profiles"), "config/tool_profiles.json"), {});
    manifest_ =
        skills::load_manifest(paths::or_default(params().get_string("manifest"), "config/manifest.json"), catalogue_, profiles_.names());
    if (!params().get_string("task").empty() && !manifest_.tasks.count(params().get_string("task")))
      throw std::runtime_error("unknown task '" + params().get_string("task") + "'");
    (void)vlm::endpoint_config(params());  // a wrong model or models file fails here, not mid-episode
    images_ = subscribe_direct<::sm::Image>(topics::kImage, [this](const ::sm::Image& i) { on_image(i); });
    lidar_ = subscribe_direct<::sm::Lidar>(topics::kLidar, [this](const ::sm::Lidar& l) { on_lidar(l); });
    ledger_ = subscribe_direct<::sm::DeltaVLedger>(topics::kDeltaVLedger, [this](const ::sm::DeltaVLedger& l) { on_ledger(l); });
    stop_ = subscribe_direct<::sm::MotionStop>(topics::kMotionStop, [this](const ::sm::MotionStop& m) {
      {
        std::lock_guard<std::mutex> lock(mu_);
        estop_ = m.engaged();
      }
      cv_.notify_all();
    });
    tools_ = client<::sm::ToolRequest, ::sm::ToolReply>(topics::kToolService);
    memory_ = client<::sm::MemoryRequest, ::sm::MemoryContext>(topics::kMemoryService);
    router_ = client<::sm::RouteRequest, ::sm::SkillRoute>(topics::kRouteService);
    steps_ = advertise<::sm::StepRecord>(topics::kStepRecord);
    status_ = advertise<::sm::EpisodeStatus>(topics::kEpisodeStatus);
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
  // Warm episodes: what the last episode saw is dropped (a frame, scan or ledger stamped before
  // not_before_ns is the last episode's), then {"start": true} starts the new one.
  void on_begin_episode(const nlohmann::json& args, std::uint64_t not_before_ns) override {
    if (running_) {  // the last episode's thread is finishing (its verdict is out): a bounded wait
      std::unique_lock<std::mutex> lock(mu_);
      if (!ended_cv_.wait_for(lock, std::chrono::seconds(5), [&] { return !running_.load(); }))
        throw std::runtime_error("an episode is running");
    }
    if (thread_.joinable()) thread_.join();
    {
      std::lock_guard<std::mutex> lock(mu_);
      // what came in after not_before (the reset scene's first frame, control's fresh ledger) stays
      if (latest_ && latest_->stamp < not_before_ns) latest_.reset();
      if (lidar_frame_ && lidar_frame_->stamp < not_before_ns) lidar_frame_.reset();
      if (ledger_seen_ && ledger_stamp_ < not_before_ns) ledger_seen_.reset();
      not_before_ns_ = not_before_ns;
    }
    if (args.value("start", false)) start_episode();
  }

 private:
  struct LidarFrame {
    std::uint64_t stamp = 0;
    lidar::Summary summary;
  };

  // ---------------------------------------------------------------- sensors (middleware threads)
  void on_image(const ::sm::Image& i) {
    if (i.encoding() != "png" && i.encoding() != "jpeg") {
      count("images_unusable");
      return;
    }
    std::lock_guard<std::mutex> lock(mu_);
    if ((latest_ && i.header().stamp_ns() <= latest_->stamp) || i.header().stamp_ns() < not_before_ns_) return;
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
    LidarFrame f{l.header().stamp_ns(), lidar::summarize(l.xyz())};
    std::lock_guard<std::mutex> lock(mu_);
    if ((lidar_frame_ && f.stamp < lidar_frame_->stamp) || f.stamp < not_before_ns_) return;
    lidar_frame_ = f;
    cv_.notify_all();
  }
  void on_ledger(const ::sm::DeltaVLedger& l) {
    Ledger x{l.used(), l.budget(), l.unit(), l.motions(), l.last_command_id()};
    std::lock_guard<std::mutex> lock(mu_);
    if (l.header().stamp_ns() < not_before_ns_) return;
    // a ledger of this episode replaces the last episode's (control reset it), then the later motion wins
    if (!ledger_seen_ || ledger_stamp_ < not_before_ns_ || x.last_command_id >= ledger_seen_->last_command_id) {
      ledger_seen_ = x;
      ledger_stamp_ = l.header().stamp_ns();
    }
  }

  // ---------------------------------------------------------------- the episode's interfaces on the bus
  struct BusObservations : Observations {
    Agent& a;
    explicit BusObservations(Agent& x) : a(x) {}
    std::optional<Observation> next(std::uint64_t after, double timeout_s) override {
      std::unique_lock<std::mutex> lock(a.mu_);
      // the operator's e-stop: no decision (no model call, no step) until it is released; the wait
      // for the observation starts then
      if (a.estop_) {
        lock.unlock();
        a.emit_event(::sm::Severity::SEVERITY_WARNING, "paused_for_estop",
                     "the e-stop is engaged: waiting for its release before the next step");
        lock.lock();
        a.cv_.wait(lock, [&] { return a.abort_ || !a.estop_; });
        if (a.abort_) return std::nullopt;
      }
      bool got = a.cv_.wait_for(lock, std::chrono::duration<double>(timeout_s),
                                [&] { return a.abort_ || (a.latest_ && a.latest_->stamp > after); });
      if (!got || a.abort_) return std::nullopt;
      return a.latest_;
    }
    std::optional<lidar::Summary> lidar_for(std::uint64_t stamp) override {
      std::unique_lock<std::mutex> lock(a.mu_);
      a.cv_.wait_for(lock, std::chrono::milliseconds(200), [&] { return a.abort_ || (a.lidar_frame_ && a.lidar_frame_->stamp >= stamp); });
      if (!a.lidar_frame_) return std::nullopt;
      return a.lidar_frame_->summary;
    }
    std::optional<Ledger> ledger() override {
      std::lock_guard<std::mutex> lock(a.mu_);
      if (a.ledger_stamp_ < a.not_before_ns_) return std::nullopt;
      return a.ledger_seen_;
    }
  };

  struct BusTools : ToolLayer {
    Agent& a;
    explicit BusTools(Agent& x) : a(x) {}
    bool ready(double timeout_s) override { return a.tools_->wait_for_service(ms(timeout_s)); }
    std::optional<json> list(double timeout_s) override {
      ::sm::ToolRequest req;
      req.mcp_json(R"({"method":"tools/list"})");
      auto rep = a.tools_->call(req, ms(timeout_s));
      if (!rep) return std::nullopt;
      json j = json::parse(rep->mcp_json(), nullptr, false);
      if (j.is_discarded()) return std::nullopt;
      return j;
    }
    ToolOutcome call(const std::string& tool, const json& args) override {
      ::sm::ToolRequest req;
      req.tool(tool);
      req.mcp_json(json({{"method", "tools/call"}, {"params", {{"name", tool}, {"arguments", args}}}}).dump());
      const double timeout = a.params().get_double("tool_timeout_s");
      auto rep = a.tools_->call(req, ms(timeout));
      if (!rep) {
        char b[80];
        std::snprintf(b, sizeof b, "the tool layer did not answer within %g s", timeout);
        return ToolOutcome{false, b, nullptr, {}};
      }
      return outcome_from_mcp(json::parse(rep->mcp_json(), nullptr, false));
    }
  };

  struct BusMemory : MemoryService {
    Agent& a;
    explicit BusMemory(Agent& x) : a(x) {}
    bool ready(double timeout_s) override { return a.memory_->wait_for_service(ms(timeout_s)); }
    std::optional<std::string> context(const std::string& episode_id, unsigned through_step) override {
      ::sm::MemoryRequest req;
      req.episode_id(episode_id);
      req.through_step(through_step);
      auto m = a.memory_->call(req, ms(5));
      if (!m) return std::nullopt;
      return m->text();
    }
  };

  struct BusRouting : SkillRouting {
    Agent& a;
    explicit BusRouting(Agent& x) : a(x) {}
    bool ready(double timeout_s) override { return a.router_->wait_for_service(ms(timeout_s)); }
    std::optional<Route> route(const RouteQuery& q, std::string* error) override {
      ::sm::RouteRequest rr;
      rr.episode_id(q.episode_id);
      rr.task(q.task);
      rr.user_task(q.user_task);
      rr.mode(q.mode);
      rr.tool_profile(q.tool_profile);
      rr.visible_tools(q.visible_tools);
      rr.declared_only(q.declared_only);
      rr.learned_skills(q.learned);
      const double timeout =
          q.timeout_s > 0 ? std::min(q.timeout_s, a.params().get_double("route_timeout_s")) : a.params().get_double("route_timeout_s");
      auto rep = a.router_->call(rr, ms(timeout));
      if (!rep) {
        char b[80];
        std::snprintf(b, sizeof b, "the skill gateway did not answer within %g s", timeout);
        *error = b;
        return std::nullopt;
      }
      if (!rep->error().empty() || rep->task_skill().empty()) {
        *error = rep->error().empty() ? "the skill gateway gave no task skill" : rep->error();
        return std::nullopt;
      }
      return Route{rep->task_skill(), rep->helper_skills(), rep->reason(), rep->fallback_used()};
    }
  };

  struct BusSink : EpisodeSink {
    Agent& a;
    explicit BusSink(Agent& x) : a(x) {}
    bool ready(double timeout_s) override { return a.steps_->wait_for_match(1, ms(timeout_s)); }
    void step(::sm::StepRecord& record) override { a.steps_->write(record); }
    void status(::sm::EpisodeStatus& s) override { a.status_->write(s); }
    void event(::sm::Severity severity, const std::string& id, const std::string& message) override { a.emit_event(severity, id, message); }
    void key_frame(unsigned step, const Observation& o) override {
      const std::string dir = a.params().get_string("episode_dir");
      if (dir.empty()) return;
      std::string err;
      if (!record::write_frame(dir, record::frame_name(step, o.image.mime), o.image.bytes, &err))
        a.emit_event(::sm::Severity::SEVERITY_ERROR, "persist_failed", err);
    }
    void count(const std::string& counter) override { a.count(counter); }
  };

  // ---------------------------------------------------------------- episode thread
  void start_episode() {
    stop_episode();
    abort_ = false;
    running_ = true;
    thread_ = std::thread([this] {
      EpisodeConfig cfg = config();
      try {
        retrieve_learned(cfg);
        auto model = vlm::endpoint_client(params());
        cfg.model_alias = model->config().alias;
        cfg.model_id = model->config().model;
        BusObservations observations{*this};
        BusTools tools{*this};
        BusMemory memory{*this};
        BusRouting routing{*this};
        BusSink sink{*this};
        SteadyClock clock;
        EpisodeRunner runner(cfg, manifest_, catalogue_, profiles_, Interfaces{*model, observations, tools, memory, routing, sink, clock});
        runner.run(abort_);
      } catch (const std::exception& e) {
        emit_event(::sm::Severity::SEVERITY_ERROR, "episode_crashed", e.what());
        ::sm::EpisodeStatus s = aborted_status(cfg, std::string("internal error: ") + e.what());
        status_->write(s);
      }
      {
        std::lock_guard<std::mutex> lock(mu_);
        running_ = false;
      }
      ended_cv_.notify_all();
    });
  }
  void stop_episode() {
    abort_ = true;
    cv_.notify_all();
    if (thread_.joinable()) thread_.join();
  }

  // Self-evolution: the top-k learned skills of the workspace for this task and mode, ranked by
  // their trigger against the task and the recent failures (libs/evolution/store.hpp).
  void retrieve_learned(EpisodeConfig& cfg) const {
    const std::string ws = params().get_string("learned_workspace");
    // no workspace yet: nothing learned (and a reader creates none: the evolution component binds it)
    if (ws.empty() || params().get_int("learned_top_k") == 0 || !std::filesystem::exists(std::filesystem::path(ws) / "workspace.json"))
      return;
    const std::string bound = evolution::LearnedStore::bound_task(ws);
    if (!bound.empty() && bound != cfg.task)
      throw std::runtime_error("learned workspace " + ws + " is bound to task " + bound + ", not " + cfg.task);
    evolution::LearnedStore store(ws, bound);
    const auto picked = store.retrieve(cfg.task, cfg.mode, cfg.user_task + " " + store.recent_failures(cfg.task, cfg.mode),
                                       static_cast<std::size_t>(params().get_int("learned_top_k")));
    const auto all = store.learned();
    for (const auto& p : picked)
      for (const auto& s : all)
        if (s.name == p.name) cfg.learned.push_back(s), cfg.learned_scores.push_back(p.score);
  }

  EpisodeConfig config() const {
    EpisodeConfig c;
    c.task = params().get_string("task");
    c.user_task = params().get_string("user_task");
    c.mode = params().get_string("mode");
    c.satellite = params().get_string("satellite");
    c.condition = params().get_string("condition");
    c.episode_id = params().get_string("episode_id");
    if (c.episode_id.empty()) {
      char t[32];
      std::time_t now = std::time(nullptr);
      std::strftime(t, sizeof t, "%Y%m%d-%H%M%S", std::gmtime(&now));
      c.episode_id = c.task + "-" + c.satellite + "-" + c.mode + "-" + c.condition + "-" + t;
    }
    c.tool_profile = params().get_string("tool_profile");
    c.max_steps = static_cast<int>(params().get_int("max_steps"));
    c.sensing_warn_after = static_cast<int>(params().get_int("sensing_warn_after"));
    c.sensing_limit = static_cast<int>(params().get_int("sensing_limit"));
    c.no_action_limit = static_cast<int>(params().get_int("no_action_limit"));
    c.observation_timeout_s = params().get_double("observation_timeout_s");
    c.startup_timeout_s = params().get_double("startup_timeout_s");
    c.keyframe_every = static_cast<int>(params().get_int("keyframe_every"));
    c.route = params().get_bool("route");
    c.max_wall_s = params().get_double("max_wall_s");
    return c;
  }

  std::vector<skills::Skill> catalogue_;
  tools::ToolProfiles profiles_;
  skills::Manifest manifest_;
  std::unique_ptr<bus::Client<::sm::ToolRequest, ::sm::ToolReply>> tools_;
  std::unique_ptr<bus::Client<::sm::MemoryRequest, ::sm::MemoryContext>> memory_;
  std::unique_ptr<bus::Client<::sm::RouteRequest, ::sm::SkillRoute>> router_;
  std::unique_ptr<bus::Writer<::sm::StepRecord>> steps_;
  std::unique_ptr<bus::Writer<::sm::EpisodeStatus>> status_;
  std::mutex mu_;
  std::condition_variable cv_, ended_cv_;
  std::uint64_t not_before_ns_ = 0;  // warm episodes: older samples are the last episode's
  std::uint64_t ledger_stamp_ = 0;
  std::optional<Observation> latest_;
  std::optional<LidarFrame> lidar_frame_;
  std::optional<Ledger> ledger_seen_;
  std::atomic<bool> abort_{false}, running_{false};
  bool estop_ = false;  // mu_: control's e-stop is engaged
  // the readers after the state their middleware-thread callbacks touch, so they are destroyed first
  std::unique_ptr<bus::Reader<::sm::Image>> images_;
  std::unique_ptr<bus::Reader<::sm::Lidar>> lidar_;
  std::unique_ptr<bus::Reader<::sm::DeltaVLedger>> ledger_;
  std::unique_ptr<bus::Reader<::sm::MotionStop>> stop_;
  std::thread thread_;
};
SM_REGISTER_COMPONENT(Agent)

}  // namespace sm::agent
