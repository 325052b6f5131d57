// memory.Memory: keeps each episode's step records, persists them (steps.jsonl in the episode
// folder, append-only, fsync per line) and answers MemoryRequest with the rendered context: the
// last N steps in detail and a rule-based summary of the older ones.
#include <fcntl.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <set>

#include <nlohmann/json.hpp>

#include "memory.hpp"
#include "spacemind/core/registry.hpp"
#include "spacemind/core/topics.hpp"
#include "spacemind/record/episode_record.hpp"
#include "spacemind/vlm/endpoint.hpp"

namespace sm::memory {

using nlohmann::json;

class Memory : public Component {
 public:
  explicit Memory(Context ctx) : Component(std::move(ctx), info()) {}
  static const ComponentInfo& info() {
    static const ComponentInfo i{
        "memory.Memory",
        "episode memory: last N steps in detail plus a long-term summary; persists step records",
        vlm::with_endpoint_params({
            ParamSpec::Int("memory_steps", 8, "steps", "steps shown in detail").range(0, 100),
            ParamSpec::Bool("enabled", true, "false: every context is empty (ablation)"),
            ParamSpec::String("episode_dir", "", "folder for steps.jsonl (empty: not persisted)"),
            ParamSpec::Double("wait_s", 2.0, "s", "longest wait for a step record a request names").range(0, 60),
            ParamSpec::String("summary", "rule",
                              "long-term summary: rule (deterministic) or llm (a text-only model call, the rule summary as fallback)")
                .fixed(),
        }),
        {PortSpec::subscribes<::sm::StepRecord>(topics::kStepRecord, bus::QosPreset::Record, "every step of every episode"),
         PortSpec::serves<::sm::MemoryRequest, ::sm::MemoryContext>(topics::kMemoryService,
                                                                    "the context through a step (waits for it, bounded by wait_s)")},
        {},
        {{"memory_incomplete", ::sm::Severity::SEVERITY_WARNING, "a request's step had not arrived within wait_s"},
         {"persist_failed", ::sm::Severity::SEVERITY_ERROR, "steps.jsonl could not be written"},
         {"llm_summary_failed", ::sm::Severity::SEVERITY_WARNING, "summary=llm: the model call failed; the rule summary stands"}},
        {{"steps_recorded", "", ""},
         {"duplicate_steps_ignored", "", ""},
         {"contexts_served", "", ""},
         {"incomplete_contexts", "", ""},
         {"other_episode_steps_ignored", "", "warm episodes: records of an earlier episode"},
         {"llm_summaries", "", ""},
         {"llm_summary_failures", "", ""}},
        {roles::kHoldsMemory}};
    return i;
  }

 protected:
  void on_configure() override {
    steps_ = subscribe<::sm::StepRecord>(topics::kStepRecord, [this](const ::sm::StepRecord& r) { on_step(r); });
    server_ = serve<::sm::MemoryRequest, ::sm::MemoryContext>(
        topics::kMemoryService, [this](const ::sm::MemoryRequest& req, std::function<void(::sm::MemoryContext)> reply) {
          post([this, req, reply = std::move(reply)] { on_request(req, reply); });
        });
    every(std::chrono::milliseconds(100), [this] { expire(); });
    const std::string mode = params().get_string("summary");
    if (mode != "rule" && mode != "llm") throw std::runtime_error("summary must be rule or llm");
    if (mode == "llm") {
      client_ = vlm::endpoint_client(params());
      worker_ = std::make_unique<WorkerPool>(1, kMaxQueuedSummaries);
    }
  }
  // A warm episode (or set_param) that changes the endpoint gets a new client; a summary already
  // asked for finishes on the old one.
  void on_param_changed(const std::string& name) override {
    if (!vlm::is_endpoint_param(name) || params().get_string("summary") != "llm") return;
    std::shared_ptr<vlm::Client> fresh = vlm::endpoint_client(params());
    std::lock_guard<std::mutex> lock(client_mu_);
    client_ = std::move(fresh);
  }

 public:
  ~Memory() override {
    if (worker_) worker_->stop();  // a summary call in progress finishes; queued ones are dropped
  }

 public:
 private:
  struct Waiting {
    ::sm::MemoryRequest req;
    std::function<void(::sm::MemoryContext)> reply;
    std::chrono::steady_clock::time_point deadline;
  };

  EpisodeMemory& episode(const std::string& id) {
    auto it = episodes_.find(id);
    if (it == episodes_.end()) it = episodes_.emplace(id, EpisodeMemory(static_cast<std::size_t>(params().get_int("memory_steps")))).first;
    return it->second;
  }

  // Warm episodes: the last episode's memory goes; a late record of it is not this episode's (and
  // never lands in this episode's steps.jsonl).
  void on_begin_episode(const nlohmann::json& args, std::uint64_t) override {
    current_ = args.value("episode_id", std::string());
    for (auto it = episodes_.begin(); it != episodes_.end();) it = it->first == current_ ? std::next(it) : episodes_.erase(it);
    llm_summaries_.clear();
    requested_.clear();
  }

  void on_step(const ::sm::StepRecord& r) {
    if (!current_.empty() && r.episode_id() != current_) {
      count("other_episode_steps_ignored");
      return;
    }
    // a range the model was not shown (a vision-only profile) never reaches its prompt through memory
    StepView v{r.step(),
               r.tool(),
               r.arguments_json(),
               r.result_text(),
               r.reasoning(),
               r.tool_ok(),
               r.range_visible() && std::isfinite(r.range_m()) ? std::optional<double>(r.range_m()) : std::nullopt};
    EpisodeMemory& m = episode(r.episode_id());
    if (r.step() <= m.last_step()) {
      count("duplicate_steps_ignored");
      return;
    }
    m.add(v);
    count("steps_recorded");
    persist(r);
    for (auto it = waiting_.begin(); it != waiting_.end();) {
      if (it->req.episode_id() == r.episode_id() && it->req.through_step() <= m.last_step()) {
        answer(*it, true);
        it = waiting_.erase(it);
      } else {
        ++it;
      }
    }
  }

  void on_request(const ::sm::MemoryRequest& req, std::function<void(::sm::MemoryContext)> reply) {
    Waiting w{req, std::move(reply),
              std::chrono::steady_clock::now() + std::chrono::milliseconds(static_cast<int>(params().get_double("wait_s") * 1000))};
    if (episode(req.episode_id()).last_step() >= req.through_step()) return answer(w, true);
    waiting_.push_back(std::move(w));
  }

  void expire() {
    const auto now = std::chrono::steady_clock::now();
    for (auto it = waiting_.begin(); it != waiting_.end();) {
      if (now >= it->deadline) {
        count("incomplete_contexts");
        emit_event(::sm::Severity::SEVERITY_WARNING, "memory_incomplete",
                   "step " + std::to_string(it->req.through_step()) + " of " + it->req.episode_id() + " had not arrived");
        answer(*it, false);
        it = waiting_.erase(it);
      } else {
        ++it;
      }
    }
  }

  void answer(const Waiting& w, bool complete) {
    EpisodeMemory& m = episode(w.req.episode_id());
    ::sm::MemoryContext c;
    c.episode_id(w.req.episode_id());
    c.complete(complete);
    if (params().get_bool("enabled")) {
      std::string text = m.render();
      if (params().get_string("summary") == "llm" && m.summarized_count() > 0) {
        auto it = llm_summaries_.find(w.req.episode_id());
        if (it != llm_summaries_.end()) text = m.render(it->second.second, it->second.first);
        request_summary(w.req.episode_id(), m);
      }
      c.text(text);
      c.detailed_steps(static_cast<std::uint32_t>(m.detailed_count()));
      c.summarized_steps(static_cast<std::uint32_t>(m.summarized_count()));
    }
    count("contexts_served");
    w.reply(c);
  }

  void persist(const ::sm::StepRecord& r) {
    const std::string dir = params().get_string("episode_dir");
    if (dir.empty()) return;
    std::error_code ec;
    std::filesystem::create_directories(dir, ec);
    auto finite = [](double v) { return std::isfinite(v) ? json(v) : json(nullptr); };
    json j = {{"episode_id", r.episode_id()},
              {"step", r.step()},
              {"mode", r.mode()},
              {"tool", r.tool()},
              {"arguments", json::parse(r.arguments_json().empty() ? "{}" : r.arguments_json(), nullptr, false)},
              {"result", r.result_text()},
              {"reasoning", r.reasoning()},
              {"tool_ok", r.tool_ok()},
              {"range_m", std::isfinite(r.range_m()) ? json(r.range_m()) : json(nullptr)},
              {"range_visible", r.range_visible()},
              {"model_latency_s", r.model_latency_s()},
              {"prompt_tokens", r.prompt_tokens()},
              {"completion_tokens", r.completion_tokens()},
              {"prompt_bytes", r.prompt_bytes()},
              {"image_bytes", r.image_bytes()},
              {"overhead_s", finite(r.overhead_s())},
              {"overhead_tool_s", finite(r.overhead_tool_s())},
              {"overhead_observe_s", finite(r.overhead_observe_s())},
              {"overhead_client_s", finite(r.overhead_client_s())},
              {"overhead_capture_s", finite(r.overhead_capture_s())},
              {"delta_v_used", r.delta_v_used()},
              {"delta_v_unit", r.delta_v_unit()},
              {"stamp_ns", r.header().stamp_ns()}};
    // a whole line or none: a full disk never leaves a torn record (the event names the problem)
    std::string err;
    if (!record::append_step(dir, j, true, &err)) emit_event(::sm::Severity::SEVERITY_ERROR, "persist_failed", err);
  }

  // summary=llm: older steps are condensed by a model on a worker thread (never the executor); until
  // the answer is in, and whenever the call fails, the rule-based summary stands.
  void request_summary(const std::string& episode, const EpisodeMemory& m) {
    // one model call per 4 newly summarized steps; the latest answer covers the steps it saw and
    // the rule-based summary covers the rest
    const std::size_t n = m.summarized_count();
    auto it = requested_.find(episode);
    if (it != requested_.end() && n < it->second + 4) return;
    requested_[episode] = n;
    // a full queue: this request is skipped, and the next one (4 steps on) covers its steps
    if (!worker_->post([this, key = std::make_pair(episode, n), older = m.summarize(n)] { summarize(key, older); }))
      requested_.erase(episode);
  }
  // On the worker: one model call; its answer (or failure) goes back to the executor.
  void summarize(const std::pair<std::string, std::size_t>& key, const std::string& older) {
    std::shared_ptr<vlm::Client> client;
    {
      std::lock_guard<std::mutex> lock(client_mu_);
      client = client_;
    }
    vlm::ChatRequest r;
    r.call_type = "memory_summary";
    r.system =
        "You condense the older steps of a spacecraft navigation episode into a short memory for the pilot. "
        "Keep every number that matters (distances, net motions, angles), the refusals and what they taught. "
        "At most five short lines. Plain text, no preamble.";
    r.text = {"Older steps, as recorded:\n" + older};
    r.metadata = {{"episode_id", key.first}, {"summarized_steps", key.second}};
    vlm::ChatResponse resp = client->chat(r);
    if (!resp.ok || resp.content.find_first_not_of(" \n") == std::string::npos) {
      post([this, e = resp.error] {
        count("llm_summary_failures");
        emit_event(::sm::Severity::SEVERITY_WARNING, "llm_summary_failed", "keeping the rule-based summary: " + e);
      });
      return;
    }
    std::string text = "Summary of steps 1-" + std::to_string(key.second) + " (model):\n" + resp.content;
    if (text.back() != '\n') text += '\n';
    post([this, key, text] {
      auto& slot = llm_summaries_[key.first];
      if (key.second >= slot.first) slot = {key.second, text};
      count("llm_summaries");
    });
  }

  std::shared_ptr<vlm::Client> client_;  // summary=llm; under client_mu_ (the worker takes a copy per call)
  std::map<std::string, std::pair<std::size_t, std::string>> llm_summaries_;  // episode -> (steps covered, text)
  std::map<std::string, std::size_t> requested_;                              // episode -> steps in the last request
  std::mutex client_mu_;
  static constexpr std::size_t kMaxQueuedSummaries = 16;
  std::unique_ptr<WorkerPool> worker_;  // summary=llm: one thread for the model calls
  std::map<std::string, EpisodeMemory> episodes_;
  std::string current_;  // warm episodes: the episode begun last (empty: any)
  std::vector<Waiting> waiting_;
  std::unique_ptr<bus::Reader<::sm::StepRecord>> steps_;
  std::unique_ptr<bus::Server<::sm::MemoryRequest, ::sm::MemoryContext>> server_;
};
SM_REGISTER_COMPONENT(Memory)

}  // namespace sm::memory
