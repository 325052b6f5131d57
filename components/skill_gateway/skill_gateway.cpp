// skill_gateway.Gateway: routes skills for an episode. On a RouteRequest it makes one text-only
// model call (task, mode, tool profile, visible tools, candidate catalogue), validates the answer
// against the manifest's rules and the visible tools, falls back to the task's declared skills on
// anything else, replies with a SkillRoute and publishes the same record for ground and recorder.
#include <chrono>
#include <cstdio>
#include <memory>
#include <mutex>

#include "spacemind/core/registry.hpp"
#include "spacemind/core/topics.hpp"
#include "spacemind/paths.hpp"
#include "spacemind/skill_gateway/router.hpp"
#include "spacemind/skills/manifest.hpp"
#include "spacemind/tools/tool_registry.hpp"
#include "spacemind/vlm/endpoint.hpp"

namespace sm::skills {

using nlohmann::json;

class Gateway : public Component {
 public:
  explicit Gateway(Context ctx) : Component(std::move(ctx), info()) {}
  ~Gateway() override {
    if (worker_) worker_->stop();  // a routing call in progress finishes; queued ones are dropped
  }

  static const ComponentInfo& info() {
    static const ComponentInfo i{
        "skill_gateway.Gateway",
        "routes task and helper skills for each episode with one model call, validated, with fallback",
        vlm::with_endpoint_params({
            ParamSpec::String("manifest", "", "the manifest: tasks, modes, gateway (empty: the shipped config/manifest.json)").fixed(),
            ParamSpec::String("skills_dirs", "", "skill roots, ':'-separated, first wins (empty: the shipped skills/)").fixed(),
            ParamSpec::String("tool_profiles", "", "tool profiles file (empty: the shipped config/tool_profiles.json)").fixed(),
            ParamSpec::Double("route_call_timeout_s", 60, "s",
                              "longest wait for the routing model call, retries included; then the declared skills")
                .range(0.1, 3600),
        }),
        {PortSpec::serves<::sm::RouteRequest, ::sm::SkillRoute>(topics::kRouteService, "routes one episode's skills"),
         PortSpec::publishes<::sm::SkillRoute>(topics::kSkillRoute, bus::QosPreset::State, "every routing decision, as a record")},
        {},
        {{"route_fallback", ::sm::Severity::SEVERITY_WARNING, "the model's answer was unusable: the task's declared skills"},
         {"route_refused", ::sm::Severity::SEVERITY_ERROR, "no route: unknown task, mode or tool profile"}},
        {{"routing_calls", "", "model calls made"},
         {"fallbacks", "", "routes that fell back"},
         {"declared_routes", "", "routes with routing off"}}};
    return i;
  }

 protected:
  void on_configure() override {
    catalogue_ = load_catalogue(params().get_string("skills_dirs"));
    profiles_ = sm::tools::ToolProfiles::load(paths::or_default(params().get_string("tool_profiles"), "config/tool_profiles.json"), {});
    manifest_ = load_manifest(paths::or_default(params().get_string("manifest"), "config/manifest.json"), catalogue_, profiles_.names());
    router_ = std::make_unique<Router>(manifest_, catalogue_);
    make_client();
    worker_ = std::make_unique<WorkerPool>(1, kMaxQueuedRoutes);
    records_ = advertise<::sm::SkillRoute>(topics::kSkillRoute);
    server_ = serve<::sm::RouteRequest, ::sm::SkillRoute>(
        topics::kRouteService, [this](const ::sm::RouteRequest& req, std::function<void(::sm::SkillRoute)> reply) {
          // model calls run on the worker, not the executor: a slow model must not stop heartbeats
          auto answer = std::make_shared<std::function<void(::sm::SkillRoute)>>(std::move(reply));
          if (worker_->post([this, req, answer] { work(req, *answer); })) return;
          ::sm::SkillRoute busy;
          busy.episode_id(req.episode_id());
          busy.error(std::to_string(kMaxQueuedRoutes) + " routing requests already wait: ask again");
          (*answer)(busy);
        });
  }
  void on_param_changed(const std::string& name) override {
    if (vlm::is_endpoint_param(name)) make_client();
  }

 private:
  void make_client() {
    std::shared_ptr<vlm::Client> client = vlm::endpoint_client(params());
    std::lock_guard<std::mutex> lock(mu_);
    client_ = client;
  }

  void work(const ::sm::RouteRequest& req, const std::function<void(::sm::SkillRoute)>& reply) {
    std::shared_ptr<vlm::Client> client;
    {
      std::lock_guard<std::mutex> lock(mu_);
      client = client_;
    }
    ::sm::SkillRoute rec = route(req, *client);
    reply(rec);
    records_->write(rec);
  }

  ::sm::SkillRoute route(const ::sm::RouteRequest& req, vlm::Client& client) {
    ::sm::SkillRoute rec;
    rec.episode_id(req.episode_id());
    rec.learned_skills(req.learned_skills());  // the record lists every skill the episode's prompt holds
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
    in.tool_profile = !req.tool_profile().empty()     ? req.tool_profile()
                      : task != manifest_.tasks.end() ? task->second.default_tool_profile
                                                      : manifest_.free_task_tool_profile;
    const sm::tools::ToolProfile* profile = profiles_.find(in.tool_profile);
    if (!profile) {
      rec.error("unknown tool profile '" + in.tool_profile + "'");
      emit_event(::sm::Severity::SEVERITY_ERROR, "route_refused", rec.error());
      return rec;
    }
    rec.tool_profile(in.tool_profile);
    if (req.visible_tools().empty())
      in.visible_tools = profile->allowed_tools;
    else
      for (const auto& t : req.visible_tools())
        if (profile->allows(t)) in.visible_tools.push_back(t);
    std::sort(in.visible_tools.begin(), in.visible_tools.end());

    if (req.declared_only()) {
      count("declared_routes");
      return record(rec, router_->fallback(in, "declared skills (routing off)"));
    }
    vlm::ChatRequest call;
    call.call_type = "skill_route";
    call.system = router_->system_prompt();
    call.text = {router_->user_message(in).dump(2)};
    call.schema_name = "skill_route";
    call.response_schema = router_->reply_schema();
    call.metadata = {
        {"episode_id", req.episode_id()}, {"task_name", in.task_name}, {"run_mode", in.mode}, {"tool_profile", in.tool_profile}};
    // A model that does not answer in time gets the declared skills, like one that answers badly.
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(params().get_double("route_call_timeout_s"));
    client.set_cancel([deadline] { return std::chrono::steady_clock::now() > deadline; });
    vlm::ChatResponse r = client.chat(call);
    client.set_cancel(nullptr);
    if (!r.ok && r.error == "cancelled") {
      char b[96];
      std::snprintf(b, sizeof b, "no answer within route_call_timeout_s (%g s)", params().get_double("route_call_timeout_s"));
      r.error = b;
    }
    count("routing_calls");
    RouteDecision d = r.ok ? router_->decide(in, r.content) : router_->decide(in, std::nullopt, r.error);
    if (d.fallback_used) {
      count("fallbacks");
      emit_event(::sm::Severity::SEVERITY_WARNING, "route_fallback", d.reason);
    }
    return record(rec, d);
  }

  static ::sm::SkillRoute record(::sm::SkillRoute rec, const RouteDecision& d) {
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
  std::mutex mu_;
  std::shared_ptr<vlm::Client> client_;  // under mu_: set_param replaces it while a call uses the old one
  static constexpr std::size_t kMaxQueuedRoutes = 64;
  std::unique_ptr<WorkerPool> worker_;  // after what its tasks use, before the server that posts to it
  std::unique_ptr<bus::Server<::sm::RouteRequest, ::sm::SkillRoute>> server_;
};
SM_REGISTER_COMPONENT(Gateway)

}  // namespace sm::skills
