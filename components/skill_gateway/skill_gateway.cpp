// skill_gateway.Gateway: routes skills for an episode. On a RouteRequest it makes one text-only
// model call (task, mode, tool profile, visible tools, candidate catalogue), validates the answer
// against the manifest's rules and the visible tools, falls back to the task's declared skills on
// anything else, replies with a SkillRoute and publishes the same record for ground and recorder.
#include <condition_variable>
#include <deque>
#include <thread>

#include "manifest.hpp"
#include "router.hpp"
#include "spacemind/core/registry.hpp"
#include "spacemind/core/topics.hpp"
#include "tool_registry.hpp"
#include "vlm_client.hpp"

namespace sm::skills {

using nlohmann::json;

class Gateway : public Component {
 public:
  explicit Gateway(Context ctx) : Component(std::move(ctx), info()) {}
  ~Gateway() override { stop_worker(); }

  static const ComponentInfo& info() {
    static const ComponentInfo i{
        "skill_gateway.Gateway",
        "routes task and helper skills for each episode with one model call, validated, with fallback",
        {
            ParamSpec::String("manifest", default_manifest_file(), "the manifest (tasks, modes, gateway)").fixed(),
            ParamSpec::String("skills_dirs", SM_SKILLS_DIR, "skill roots, ':'-separated, first wins").fixed(),
            ParamSpec::String("tool_profiles", sm::tools::default_tool_profiles_file(), "tool profiles file").fixed(),
            ParamSpec::String("models_file", vlm::default_models_file(), "model endpoints file").fixed(),
            ParamSpec::String("model", "standin", "model alias in models_file"),
            ParamSpec::String("base_url", "", "overrides the model's base_url (empty: keep)"),
            ParamSpec::Double("timeout_s", 0, "s", "overrides the model's request timeout (0: keep)").range(0, 3600),
            ParamSpec::Int("max_attempts", 0, "", "overrides the model's attempts (0: keep)").range(0, 20),
            ParamSpec::String("trace_dir", "", "model-call trace folder (empty: no trace)"),
        }};
    return i;
  }

 protected:
  void on_configure() override {
    std::vector<std::string> roots;
    std::string dirs = params().get_string("skills_dirs");
    for (std::size_t pos = 0; pos <= dirs.size();) {
      std::size_t end = dirs.find(':', pos);
      if (end == std::string::npos) end = dirs.size();
      if (end > pos) roots.push_back(dirs.substr(pos, end - pos));
      pos = end + 1;
    }
    catalogue_ = load_catalogue(roots);
    profiles_ = sm::tools::ToolProfiles::load(params().get_string("tool_profiles"), {});
    manifest_ = load_manifest(params().get_string("manifest"), catalogue_, profiles_.names());
    router_ = std::make_unique<Router>(manifest_, catalogue_);
    make_client();
    records_ = advertise<::sm::SkillRoute>(topics::kSkillRoute, bus::QosPreset::State);
    server_ = std::make_unique<bus::Server<::sm::RouteRequest, ::sm::SkillRoute>>(
        participant(), topics::kRouteService, [this](const ::sm::RouteRequest& req, std::function<void(::sm::SkillRoute)> reply) {
          std::lock_guard<std::mutex> lock(mu_);
          queue_.emplace_back(req, std::move(reply));
          cv_.notify_one();
        });
    worker_ = std::thread([this] { work(); });
  }
  void on_param_changed(const std::string& name) override {
    if (name == "model" || name == "base_url" || name == "timeout_s" || name == "max_attempts" || name == "trace_dir") make_client();
  }

 private:
  void make_client() {
    vlm::ModelConfig cfg = vlm::load_model_config(params().get_string("models_file"), params().get_string("model"));
    if (!params().get_string("base_url").empty()) cfg.base_url = params().get_string("base_url");
    if (params().get_double("timeout_s") > 0) cfg.timeout_s = params().get_double("timeout_s");
    if (params().get_int("max_attempts") > 0) cfg.max_attempts = static_cast<int>(params().get_int("max_attempts"));
    std::shared_ptr<vlm::TraceWriter> trace;
    if (!params().get_string("trace_dir").empty()) trace = std::make_shared<vlm::TraceWriter>(params().get_string("trace_dir"));
    auto client = std::make_shared<vlm::Client>(cfg, trace);
    std::lock_guard<std::mutex> lock(mu_);
    client_ = client;
  }

  void stop_worker() {
    {
      std::lock_guard<std::mutex> lock(mu_);
      stopping_ = true;
      cv_.notify_all();
    }
    if (worker_.joinable()) worker_.join();
  }

  // Model calls run here, not on the executor: a slow model must not stop heartbeats.
  void work() {
    for (;;) {
      std::pair<::sm::RouteRequest, std::function<void(::sm::SkillRoute)>> item;
      std::shared_ptr<vlm::Client> client;
      {
        std::unique_lock<std::mutex> lock(mu_);
        cv_.wait(lock, [&] { return stopping_ || !queue_.empty(); });
        if (stopping_) return;
        item = std::move(queue_.front());
        queue_.pop_front();
        client = client_;
      }
      ::sm::SkillRoute rec = route(item.first, *client);
      item.second(rec);
      records_->write(rec);
    }
  }

  ::sm::SkillRoute route(const ::sm::RouteRequest& req, vlm::Client& client) {
    ::sm::SkillRoute rec;
    rec.episode_id(req.episode_id());
    rec.task(req.task());
    rec.mode(req.mode());
    RouteInput in;
    in.task_name = req.task();
    in.mode = req.mode().empty() ? "standard" : req.mode();
    rec.mode(in.mode);
    auto task = manifest_.tasks.find(req.task());
    if (!req.task().empty() && task == manifest_.tasks.end()) {
      rec.error("unknown task '" + req.task() + "'");
      emit_event(::sm::Severity::SEVERITY_ERROR, "route_refused", rec.error());
      return rec;
    }
    if (!manifest_.modes.count(in.mode)) {
      rec.error("unknown mode '" + in.mode + "'");
      emit_event(::sm::Severity::SEVERITY_ERROR, "route_refused", rec.error());
      return rec;
    }
    in.user_task = task != manifest_.tasks.end() ? task->second.user_task : req.user_task();
    in.tool_profile = !req.tool_profile().empty() ? req.tool_profile()
                      : task != manifest_.tasks.end() ? task->second.default_tool_profile
                                                      : manifest_.free_task_tool_profile;
    const sm::tools::ToolProfile* profile = profiles_.find(in.tool_profile);
    if (!profile) {
      rec.error("unknown tool profile '" + in.tool_profile + "'");
      emit_event(::sm::Severity::SEVERITY_ERROR, "route_refused", rec.error());
      return rec;
    }
    rec.tool_profile(in.tool_profile);
    if (req.visible_tools().empty()) in.visible_tools = profile->allowed_tools;
    else
      for (const auto& t : req.visible_tools())
        if (profile->allows(t)) in.visible_tools.push_back(t);
    std::sort(in.visible_tools.begin(), in.visible_tools.end());

    vlm::ChatRequest call;
    call.call_type = "skill_route";
    call.system = router_->system_prompt();
    call.text = {router_->user_message(in).dump(2)};
    call.schema_name = "skill_route";
    call.response_schema = router_->reply_schema();
    call.metadata = {{"episode_id", req.episode_id()}, {"task_name", in.task_name}, {"run_mode", in.mode}, {"tool_profile", in.tool_profile}};
    vlm::ChatResponse r = client.chat(call);
    count("routing_calls");
    RouteDecision d = r.ok ? router_->decide(in, r.content) : router_->decide(in, std::nullopt, r.error);
    if (d.fallback_used) {
      count("fallbacks");
      emit_event(::sm::Severity::SEVERITY_WARNING, "route_fallback", d.reason);
    }
    rec.task_skill(d.primary);
    rec.helper_skills(d.helpers);
    rec.mode_skills(d.mode_skills);
    rec.reason(d.reason);
    rec.fallback_used(d.fallback_used);
    rec.candidate_count(static_cast<std::uint32_t>(d.candidate_count));
    rec.raw_response(d.raw_response);
    return rec;
  }

  std::vector<Skill> catalogue_;
  sm::tools::ToolProfiles profiles_;
  Manifest manifest_;
  std::unique_ptr<Router> router_;
  std::unique_ptr<bus::Writer<::sm::SkillRoute>> records_;
  std::unique_ptr<bus::Server<::sm::RouteRequest, ::sm::SkillRoute>> server_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::deque<std::pair<::sm::RouteRequest, std::function<void(::sm::SkillRoute)>>> queue_;
  std::shared_ptr<vlm::Client> client_;
  bool stopping_ = false;
  std::thread worker_;
};
SM_REGISTER_COMPONENT(Gateway)

}  // namespace sm::skills
