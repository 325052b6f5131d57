// referee.Referee: the only component that sees hidden truth (PoseTruth). It follows the episode's
// step records and status; when the episode ends it waits (bounded) for the truth of the last
// observation, judges, publishes an EpisodeResult and writes summary.json (temp + fsync + rename).
#include <fcntl.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <thread>

#include "manifest.hpp"
#include "referee.hpp"
#include "spacemind/core/registry.hpp"
#include "spacemind/core/topics.hpp"
#include "json_text.hpp"
#include "tool_registry.hpp"
#include "vlm_client.hpp"

namespace sm::referee {

class Referee : public Component {
 public:
  explicit Referee(Context ctx) : Component(std::move(ctx), info()) {}
  static const ComponentInfo& info() {
    static const ComponentInfo i{
        "referee.Referee",
        "judges each episode from hidden truth: distance band, overhead cone, collisions, delta-v, inspection rubric",
        {
            ParamSpec::String("satellite", "CAPSTONE", "the target (inspection truth)"),
            ParamSpec::String("condition", "C1", "recorded in the result"),
            ParamSpec::Double("delta_v_budget_m", 0, "m", "commanded-translation budget (0: none)").range(0, 1e6),
            ParamSpec::String("episode_dir", "", "where summary.json is written (empty: not written)"),
            ParamSpec::String("manifest", skills::default_manifest_file(), "tasks and their evaluation profiles").fixed(),
            ParamSpec::String("satellites_file", SM_SATELLITES_FILE, "the simulator's models (part lists)").fixed(),
            ParamSpec::String("knowledge_dir", SM_KNOWLEDGE_DIR, "mission knowledge (type, mission)").fixed(),
            ParamSpec::Double("truth_wait_s", 3.0, "s", "longest wait for the last observation's truth").range(0, 60),
            ParamSpec::String("judge", "rubric", "inspection: rubric (deterministic) or llm (adds a model judge's score beside the rubric's)").fixed(),
            ParamSpec::String("models_file", vlm::default_models_file(), "model endpoints (judge=llm)").fixed(),
            ParamSpec::String("model", "standin", "model alias (judge=llm)"),
            ParamSpec::String("base_url", "", "overrides the model's base_url (judge=llm)"),
        }};
    return i;
  }

 protected:
  void on_configure() override {
    manifest_ = nlohmann::json::parse(read(params().get_string("manifest")), nullptr, false);
    if (manifest_.is_discarded()) throw std::runtime_error("manifest is not JSON");
    results_ = advertise<::sm::EpisodeResult>(topics::kEpisodeResult, result_qos());
    truth_ = std::make_unique<bus::Reader<::sm::PoseTruth>>(participant(), topics::kPoseTruth, bus::QosPreset::Sensor,
                                                           [this](const ::sm::PoseTruth& t) { post([this, t] { on_truth(t); }); });
    steps_ = std::make_unique<bus::Reader<::sm::StepRecord>>(participant(), topics::kStepRecord, bus::QosSpec{true, false, 256},
                                                            [this](const ::sm::StepRecord& r) { post([this, r] { on_step(r); }); });
    status_ = std::make_unique<bus::Reader<::sm::EpisodeStatus>>(participant(), topics::kEpisodeStatus, bus::QosPreset::State,
                                                                [this](const ::sm::EpisodeStatus& s) { post([this, s] { on_status(s); }); });
    every(std::chrono::milliseconds(100), [this] { check_pending(); });
    const std::string judge = params().get_string("judge");
    if (judge != "rubric" && judge != "llm") throw std::runtime_error("judge must be rubric or llm");
  }

 public:
  ~Referee() override {
    for (auto& t : judges_)
      if (t.joinable()) t.join();
  }

 public:
  static bus::QosSpec result_qos() { return bus::QosSpec{true, true, 8}; }

 private:
  static std::string read(const std::string& path) {
    std::ifstream in(path);
    if (!in) throw std::runtime_error("cannot open " + path);
    return std::string((std::istreambuf_iterator<char>(in)), {});
  }

  void on_truth(const ::sm::PoseTruth& t) {
    Truth x;
    x.stamp_ns = t.header().stamp_ns();
    x.surface_distance_m = t.surface_distance_m();
    x.servicer[0] = t.servicer_position().x(), x.servicer[1] = t.servicer_position().y(), x.servicer[2] = t.servicer_position().z();
    x.collision_count = t.collision_count();
    if (!latest_ || x.stamp_ns >= latest_->stamp_ns) latest_ = x;
    max_collisions_ = std::max(max_collisions_, x.collision_count);
    if (t.collision() && x.collision_count < 0) max_collisions_ = std::max(max_collisions_, 1L);
    count("truth_samples");
  }

  void on_step(const ::sm::StepRecord& r) {
    auto& e = episodes_[r.episode_id()];
    e.steps = std::max(e.steps, r.step());
    if (r.tool() == "set_position" && r.tool_ok()) {
      auto a = nlohmann::json::parse(r.arguments_json(), nullptr, false);
      if (a.is_object())
        for (const char* k : {"dx", "dy", "dz"})
          if (a.contains(k) && a[k].is_number()) e.delta_v += std::fabs(a[k].get<double>());
    }
  }

  void on_status(const ::sm::EpisodeStatus& s) {
    const auto st = s.state();
    if (st == ::sm::EPISODE_STARTING) {
      episodes_[s.episode_id()] = {};
      max_collisions_ = latest_ && latest_->collision_count >= 0 ? latest_->collision_count : 0;
      base_collisions_ = max_collisions_;
      return;
    }
    if (st == ::sm::EPISODE_RUNNING) return;
    if (judged_.count(s.episode_id())) return;
    judged_.insert(s.episode_id());  // one verdict per episode, even while a model judge is pending
    auto summary = nlohmann::json::parse(s.summary_json().empty() ? "{}" : s.summary_json(), nullptr, false);
    if (summary.is_discarded()) summary = nlohmann::json::object();
    Pending p{s, summary, std::chrono::steady_clock::now() + std::chrono::milliseconds(static_cast<int>(params().get_double("truth_wait_s") * 1000))};
    pending_.push_back(std::move(p));
    check_pending();
  }

  void check_pending() {
    for (auto it = pending_.begin(); it != pending_.end();) {
      const std::uint64_t need = it->summary.value("last_observation_stamp_ns", 0ull);
      const bool have = latest_ && latest_->stamp_ns >= need;
      if (have || std::chrono::steady_clock::now() >= it->deadline) {
        if (!have) emit_event(::sm::Severity::SEVERITY_WARNING, "truth_late", "judging " + it->status.episode_id() + " without the last observation's truth");
        judge_and_publish(*it);
        it = pending_.erase(it);
      } else {
        ++it;
      }
    }
  }

  struct Episode {
    unsigned steps = 0;
    double delta_v = 0;
  };
  struct Pending {
    ::sm::EpisodeStatus status;
    nlohmann::json summary;
    std::chrono::steady_clock::time_point deadline;
  };

  void judge_and_publish(const Pending& p) {
    const auto& s = p.status;
    EpisodeFacts f;
    f.task = s.task();
    f.evaluation_profile = manifest_["tasks"].contains(f.task) ? manifest_["tasks"][f.task].value("evaluation_profile", "") : "final_distance_band_success";
    f.terminated = p.summary.value("terminated", false);
    f.termination_reason = p.summary.value("termination_reason", "");
    f.agent_failure = s.state() == ::sm::EPISODE_ABORTED ? "aborted" : s.failure();
    f.agent_detail = p.summary.value("detail", "");
    const auto& e = episodes_[s.episode_id()];
    f.steps = std::max<unsigned>(e.steps, s.step());
    f.delta_v_used_m = e.delta_v;
    f.delta_v_budget_m = params().get_double("delta_v_budget_m");
    f.final_truth = latest_;
    f.collisions = std::max(0L, max_collisions_ - base_collisions_);
    if (p.summary.contains("report")) f.report = p.summary["report"];
    std::optional<InspectionTruth> truth;
    if (f.evaluation_profile == "inspection_diagnosis_model_score") {
      try {
        truth = inspection_truth(params().get_string("satellite"), params().get_string("satellites_file"), params().get_string("knowledge_dir"));
      } catch (const std::exception& ex) {
        emit_event(::sm::Severity::SEVERITY_ERROR, "no_inspection_truth", ex.what());
      }
    }
    Verdict v = judge(f, truth ? &*truth : nullptr);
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
    vlm::ModelConfig cfg = vlm::load_model_config(params().get_string("models_file"), params().get_string("model"));
    if (!params().get_string("base_url").empty()) cfg.base_url = params().get_string("base_url");
    vlm::Client client(cfg);
    nlohmann::json comps = nlohmann::json::object();
    for (const auto& [c, n] : t.components) comps[c] = n;
    nlohmann::json labels = {{"type", t.type}, {"name_or_mission", t.name}, {"function", t.function}, {"status", t.status},
                             {"key_components", comps}, {"visual_appearance", t.appearance}};
    vlm::ChatRequest r;
    r.call_type = "inspection_score";
    r.system = "You are a strict evaluator of spacecraft inspection reports. Score the diagnosis against the labels on five "
               "dimensions: type 20, components 30 (about 5 per correct component, counts matter), appearance 20, function 15, "
               "status 15. Give partial credit; penalise anything fabricated. Answer JSON only: "
               "{\"score\": 0-100, \"breakdown\": {\"type\", \"components\", \"appearance\", \"function\", \"status\"}, \"reason\": \"...\"}";
    r.text = {"Target: " + t.name + "\nLabels:\n" + labels.dump(2) + "\nDiagnosis:\n" + report.dump(2)};
    r.schema_name = "inspection_score";
    r.response_schema = {{"type", "object"}, {"properties", {{"score", {{"type", "number"}}}, {"breakdown", {{"type", "object"}}}, {"reason", {{"type", "string"}}}}},
                         {"required", {"score", "reason"}}};
    auto resp = client.chat(r);
    auto j = resp.ok ? vlm::extract_json_object(resp.content) : std::nullopt;
    if (!j || !j->contains("score") || !(*j)["score"].is_number())
      return {{"score", nullptr}, {"reason", resp.ok ? "invalid_scorer_response" : "judge call failed: " + resp.error}};
    const double score = std::round(std::clamp((*j)["score"].get<double>(), 0.0, 100.0) * 100) / 100;
    return {{"score", score}, {"breakdown", j->value("breakdown", nlohmann::json::object())}, {"reason", j->value("reason", "")}, {"model", cfg.alias}};
  }

  void publish(const Pending& p, const EpisodeFacts& f, const Verdict& v, const nlohmann::json& llm) {
    const auto& s = p.status;
    nlohmann::json j = v.to_json(f);
    if (!llm.is_null()) j["llm_judge"] = llm;
    j["episode_id"] = s.episode_id();
    j["satellite"] = params().get_string("satellite");
    j["mode"] = s.mode();
    j["condition"] = params().get_string("condition");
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
    r.delta_v_used_m(f.delta_v_used_m);
    r.inspection_score(v.inspection_score);
    r.result_json(j.dump());
    results_->write(r);
    judged_.insert(s.episode_id());
    count(v.success ? "successes" : "failures");
    emit_event(v.success ? ::sm::Severity::SEVERITY_INFO : ::sm::Severity::SEVERITY_WARNING, "episode_judged",
               s.episode_id() + ": " + (v.success ? "success" : v.failure) + " (" + v.detail + ")");
    write_summary(j);
  }

  void write_summary(const nlohmann::json& j) {
    const std::string dir = params().get_string("episode_dir");
    if (dir.empty()) return;
    std::error_code ec;
    std::filesystem::create_directories(dir, ec);
    const std::string path = dir + "/summary.json", tmp = path + ".tmp";
    const std::string text = j.dump(2) + "\n";
    int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (fd < 0) return emit_event(::sm::Severity::SEVERITY_ERROR, "persist_failed", "cannot write " + tmp);
    ssize_t w = ::write(fd, text.data(), text.size());
    ::fsync(fd);
    ::close(fd);
    if (w == static_cast<ssize_t>(text.size())) std::filesystem::rename(tmp, path, ec);
  }

  nlohmann::json manifest_;
  std::unique_ptr<bus::Writer<::sm::EpisodeResult>> results_;
  std::unique_ptr<bus::Reader<::sm::PoseTruth>> truth_;
  std::unique_ptr<bus::Reader<::sm::StepRecord>> steps_;
  std::unique_ptr<bus::Reader<::sm::EpisodeStatus>> status_;
  std::optional<Truth> latest_;
  long max_collisions_ = 0, base_collisions_ = 0;
  std::map<std::string, Episode> episodes_;
  std::vector<Pending> pending_;
  std::set<std::string> judged_;
  std::vector<std::thread> judges_;
};

SM_REGISTER_COMPONENT(Referee)

}  // namespace sm::referee
