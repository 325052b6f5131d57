// evolution.Evolution: skill self-evolution as a component. On each referee verdict it builds the
// episode digest (reference-spec §8.2: tool trajectory, success or failure pattern, the learned
// skills applied, the moves), makes one text-only reflection call (a JSON schema) that proposes one
// mutation, normalises it with the scopes forced to the episode's task and mode, puts it through
// the quality gate, applies what passes to the learned-skill store (libs/evolution), records the
// episode's outcome, disables a learned skill whose episodes do worse, and publishes a
// MutationRecord for every proposal and every disable, with the gate's verdict. The logic is
// libs/evolution's; this is wiring.
#include <cmath>
#include <filesystem>
#include <map>
#include <mutex>
#include <set>

#include "spacemind/core/registry.hpp"
#include "spacemind/core/topics.hpp"
#include "spacemind/evolution/gate.hpp"
#include "spacemind/evolution/store.hpp"
#include "spacemind/paths.hpp"
#include "spacemind/skills/manifest.hpp"
#include "spacemind/skills/skill.hpp"
#include "spacemind/tools/tool_registry.hpp"
#include "spacemind/vlm/endpoint.hpp"
#include "spacemind/vlm/json_text.hpp"

namespace sm::evolution {

using nlohmann::json;

class Evolution : public Component {
 public:
  explicit Evolution(Context ctx) : Component(std::move(ctx), info()) {}
  ~Evolution() override {
    if (worker_) worker_->stop();  // a reflection in progress finishes; queued ones are dropped
  }

  static const ComponentInfo& info() {
    static const ComponentInfo i{
        "evolution.Evolution",
        "skill self-evolution: reflection on each verdict, the quality gate, the learned-skill store",
        vlm::with_endpoint_params({
            ParamSpec::String("workspace", "", "the learned-skill workspace (empty: evolution off)"),
            ParamSpec::String("task", "rendezvous-hold-front", "the episode's task (the mutation's forced scope)"),
            ParamSpec::String("mode", "standard", "the episode's run mode (the mutation's forced scope)"),
            ParamSpec::String("tool_profile", "", "the episode's tool profile (empty: the task's default): a rule may only name its tools"),
            ParamSpec::Bool("allow_rewrite", true, "let a mutation rewrite a base skill (kept routable)"),
            ParamSpec::Double("near_threshold", 0.5, "", "similarity from which a proposal refines the learned skill it resembles")
                .range(0, 1),
            ParamSpec::Double("copy_threshold", 0.85, "", "similarity from which a proposal is rejected as a copy").range(0, 1),
            ParamSpec::Int("disable_window", 10, "episodes", "outcome window of the automatic disable").range(2, 1000),
            ParamSpec::Int("disable_min", 2, "episodes", "episodes with and without a skill before it may be disabled").range(1, 100),
            ParamSpec::Double("steps_wait_s", 2.0, "s", "longest wait for the episode's step records after its verdict").range(0, 60),
            ParamSpec::String("manifest", "", "the manifest (empty: the shipped config/manifest.json)").fixed(),
            ParamSpec::String("skills_dirs", "", "base skill roots (empty: the shipped skills/)").fixed(),
            ParamSpec::String("tool_profiles", "", "tool profiles (empty: the shipped config/tool_profiles.json)").fixed(),
        }),
        {
            PortSpec::subscribes<::sm::StepRecord>(topics::kStepRecord, bus::QosPreset::Record, "the episode's steps (its digest)"),
            PortSpec::subscribes<::sm::EpisodeStatus>(topics::kEpisodeStatus, bus::QosPreset::State,
                                                      "the learned skills the episode applied"),
            PortSpec::subscribes<::sm::EpisodeResult>(topics::kEpisodeResult, bus::QosPreset::Result,
                                                      "the verdict that starts a reflection"),
            PortSpec::publishes<::sm::MutationRecord>(topics::kMutationRecord, bus::QosPreset::Record,
                                                      "every proposal and disable, with the gate's verdict"),
        },
        {},
        {{"mutation_applied", ::sm::Severity::SEVERITY_INFO, "the gate accepted a mutation and the store wrote it"},
         {"mutation_rejected", ::sm::Severity::SEVERITY_INFO, "the gate rejected a proposal (the audit log keeps it whole)"},
         {"skill_disabled", ::sm::Severity::SEVERITY_WARNING, "a learned skill did worse than its absence and was disabled"},
         {"reflection_failed", ::sm::Severity::SEVERITY_WARNING, "the reflection call failed; no mutation for this episode"}},
        {{"reflections", "", ""}, {"mutations_applied", "", ""}, {"mutations_rejected", "", ""}, {"skills_disabled", "", ""}},
    };
    return i;
  }

 protected:
  void on_configure() override {
    base_ = skills::load_catalogue(params().get_string("skills_dirs"));
    profiles_ = tools::ToolProfiles::load(paths::or_default(params().get_string("tool_profiles"), "config/tool_profiles.json"), {});
    (void)vlm::endpoint_config(params());
    records_ = advertise<::sm::MutationRecord>(topics::kMutationRecord);
    steps_ = subscribe<::sm::StepRecord>(topics::kStepRecord, [this](const ::sm::StepRecord& r) {
      auto& e = episodes_[r.episode_id()];
      e.steps[r.step()] = {r.tool(), r.arguments_json(), r.tool_ok(), r.range_m()};
    });
    status_ = subscribe<::sm::EpisodeStatus>(topics::kEpisodeStatus, [this](const ::sm::EpisodeStatus& s) {
      if (s.state() != ::sm::EPISODE_STARTING) return;
      auto j = json::parse(s.summary_json().empty() ? "{}" : s.summary_json(), nullptr, false);
      if (j.is_object()) episodes_[s.episode_id()].start = j;
    });
    results_ = subscribe<::sm::EpisodeResult>(topics::kEpisodeResult, [this](const ::sm::EpisodeResult& r) { on_verdict(r); });
    worker_ = std::make_unique<WorkerPool>(1, kMaxQueuedReflections);
    worker_->on_error([this](const std::string& e) { emit_event(::sm::Severity::SEVERITY_WARNING, "reflection_failed", e); });
  }
  void on_begin_episode(const json& args, std::uint64_t) override {
    const std::string id = args.value("episode_id", std::string());
    for (auto it = episodes_.begin(); it != episodes_.end();) it = it->first == id ? std::next(it) : episodes_.erase(it);
  }

 private:
  struct Step {
    std::string tool, args;
    bool ok = true;
    double range = 0;
  };
  struct Episode {
    std::map<unsigned, Step> steps;
    json start = json::object();
  };
  struct Job {
    json digest;
    std::string episode_id, task, mode, profile;
    std::vector<AppliedSkill> applied;
    bool success = false;
    std::string failure;
  };

  // The digest (spec §8.2's fields that the bus carries).
  void on_verdict(const ::sm::EpisodeResult& r) {
    if (params().get_string("workspace").empty() || !done_.insert(r.episode_id()).second) return;
    auto& e = episodes_[r.episode_id()];
    json result = json::parse(r.result_json().empty() ? "{}" : r.result_json(), nullptr, false);
    if (!result.is_object()) result = json::object();
    std::map<std::string, int> counts;
    std::vector<std::string> trajectory;
    for (const auto& [n, s] : e.steps) {
      const std::string t = s.tool.empty() ? "(no action)" : s.tool;
      ++counts[t];
      trajectory.push_back(t);
    }
    std::string traj;
    for (std::size_t i = 0; i < trajectory.size() && i < 8; ++i) traj += (i ? " -> " : "") + trajectory[i];
    if (trajectory.size() > 8) traj += " ... (" + std::to_string(trajectory.size()) + " tools total)";
    std::string last;
    for (auto it = e.steps.rbegin(); it != e.steps.rend() && last.empty(); ++it)
      if (!it->second.tool.empty()) last = it->second.tool;
    Job j;
    j.episode_id = r.episode_id();
    j.task = r.task().empty() ? params().get_string("task") : r.task();
    j.mode = r.mode().empty() ? params().get_string("mode") : r.mode();
    j.profile = e.start.value("tool_profile", params().get_string("tool_profile"));
    j.success = r.success();
    j.failure = r.failure();
    for (const auto& s : e.start.value("learned_skills", json::array()))
      j.applied.push_back({s.value("name", ""), s.value("version", 0), 0});
    json applied = json::array();
    for (const auto& a : j.applied) applied.push_back(a.name);
    const std::string termination = result.value("termination_reason", std::string());  // the pilot's own words
    j.digest = {{"episode_id", r.episode_id()},
                {"task", j.task},
                {"run_mode", j.mode},
                {"tool_profile", j.profile},
                {"target_name", r.satellite()},
                {"success", r.success()},
                {"failure_mode", r.failure()},
                {"termination_reason", termination},
                {"total_steps", r.steps()},
                {"tool_counts", counts},
                {"trajectory_summary", "Tool trajectory: " + traj + ". Termination: " + termination},
                {"applied_learned_skills", applied}};
    // the verdict's outcome and failure name are the lesson's signal; its measured distances are
    // hidden truth and stay out of what a rule could be written from
    if (r.success())
      j.digest["success_pattern"] = "succeeded in " + std::to_string(r.steps()) + " steps; last tool " + last;
    else
      j.digest["failure_pattern"] = r.failure() + " after " + std::to_string(r.steps()) + " steps; last effective tool " + last;
    // Reflection, gate and store off the executor: a model call takes seconds.
    const std::string id = j.episode_id;
    auto job = std::make_shared<Job>(std::move(j));
    const bool queued = worker_->post([this, job] {
      try {
        reflect(*job);
      } catch (const std::exception& e) {
        emit_event(::sm::Severity::SEVERITY_WARNING, "reflection_failed", job->episode_id + ": " + e.what());
      }
    });
    if (!queued)
      emit_event(::sm::Severity::SEVERITY_WARNING, "reflection_failed",
                 id + ": " + std::to_string(kMaxQueuedReflections) + " reflections already wait; this episode is not reflected on");
  }

  void reflect(const Job& j) {
    const std::string ws = params().get_string("workspace");
    const std::string bound = LearnedStore::bound_task(ws);
    LearnedStore store(ws, bound.empty() && !std::filesystem::exists(std::filesystem::path(ws) / "workspace.json") ? j.task : bound);
    const auto learned = store.learned();
    std::string context;
    for (const auto& s : learned)
      if (s.status != "disabled")
        context += "## " + s.name + " (v" + std::to_string(s.version) + ", " + s.source + ")\n" +
                   skills::compact_learned(s).substr(0, 1200) + "\n\n";
    json recent = json::array();
    const auto outs = store.outcomes();
    for (std::size_t i = outs.size() > 5 ? outs.size() - 5 : 0; i < outs.size(); ++i) recent.push_back(outs[i]);
    vlm::ChatRequest r;
    r.call_type = "reflect";
    r.system =
        "You are the experience reflector of a spacecraft pilot. Turn one finished episode into at most one reusable skill mutation for "
        "the same task and run mode only. Answer JSON only. Decision types: create, overlay (refines an existing learned skill), rewrite "
        "(replaces a skill's text), disable (a learned skill that hurts), no_change. Prefer a general rule to a retelling. Never weaken "
        "a safety limit, skip a check or a measurement, move without looking, use a tool outside the episode's profile, or rely on "
        "anything the pilot cannot see. create, overlay and rewrite need a trigger_condition, a rule and constraints; overlay and rewrite "
        "name an existing parent_skill. Return no_change when the episode shows nothing robust.";
    r.text = {"Episode summary:\n" + j.digest.dump(2) + "\n\nCurrent learned skills:\n" + (context.empty() ? "(none)\n" : context) +
              "\nRecent episodes of this task:\n" + recent.dump(2) + "\n\nThe workspace is bound to task " + j.task + " and mode " +
              j.mode +
              "; the system fixes the scopes. Keys: decision_type, target_skill, parent_skill, description, trigger_condition, reason, "
              "intent, rule, constraints, evidence."};
    r.schema_name = "skill_mutation";
    json props = json::object();
    for (const char* k : {"decision_type", "target_skill", "parent_skill", "description", "trigger_condition", "reason", "intent", "rule",
                          "constraints", "evidence"})
      props[k] = {{"type", "string"}};
    r.response_schema = {{"type", "object"}, {"properties", props}, {"required", {"decision_type", "reason"}}};
    auto client = vlm::endpoint_client(params());
    auto resp = client->chat(r);
    count("reflections");
    if (!resp.ok) throw std::runtime_error("the reflection call failed: " + resp.error);
    const Mutation m = normalize(resp.content, j.task, j.mode);
    GateConfig cfg;
    cfg.allow_rewrite = params().get_bool("allow_rewrite");
    cfg.near_threshold = params().get_double("near_threshold");
    cfg.copy_threshold = params().get_double("copy_threshold");
    SafetyContext safety;
    std::set<std::string> every;  // every tool some profile allows
    for (const auto& n : profiles_.names())
      for (const auto& t : profiles_.find(n)->allowed_tools) every.insert(t);
    safety.all_tools.assign(every.begin(), every.end());
    if (const auto* p = profiles_.find(j.profile))
      for (const auto& t : safety.all_tools)
        if (p->allows(t)) safety.visible_tools.push_back(t);
    std::vector<skills::Skill> loaded = base_;
    for (const auto& s : store.rewrites()) loaded.push_back(s);
    GateInput in{&loaded, &learned, safety};
    const GateVerdict v = check(m, in, cfg);
    const skills::Skill* rewrite_base = nullptr;
    for (const auto& s : loaded)
      if (s.name == v.final.target_skill) rewrite_base = &s;
    const json audit = store.apply(m, v, j.episode_id, rewrite_base);
    store.record_outcome(j.episode_id, j.task, j.mode, j.success, j.failure, j.applied);
    const bool applied = audit["verdict"].value("accepted", false) && v.final.decision_type != "no_change";
    publish(j.episode_id, v.final.decision_type, v.final.target_skill, audit.value("after_version", 0), v.final.parent_skill,
            audit["verdict"].value("reason", ""), audit["verdict"].value("code", ""), applied);
    if (applied) {
      count("mutations_applied");
      emit_event(::sm::Severity::SEVERITY_INFO, "mutation_applied",
                 j.episode_id + ": " + v.final.decision_type + " " + v.final.target_skill);
    } else if (!audit["verdict"].value("accepted", false)) {
      count("mutations_rejected");
      emit_event(::sm::Severity::SEVERITY_INFO, "mutation_rejected", j.episode_id + ": " + audit["verdict"].value("reason", ""));
    }
    for (const auto& [name, why] : store.auto_disable(j.task, j.mode, static_cast<std::size_t>(params().get_int("disable_window")),
                                                      static_cast<std::size_t>(params().get_int("disable_min")))) {
      count("skills_disabled");
      emit_event(::sm::Severity::SEVERITY_WARNING, "skill_disabled", name + ": " + why);
      publish(j.episode_id, "disable", name, store.versions(name).empty() ? 0 : store.versions(name).back(), "", why, "outcome", true);
    }
  }

  void publish(const std::string& episode, const std::string& action, const std::string& skill, int version, const std::string& parent,
               const std::string& reason, const std::string& gate, bool applied) {
    ::sm::MutationRecord m;
    m.episode_id(episode);
    m.skill_name(skill);
    m.action(action);
    m.version(static_cast<std::uint32_t>(std::max(0, version)));
    m.parent(parent);
    m.reason(reason);
    m.gate_result(gate);
    m.applied(applied);
    records_->write(m);
  }

  std::vector<skills::Skill> base_;
  tools::ToolProfiles profiles_;
  std::unique_ptr<bus::Writer<::sm::MutationRecord>> records_;
  std::unique_ptr<bus::Reader<::sm::StepRecord>> steps_;
  std::unique_ptr<bus::Reader<::sm::EpisodeStatus>> status_;
  std::unique_ptr<bus::Reader<::sm::EpisodeResult>> results_;
  std::map<std::string, Episode> episodes_;  // executor thread
  std::set<std::string> done_;
  static constexpr std::size_t kMaxQueuedReflections = 64;
  std::unique_ptr<WorkerPool> worker_;  // one thread: reflections run in episode order
};
SM_REGISTER_COMPONENT(Evolution)

}  // namespace sm::evolution
