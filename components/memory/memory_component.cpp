// memory.Memory: keeps each episode's step records, persists them (steps.jsonl in the episode
// folder, append-only, fsync per line) and answers MemoryRequest with the rendered context: the
// last N steps in detail and a rule-based summary of the older ones.
#include <fcntl.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <map>

#include <nlohmann/json.hpp>

#include "memory.hpp"
#include "spacemind/core/registry.hpp"
#include "spacemind/core/topics.hpp"

namespace sm::memory {

using nlohmann::json;

class Memory : public Component {
 public:
  explicit Memory(Context ctx) : Component(std::move(ctx), info()) {}
  static const ComponentInfo& info() {
    static const ComponentInfo i{"memory.Memory",
                                 "episode memory: last N steps in detail plus a long-term summary; persists step records",
                                 {
                                     ParamSpec::Int("memory_steps", 8, "steps", "steps shown in detail").range(0, 100),
                                     ParamSpec::Bool("enabled", true, "false: every context is empty (ablation)"),
                                     ParamSpec::String("episode_dir", "", "folder for steps.jsonl (empty: not persisted)"),
                                     ParamSpec::Double("wait_s", 2.0, "s", "longest wait for a step record a request names").range(0, 60),
                                 }};
    return i;
  }

 protected:
  void on_configure() override {
    steps_ = std::make_unique<bus::Reader<::sm::StepRecord>>(participant(), topics::kStepRecord, record_qos(),
                                                            [this](const ::sm::StepRecord& r) {
                                                              post([this, r] { on_step(r); });
                                                            });
    server_ = std::make_unique<bus::Server<::sm::MemoryRequest, ::sm::MemoryContext>>(
        participant(), topics::kMemoryService, [this](const ::sm::MemoryRequest& req, std::function<void(::sm::MemoryContext)> reply) {
          post([this, req, reply = std::move(reply)] { on_request(req, reply); });
        });
    every(std::chrono::milliseconds(100), [this] { expire(); });
  }

 public:
  static bus::QosSpec record_qos() { return bus::QosSpec{true, false, 256}; }

 private:
  struct Waiting {
    ::sm::MemoryRequest req;
    std::function<void(::sm::MemoryContext)> reply;
    std::chrono::steady_clock::time_point deadline;
  };

  EpisodeMemory& episode(const std::string& id) {
    auto it = episodes_.find(id);
    if (it == episodes_.end())
      it = episodes_.emplace(id, EpisodeMemory(static_cast<std::size_t>(params().get_int("memory_steps")))).first;
    return it->second;
  }

  void on_step(const ::sm::StepRecord& r) {
    StepView v{r.step(), r.tool(), r.arguments_json(), r.result_text(), r.reasoning(), r.tool_ok(),
               std::isfinite(r.range_m()) ? std::optional<double>(r.range_m()) : std::nullopt};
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
    Waiting w{req, std::move(reply), std::chrono::steady_clock::now() + std::chrono::milliseconds(static_cast<int>(params().get_double("wait_s") * 1000))};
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
      c.text(m.render());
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
    json j = {{"episode_id", r.episode_id()}, {"step", r.step()}, {"mode", r.mode()}, {"tool", r.tool()},
              {"arguments", json::parse(r.arguments_json().empty() ? "{}" : r.arguments_json(), nullptr, false)},
              {"result", r.result_text()}, {"reasoning", r.reasoning()}, {"tool_ok", r.tool_ok()},
              {"range_m", std::isfinite(r.range_m()) ? json(r.range_m()) : json(nullptr)}, {"model_latency_s", r.model_latency_s()},
              {"prompt_tokens", r.prompt_tokens()}, {"completion_tokens", r.completion_tokens()},
              {"prompt_bytes", r.prompt_bytes()}, {"image_bytes", r.image_bytes()},
              {"overhead_s", std::isfinite(r.overhead_s()) ? json(r.overhead_s()) : json(nullptr)}, {"stamp_ns", r.header().stamp_ns()}};
    std::string line = j.dump(-1, ' ', false, json::error_handler_t::replace) + "\n";
    int fd = ::open((dir + "/steps.jsonl").c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
    if (fd < 0) {
      emit_event(::sm::Severity::SEVERITY_ERROR, "persist_failed", "cannot open " + dir + "/steps.jsonl");
      return;
    }
    ssize_t w = ::write(fd, line.data(), line.size());
    ::fsync(fd);
    ::close(fd);
    if (w != static_cast<ssize_t>(line.size())) emit_event(::sm::Severity::SEVERITY_ERROR, "persist_failed", "short write to steps.jsonl");
  }

  std::map<std::string, EpisodeMemory> episodes_;
  std::vector<Waiting> waiting_;
  std::unique_ptr<bus::Reader<::sm::StepRecord>> steps_;
  std::unique_ptr<bus::Server<::sm::MemoryRequest, ::sm::MemoryContext>> server_;
};
SM_REGISTER_COMPONENT(Memory)

}  // namespace sm::memory
