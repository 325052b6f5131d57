// referee.Referee: the only component that sees hidden truth (PoseTruth). It follows the episode's
// step records and status; when the episode ends it waits (bounded) for the truth of the last
// observation, judges, publishes an EpisodeResult and writes summary.json (temp + fsync + rename).
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <thread>

#include "referee.hpp"
#include "spacemind/core/registry.hpp"
#include "spacemind/core/topics.hpp"
#include "spacemind/lidar/summary.hpp"
#include "spacemind/paths.hpp"
#include "spacemind/record/episode_record.hpp"
#include "spacemind/safe_name.hpp"
#include "spacemind/vlm/endpoint.hpp"
#include "spacemind/vlm/json_text.hpp"

namespace sm::referee {

class Referee : public Component {
 public:
  explicit Referee(Context ctx) : Component(std::move(ctx), info()) {}
  static const ComponentInfo& info() {
    static const ComponentInfo i{
        "referee.Referee",
        "judges each episode from hidden truth: distance band, overhead cone, collisions, delta-v, inspection rubric",
        vlm::with_endpoint_params({
            ParamSpec::String("satellite", "CAPSTONE", "the target (inspection truth)"),
            ParamSpec::String("condition", "C1", "recorded in the result"),
            ParamSpec::String("protocol", "spacemind", "paper or spacemind: whose semantics the numbers follow (recorded)")
                .one_of({"paper", "spacemind"}),
            ParamSpec::String("condition_set", "",
                              "the initial conditions' variant: paper or reference-code (empty: the protocol's; recorded)"),
            ParamSpec::String("anomaly", "none", "the target's anomaly variant (inspection truth: status, components)"),
            ParamSpec::String("episode_dir", "", "where summary.json is written (empty: not written)"),
            ParamSpec::String("manifest", "", "tasks and their evaluation profiles (empty: the shipped config/manifest.json)").fixed(),
            ParamSpec::String("annotations_dir", "", "inspection annotations, <satellite>.json (empty: the shipped config/annotations)")
                .fixed(),
            ParamSpec::Double("truth_wait_s", 3.0, "s", "longest wait for truth newer than the last command and observation").range(0, 60),
            ParamSpec::Double("inspection_max_m", 8.0, "m", "inspection: the farthest a report may be given from the surface")
                .range(0.1, 100),
            ParamSpec::Double("view_half_angle_deg", 20.0, "deg", "inspection: the target's centre within this angle of the boresight")
                .range(1, 90),
            ParamSpec::String("judge", "rubric",
                              "inspection: rubric (deterministic) or llm (adds a model judge's score beside the rubric's)")
                .one_of({"rubric", "llm"})
                .fixed(),
            ParamSpec::String("verdict", "truth",
                              "truth: the referee judges from hidden truth; operator: where no truth exists (the lab), the episode "
                              "waits for an operator_verdict command and the result is marked as the operator's")
                .one_of({"truth", "operator"}),
            ParamSpec::Double("operator_wait_s", 3600, "s",
                              "verdict=operator: longest wait for the operator's verdict (then no_operator_verdict)")
                .range(1, 86400),
        }),
        {
            PortSpec::subscribes<::sm::PoseTruth>(topics::kPoseTruth, bus::QosPreset::State,
                                                  "hidden truth (only the referee reads it); reliable, the latest kept for a late reader"),
            PortSpec::subscribes<::sm::Lidar>(topics::kLidar, bus::QosPreset::State,
                                              "the nearest return, when the truth has no surface distance"),
            PortSpec::subscribes<::sm::StepRecord>(topics::kStepRecord, bus::QosPreset::Record, "step counts"),
            PortSpec::subscribes<::sm::EpisodeStatus>(topics::kEpisodeStatus, bus::QosPreset::State, "the episode's start and end"),
            PortSpec::subscribes<::sm::DeltaVLedger>(topics::kDeltaVLedger, bus::QosPreset::State,
                                                     "control's delta-v ledger (the one figure)"),
            PortSpec::publishes<::sm::EpisodeResult>(topics::kEpisodeResult, bus::QosPreset::Result, "the verdict (also in summary.json)"),
        },
        {{"operator_verdict",
          R"j({"episode_id": "...", "success": true|false, "failure": "reason (when not a success)", "distance_m": 0.9, "score": 0-100, "notes": "..."})j",
          "verdict=operator: the operator's verdict on the episode that waits for one (distance measured by hand; score for an "
          "inspection)"}},
        {{"episode_judged", ::sm::Severity::SEVERITY_INFO, "a verdict (WARNING when the episode failed)"},
         {"awaiting_operator_verdict", ::sm::Severity::SEVERITY_WARNING,
          "verdict=operator: the episode ended and waits for the operator's verdict"},
         {"truth_late", ::sm::Severity::SEVERITY_WARNING, "judged without the last observation's truth"},
         {"ledger_late", ::sm::Severity::SEVERITY_WARNING, "judged without control's ledger for the last motion"},
         {"overclaim", ::sm::Severity::SEVERITY_WARNING, "the agent said it was done and the referee says it failed"},
         {"no_inspection_truth", ::sm::Severity::SEVERITY_ERROR, "the inspection truth could not be read"},
         {"persist_failed", ::sm::Severity::SEVERITY_ERROR, "summary.json could not be written"}},
        {{"truth_samples", "", ""}, {"successes", "", ""}, {"failures", "", ""}},
        {roles::kJudges}};
    return i;
  }

 protected:
  void on_configure() override {
    manifest_ = nlohmann::json::parse(read(paths::or_default(params().get_string("manifest"), "config/manifest.json")), nullptr, false);
    if (manifest_.is_discarded()) throw std::runtime_error("manifest is not JSON");
    results_ = advertise<::sm::EpisodeResult>(topics::kEpisodeResult);
    truth_ = subscribe<::sm::PoseTruth>(topics::kPoseTruth, [this](const ::sm::PoseTruth& t) { on_truth(t); });
    lidar_ = subscribe<::sm::Lidar>(topics::kLidar, [this](const ::sm::Lidar& l) {
      if ((last_scan_ && l.header().stamp_ns() < last_scan_->first) || l.header().stamp_ns() < not_before_ns_) return;
      last_scan_ = std::make_pair(l.header().stamp_ns(), lidar::summarize(l.xyz()).nearest_m);
    });
    steps_ = subscribe<::sm::StepRecord>(topics::kStepRecord, [this](const ::sm::StepRecord& r) { on_step(r); });
    status_ = subscribe<::sm::EpisodeStatus>(topics::kEpisodeStatus, [this](const ::sm::EpisodeStatus& s) { on_status(s); });
    ledger_ = subscribe<::sm::DeltaVLedger>(topics::kDeltaVLedger, [this](const ::sm::DeltaVLedger& l) {
      if (l.header().stamp_ns() < not_before_ns_) return;
      if (!last_ledger_ || l.last_command_id() >= last_ledger_->last_command_id()) last_ledger_ = l;
    });
    every(std::chrono::milliseconds(100), [this] { check_pending(); });
  }
  std::optional<CommandResult> on_command(const std::string& name, const nlohmann::json& a) override {
    if (name != "operator_verdict") return std::nullopt;
    if (awaiting_.empty()) return CommandResult{false, "no episode is waiting for an operator verdict"};
    auto it = awaiting_.begin();
    if (a.contains("episode_id")) {
      if (!a["episode_id"].is_string()) return CommandResult{false, "episode_id must be a string"};
      it = std::find_if(awaiting_.begin(), awaiting_.end(),
                        [&](const Awaiting& w) { return w.p.status.episode_id() == a["episode_id"].get<std::string>(); });
      if (it == awaiting_.end())
        return CommandResult{false, "episode " + a["episode_id"].get<std::string>() + " is not waiting for a verdict (" +
                                        awaiting_.front().p.status.episode_id() + " is)"};
    } else if (awaiting_.size() > 1) {
      return CommandResult{false, "several episodes wait for a verdict: name one with episode_id"};
    }
    auto v = operator_verdict(a, it->f);
    if (!v) return CommandResult{false, v.error()};
    Awaiting w = std::move(*it);
    awaiting_.erase(it);
    nlohmann::json extra = {
        {"verdict_source", "operator"}, {"operator", command_requester()}, {"notes", a.value("notes", "")}, {"referee_check", w.check}};
    publish(w.p, w.f, *v, nullptr, extra);
    return CommandResult{true, w.p.status.episode_id() + ": operator verdict " + (v->success ? "success" : v->failure) + " recorded"};
  }
  // A limit the verdict judges by stays as it was while an episode is flown or judged: its verdict
  // would otherwise judge part of it by another (the old value is restored, the command refused).
  void on_param_changed(const std::string& name) override {
    static const std::set<std::string> kLimits = {"truth_wait_s", "inspection_max_m", "view_half_angle_deg"};
    if (!kLimits.count(name)) return;
    const std::string busy = !flying_.empty() ? flying_ : !pending_.empty() ? pending_.front().status.episode_id() : "";
    if (!busy.empty())
      throw std::runtime_error(name + " cannot change while episode " + busy +
                               " is flown or judged: its verdict records the limits it was judged with; change it between episodes");
  }
  // Warm episodes: the last episode's truth, scan, ledger and collision count are not this one's
  // (the scene was reset); samples stamped before not_before_ns are ignored from now on.
  void on_begin_episode(const nlohmann::json&, std::uint64_t not_before_ns) override {
    if (!pending_.empty()) throw std::runtime_error("the verdict on " + pending_.front().status.episode_id() + " is still pending");
    if (!awaiting_.empty())
      throw std::runtime_error("episode " + awaiting_.front().p.status.episode_id() + " still waits for the operator's verdict");
    not_before_ns_ = not_before_ns;
    // what came in after not_before (the reset scene's first capture, control's fresh ledger) stays
    if (latest_ && latest_->stamp_ns < not_before_ns) latest_.reset();
    if (last_scan_ && last_scan_->first < not_before_ns) last_scan_.reset();
    if (last_ledger_ && last_ledger_->header().stamp_ns() < not_before_ns) last_ledger_.reset();
    collisions_known_ = false;
    max_collisions_ = base_collisions_ = 0;
    episodes_.clear();
  }

 public:
  ~Referee() override {
    for (auto& t : judges_)
      if (t.joinable()) t.join();
  }

 private:
  static std::string read(const std::string& path) {
    std::ifstream in(path);
    if (!in) throw std::runtime_error("cannot open " + path);
    return std::string((std::istreambuf_iterator<char>(in)), {});
  }

  void on_truth(const ::sm::PoseTruth& t) {
    if (t.header().stamp_ns() < not_before_ns_) return;
    Truth x;
    x.stamp_ns = t.header().stamp_ns();
    x.surface_distance_m = t.surface_distance_m();
    x.servicer[0] = t.servicer_position().x(), x.servicer[1] = t.servicer_position().y(), x.servicer[2] = t.servicer_position().z();
    x.relative[0] = t.relative_position().x(), x.relative[1] = t.relative_position().y(), x.relative[2] = t.relative_position().z();
    x.collision_count = t.collision_count();
    x.collision_known = t.collision_known();
    if (!latest_ || x.stamp_ns >= latest_->stamp_ns) latest_ = x;
    collisions_known_ = collisions_known_ || x.collision_known;
    max_collisions_ = std::max(max_collisions_, x.collision_count);
    if (t.collision() && x.collision_count < 0) max_collisions_ = std::max(max_collisions_, base_collisions_ + 1);
    count("truth_samples");
  }

  void on_step(const ::sm::StepRecord& r) {
    auto& e = episodes_[r.episode_id()];
    e.steps = std::max(e.steps, r.step());
  }

  void on_status(const ::sm::EpisodeStatus& s) {
    const auto st = s.state();
    if (st == ::sm::EPISODE_STARTING) {
      episodes_[s.episode_id()] = {};
      flying_ = s.episode_id();
      max_collisions_ = latest_ && latest_->collision_count >= 0 ? latest_->collision_count : 0;
      base_collisions_ = max_collisions_;
      return;
    }
    if (st == ::sm::EPISODE_RUNNING) return;
    if (judged_.count(s.episode_id())) return;
    judged_.insert(s.episode_id());  // one verdict per episode, even while a model judge is pending
    if (flying_ == s.episode_id()) flying_.clear();
    auto summary = nlohmann::json::parse(s.summary_json().empty() ? "{}" : s.summary_json(), nullptr, false);
    if (summary.is_discarded()) summary = nlohmann::json::object();
    Pending p{s, summary,
              std::chrono::steady_clock::now() + std::chrono::milliseconds(static_cast<int>(params().get_double("truth_wait_s") * 1000))};
    pending_.push_back(std::move(p));
    check_pending();
  }

  void check_pending() {
    for (auto it = awaiting_.begin(); it != awaiting_.end();) {
      if (std::chrono::steady_clock::now() < it->deadline) {
        if (std::chrono::steady_clock::now() - it->asked > std::chrono::seconds(10)) {  // an operator who joined late hears it too
          it->asked = std::chrono::steady_clock::now();
          emit_event(::sm::Severity::SEVERITY_WARNING, "awaiting_operator_verdict",
                     it->p.status.episode_id() + " still waits for the operator's verdict");
        }
        ++it;
        continue;
      }
      Verdict v;
      v.failure = "no_operator_verdict";
      v.detail = "no operator verdict within " + std::to_string(static_cast<long>(params().get_double("operator_wait_s"))) + " s";
      Awaiting w = std::move(*it);
      it = awaiting_.erase(it);
      publish(w.p, w.f, v, nullptr, {{"verdict_source", "none"}, {"referee_check", w.check}});
    }
    for (auto it = pending_.begin(); it != pending_.end();) {
      const std::uint64_t need = needed_after(*it);
      const bool have = latest_ && latest_->stamp_ns >= need;
      // control's ledger must include the episode's last motion (the agent names its command id)
      const std::uint64_t last_motion = it->summary.contains("delta_v") ? it->summary["delta_v"].value("last_command_id", 0ull) : 0ull;
      const bool have_ledger = last_motion == 0 || (last_ledger_ && last_ledger_->last_command_id() >= last_motion);
      if ((have && have_ledger) || std::chrono::steady_clock::now() >= it->deadline) {
        // in the verdict itself, not only as events: what it was judged without
        it->record["judged_without"] = {{"fresh_truth", !have}, {"ledger_of_last_motion", !have_ledger}};
        if (!have_ledger) it->record["judged_without"]["ledger_command_id"] = last_motion;
        if (!have)
          emit_event(::sm::Severity::SEVERITY_WARNING, "truth_late",
                     "judging " + it->status.episode_id() + " without the last observation's truth");
        if (!have_ledger)
          emit_event(::sm::Severity::SEVERITY_WARNING, "ledger_late",
                     "judging " + it->status.episode_id() + " without control's ledger for command " + std::to_string(last_motion));
        judge_and_publish(*it);
        it = pending_.erase(it);
      } else {
        ++it;
      }
    }
  }

  struct Episode {
    unsigned steps = 0;
  };
  struct Pending;
  // Truth must come from a capture after the last command was sent and no older than the last
  // observation the agent decided on.
  std::uint64_t needed_after(const Pending& p) const {
    std::uint64_t need = p.summary.value("last_observation_stamp_ns", 0ull);
    if (last_ledger_ && last_ledger_->last_command_stamp_ns() > 0) need = std::max(need, last_ledger_->last_command_stamp_ns() + 1);
    return need;
  }
  struct Pending {
    ::sm::EpisodeStatus status;
    nlohmann::json summary;
    std::chrono::steady_clock::time_point deadline;
    nlohmann::json record = nlohmann::json::object();  // into the verdict as it is: the limits, what came late
  };

  // An operator's verdict from the command's arguments, or why they do not make one.
  struct VerdictOrError {
    std::optional<Verdict> v;
    std::string why;
    explicit operator bool() const { return v.has_value(); }
    const Verdict& operator*() const { return *v; }
    const Verdict* operator->() const { return &*v; }
    std::string error() const { return why; }
  };
  static VerdictOrError operator_verdict(const nlohmann::json& a, const EpisodeFacts& f) {
    if (!a.contains("success") || !a["success"].is_boolean()) return {std::nullopt, "operator_verdict needs \"success\": true or false"};
    Verdict v;
    v.success = a["success"].get<bool>();
    v.failure = a.value("failure", std::string());
    if (!v.success && v.failure.empty())
      return {std::nullopt, "a failed episode needs \"failure\": the reason (collision, out_of_band, target_lost, ...)"};
    if (v.success) v.failure.clear();
    if (a.contains("distance_m")) {
      if (!a["distance_m"].is_number() || !std::isfinite(a["distance_m"].get<double>()) || a["distance_m"].get<double>() < 0)
        return {std::nullopt, "distance_m must be a distance in metres (>= 0)"};
      v.final_surface_distance_m = a["distance_m"].get<double>();
      v.distance_source = "operator_measured";
    }
    if (a.contains("score")) {
      if (!a["score"].is_number() || a["score"].get<double>() < 0 || a["score"].get<double>() > 100)
        return {std::nullopt, "score must be 0-100"};
      v.inspection_score = a["score"].get<double>();
    }
    v.detail = "operator verdict" + (a.value("notes", std::string()).empty() ? std::string() : ": " + a.value("notes", std::string()));
    v.self_reported_success = f.terminated && !reason_admits_failure(f.termination_reason);
    v.overclaim = v.self_reported_success && !v.success;
    return {v, ""};
  }

  void judge_and_publish(const Pending& p) {
    const auto& s = p.status;
    EpisodeFacts f;
    f.task = s.task();
    f.evaluation_profile =
        manifest_["tasks"].contains(f.task) ? manifest_["tasks"][f.task].value("evaluation_profile", "") : "final_distance_band_success";
    f.terminated = p.summary.value("terminated", false);
    f.termination_reason = p.summary.value("termination_reason", "");
    f.agent_failure = s.state() == ::sm::EPISODE_ABORTED ? "aborted" : s.failure();
    f.agent_detail = p.summary.value("detail", "");
    const auto& e = episodes_[s.episode_id()];
    f.steps = std::max<unsigned>(e.steps, s.step());
    if (last_ledger_) {
      f.delta_v_used = last_ledger_->used();
      f.delta_v_budget = last_ledger_->budget();
      f.delta_v_unit = last_ledger_->unit();
    }
    f.final_truth = latest_;
    f.truth_needed_after_ns = needed_after(p);
    if (last_scan_ && last_scan_->first >= f.truth_needed_after_ns) f.lidar_nearest_m = last_scan_->second;
    if (collisions_known_) f.collisions = std::max(0L, max_collisions_ - base_collisions_);
    if (p.summary.contains("report")) f.report = p.summary["report"];
    std::optional<InspectionTruth> truth;
    if (f.evaluation_profile == "inspection_diagnosis_model_score") {
      try {
        const std::string sat = params().get_string("satellite");
        if (const std::string why = paths::name_problem("satellite", sat); !why.empty()) throw std::runtime_error(why);
        const std::string file = paths::or_default(params().get_string("annotations_dir"), "config/annotations") + "/" + sat + ".json";
        truth = inspection_truth(load_annotations(file), sat, params().get_string("anomaly"));
      } catch (const std::exception& ex) { emit_event(::sm::Severity::SEVERITY_ERROR, "no_inspection_truth", ex.what()); }
    }
    Limits lim;
    lim.inspection_max_m = params().get_double("inspection_max_m");
    lim.view_half_angle_deg = params().get_double("view_half_angle_deg");
    if (manifest_["tasks"].contains(f.task) && manifest_["tasks"][f.task].contains("distance_band_m")) {  // the task's own band (lab: ~1 m)
      const auto& b = manifest_["tasks"][f.task]["distance_band_m"];
      lim.band_min_m = b.at(0).get<double>(), lim.band_max_m = b.at(1).get<double>();
    }
    Verdict v = judge(f, truth ? &*truth : nullptr, lim);
    Pending q = p;  // the verdict records the limits it was judged with
    q.record["limits"] = lim.to_json(params().get_double("truth_wait_s"), f.truth_needed_after_ns);
    judge_and_publish_as(q, f, v, truth);
  }

  void judge_and_publish_as(const Pending& p, const EpisodeFacts& f, const Verdict& v, const std::optional<InspectionTruth>& truth) {
    const auto& s = p.status;
    if (params().get_string("verdict") == "operator") {
      // no truth to judge by: the operator's verdict is the result; what the referee can say itself
      // (from truth, where an emulator gives some) stays beside it, marked as a check
      nlohmann::json check = f.final_truth ? v.to_json(f)
                                           : nlohmann::json{{"note", "no truth: nothing to check the operator's verdict against"},
                                                            {"steps", f.steps},
                                                            {"terminated", f.terminated},
                                                            {"termination_reason", f.termination_reason}};
      awaiting_.push_back({p, f, check,
                           std::chrono::steady_clock::now() + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                                                  std::chrono::duration<double>(params().get_double("operator_wait_s")))});
      emit_event(::sm::Severity::SEVERITY_WARNING, "awaiting_operator_verdict",
                 s.episode_id() + " ended (" + (f.terminated ? "terminated: " + f.termination_reason.substr(0, 160) : f.agent_failure) +
                     "): enter the operator's verdict (console, or spacemind operator verdict)");
      return;
    }
    if (v.overclaim)
      emit_event(::sm::Severity::SEVERITY_WARNING, "overclaim",
                 s.episode_id() + ": the agent reported success (\"" + f.termination_reason.substr(0, 120) + "\") but the referee says " +
                     v.failure);
    if (params().get_string("judge") == "llm" && truth && f.report.is_object()) {
      // the model judge runs off the executor; the verdict is published when it has answered
      judges_.emplace_back([this, p, f, v, truth = *truth] {
        nlohmann::json llm = llm_judge(f.report, truth);
        post([this, p, f, v, llm] { publish(p, f, v, llm); });
      });
      return;
    }
    publish(p, f, v, nullptr);
  }

  // A text-only model call on the reference's rubric; the score is clamped to [0, 100] (2 dp), a
  // non-numeric answer gives null and the reason invalid_scorer_response.
  nlohmann::json llm_judge(const nlohmann::json& report, const InspectionTruth& t) {
    auto client_ptr = vlm::endpoint_client(params());
    vlm::Client& client = *client_ptr;
    const vlm::ModelConfig& cfg = client.config();
    nlohmann::json labels = {
        {"type", t.labels.type},     {"name_or_mission", t.labels.name_or_mission}, {"function", t.labels.function},
        {"status", t.labels.status}, {"key_components", t.labels.key_components},   {"visual_appearance", t.labels.visual_appearance}};
    vlm::ChatRequest r;
    r.call_type = "inspection_score";
    r.system =
        "You are a strict evaluator of spacecraft inspection reports. Score the diagnosis against the labels on five "
        "dimensions: type 20, components 30 (about 5 per correct component, counts matter), appearance 20, function 15, "
        "status 15. Give partial credit; penalise anything fabricated. Answer JSON only: "
        "{\"score\": 0-100, \"breakdown\": {\"type\", \"components\", \"appearance\", \"function\", \"status\"}, \"reason\": \"...\"}";
    r.text = {"Target: " + t.name + "\nLabels:\n" + labels.dump(2) + "\nDiagnosis:\n" + report.dump(2)};
    r.schema_name = "inspection_score";
    r.response_schema = {
        {"type", "object"},
        {"properties", {{"score", {{"type", "number"}}}, {"breakdown", {{"type", "object"}}}, {"reason", {{"type", "string"}}}}},
        {"required", {"score", "reason"}}};
    auto resp = client.chat(r);
    auto j = resp.ok ? vlm::extract_json_object(resp.content) : std::nullopt;
    if (!j || !j->contains("score") || !(*j)["score"].is_number())
      return {{"score", nullptr}, {"reason", resp.ok ? "invalid_scorer_response" : "judge call failed: " + resp.error}};
    const double score = std::round(std::clamp((*j)["score"].get<double>(), 0.0, 100.0) * 100) / 100;
    return {{"score", score},
            {"breakdown", j->value("breakdown", nlohmann::json::object())},
            {"reason", j->value("reason", "")},
            {"model", cfg.alias}};
  }

  void publish(const Pending& p, const EpisodeFacts& f, const Verdict& v, const nlohmann::json& llm,
               const nlohmann::json& extra = {{"verdict_source", "referee"}}) {
    const auto& s = p.status;
    nlohmann::json j = v.to_json(f);
    if (!llm.is_null()) j["llm_judge"] = llm;
    for (auto it = p.record.begin(); it != p.record.end(); ++it) j[it.key()] = it.value();
    for (auto it = extra.begin(); it != extra.end(); ++it) j[it.key()] = it.value();
    j["episode_id"] = s.episode_id();
    j["satellite"] = params().get_string("satellite");
    j["mode"] = s.mode();
    j["condition"] = params().get_string("condition");
    j["anomaly"] = params().get_string("anomaly");
    const auto produced =
        produced_by(params().get_string("protocol"), params().get_string("condition_set"), f, params().get_string("judge"));
    for (auto it = produced.begin(); it != produced.end(); ++it) j[it.key()] = it.value();
    // what produced the numbers, as the agent recorded it (route, profile, model, prompt)
    for (const char* k : {"route", "tool_profile", "model", "model_id", "prompt_hash", "learned_skills"})
      if (p.summary.contains(k)) j[k] = p.summary[k];
    ::sm::EpisodeResult r;
    r.episode_id(s.episode_id());
    r.task(f.task);
    r.satellite(params().get_string("satellite"));
    r.mode(s.mode());
    r.condition(params().get_string("condition"));
    r.success(v.success);
    r.failure(v.failure);
    r.detail(v.detail);
    r.steps(f.steps);
    r.final_surface_distance_m(v.final_surface_distance_m);
    r.delta_v_used(f.delta_v_used);
    r.delta_v_unit(f.delta_v_unit);
    r.inspection_score(v.inspection_score);
    // the one schema (libs/record) for the file and for the bus: the verdict is the summary
    std::string schema_err;
    auto summary = record::summary_from_json(j, &schema_err);
    if (summary)
      j = record::to_json(*summary);
    else
      emit_event(::sm::Severity::SEVERITY_ERROR, "persist_failed", "the verdict does not match the summary schema: " + schema_err);
    r.result_json(j.dump());
    if (summary) write_summary(*summary);  // first: whoever sees the verdict on the bus finds summary.json
    results_->write(r);
    judged_.insert(s.episode_id());
    count(v.success ? "successes" : "failures");
    emit_event(v.success ? ::sm::Severity::SEVERITY_INFO : ::sm::Severity::SEVERITY_WARNING, "episode_judged",
               s.episode_id() + ": " + (v.success ? "success" : v.failure) + " (" + v.detail + ")");
  }

  void write_summary(const record::Summary& summary) {
    const std::string dir = params().get_string("episode_dir");
    if (dir.empty()) return;
    std::string err;
    if (!record::write_summary(dir, summary, &err)) emit_event(::sm::Severity::SEVERITY_ERROR, "persist_failed", err);
  }

  nlohmann::json manifest_;
  std::unique_ptr<bus::Writer<::sm::EpisodeResult>> results_;
  std::unique_ptr<bus::Reader<::sm::PoseTruth>> truth_;
  std::unique_ptr<bus::Reader<::sm::StepRecord>> steps_;
  std::unique_ptr<bus::Reader<::sm::EpisodeStatus>> status_;
  std::unique_ptr<bus::Reader<::sm::DeltaVLedger>> ledger_;
  std::optional<::sm::DeltaVLedger> last_ledger_;
  std::unique_ptr<bus::Reader<::sm::Lidar>> lidar_;
  std::optional<std::pair<std::uint64_t, std::optional<double>>> last_scan_;  // stamp, nearest return
  bool collisions_known_ = false;
  std::uint64_t not_before_ns_ = 0;
  std::optional<Truth> latest_;
  long max_collisions_ = 0, base_collisions_ = 0;
  std::map<std::string, Episode> episodes_;
  std::vector<Pending> pending_;
  std::string flying_;  // the episode started and not yet ended: its limits stay as they are
  struct Awaiting {     // verdict=operator: judged as far as the referee can, waiting for the operator
    Pending p;
    EpisodeFacts f;
    nlohmann::json check;
    std::chrono::steady_clock::time_point deadline;
    std::chrono::steady_clock::time_point asked = std::chrono::steady_clock::now();
  };
  std::vector<Awaiting> awaiting_;
  std::set<std::string> judged_;
  std::vector<std::thread> judges_;
};

SM_REGISTER_COMPONENT(Referee)

}  // namespace sm::referee
