// A client for OpenAI-compatible chat completions (vLLM, Ollama, llama.cpp server, the stand-in):
// text and image content, tools, response_format, timeouts, retries with backoff and jitter,
// tool calls taken from `tool_calls` or recovered from the content, checked against the tools'
// JSON Schemas with one repair round-trip, and one JSONL trace line per call.
#pragma once

#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "spacemind/vlm/config.hpp"
#include "spacemind/vlm/image.hpp"
#include "spacemind/vlm/tool_calls.hpp"
#include "spacemind/vlm/trace.hpp"

namespace sm::vlm {

using nlohmann::json;

struct ChatRequest {
  std::string call_type;                // decision, react, plan, select, route, reflect, report, score, ...
  std::string system;                   // the only system message
  std::vector<std::string> text;        // user content text parts, in order
  std::vector<Image> images;            // after the text parts
  json tools;                           // OpenAI tools array; null = none
  std::string tool_choice;              // "" = the model's default
  std::string schema_name;              // with response_schema: response_format json_schema name
  json response_schema;                 // null = free text
  json extra_messages = json::array();  // appended after the user message (repair round-trip)
  json metadata = json::object();       // merged into the trace line
};

struct ChatResponse {
  bool ok = false;
  std::string error;  // set when !ok: what went wrong, without secrets
  long http_status = 0;
  int attempts = 0;
  std::string content;
  std::string reasoning_content;
  std::string finish_reason;
  std::vector<ToolCall> tool_calls;
  bool tool_calls_from_content = false;  // recovered from <tool_call> tags or JSON in the content
  bool repaired = false;                 // a repair round-trip was made
  unsigned prompt_tokens = 0, completion_tokens = 0;
  double latency_s = 0;
  json raw;  // the response body (null when none)
};

// What the decision logic needs of a model: one call, and one call whose tool calls are checked
// (with a repair round-trip). Client implements it over HTTP; tests may fake it.
class Model {
 public:
  virtual ~Model() = default;
  virtual ChatResponse chat(const ChatRequest& request) = 0;
  virtual ChatResponse decide(const ChatRequest& request) = 0;
  // Called once with a sample frame before the first step, so that one-off costs are not paid in it.
  virtual void prepare(const Image& /*sample*/) {}
  // While this returns true, calls in flight end at once with ok=false and error "cancelled" (an
  // episode's wall-clock bound, an abort).
  virtual void set_cancel(std::function<bool()> /*cancelled*/) {}
};

class Client : public Model {
 public:
  explicit Client(ModelConfig config, std::shared_ptr<TraceWriter> trace = nullptr);
  const ModelConfig& config() const { return config_; }

  // One call with retries. No tool checking beyond parsing (see decide()).
  ChatResponse chat(const ChatRequest& request) override;
  // chat(), then every tool call is checked against the request's tools; when one is unusable a
  // single repair round-trip tells the model what was wrong. ok=false when still unusable.
  ChatResponse decide(const ChatRequest& request) override;

  json request_body(const ChatRequest& request) const;
  // Runs the image path (decode, fit, encode, base64) on a sample frame a few times before the
  // first real call, so the first steps do not pay one-off costs (library initialisation, heap
  // growth and its page faults: 20-40 ms on the first two fits of a 1024x1024 frame).
  void warm_up(const Image& sample, int rounds = 3) const;
  void prepare(const Image& sample) override { warm_up(sample); }
  void set_cancel(std::function<bool()> cancelled) override { cancelled_ = std::move(cancelled); }
  bool cancelled() const { return cancelled_ && cancelled_(); }
  // Test hook: sleeps between attempts go through this (default: std::this_thread::sleep_for).
  std::function<void(double seconds)> sleeper;

 private:
  ChatResponse attempt(const std::string& body, long& status, std::string& retry_after, bool& retryable);
  void trace(const ChatRequest& request, const ChatResponse& response);
  // The request with its images fitted (once; the last few results are cached by content, since a
  // step sends the same observation in several calls).
  ChatRequest prepared(const ChatRequest& request);
  json body_of(const ChatRequest& prepared) const;
  std::mutex cache_mu_;
  std::vector<std::pair<std::string, Image>> fit_cache_;  // (original bytes, fitted)

  ModelConfig config_;
  std::shared_ptr<TraceWriter> trace_;
  std::function<bool()> cancelled_;
  unsigned long long jitter_state_;
};

}  // namespace sm::vlm
