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

namespace sm::vlm {

using nlohmann::json;

// One model endpoint (config/models.json -> models.<alias>). The API key is read from the
// environment variable named by api_key_env at call time; it is never stored, traced or logged.
struct ModelConfig {
  std::string alias;
  std::string base_url;  // ".../v1"; /chat/completions is appended
  std::string model;
  std::string api_key_env;  // "" = no Authorization header
  int max_tokens = 1024;
  double temperature = 0.2;
  double top_p = 0.2;
  json extra_body = json::object();  // merged into the request body (e.g. chat_template_kwargs)
  bool supports_response_format = true;  // send response_format {type: json_schema} for JSON calls
  std::string tool_choice = "auto";
  double connect_timeout_s = 5;
  double timeout_s = 120;  // whole request
  int max_attempts = 4;
  double backoff_initial_s = 0.5;
  double backoff_max_s = 8;
  double retry_after_max_s = 30;  // Retry-After above this is capped
  int max_image_side = 0;         // >0: images larger than this are downscaled (aspect kept, PNG)
};

class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Reads config/models.json (or another file) and returns the named model. Errors name the file,
// the alias and the field.
ModelConfig load_model_config(const std::string& path, const std::string& alias);
std::vector<std::string> model_aliases(const std::string& path);
std::string default_models_file();

struct Image {
  std::string bytes;  // encoded (PNG or JPEG)
  std::string mime;   // "" = detected from the bytes
};
std::string detect_mime(const std::string& bytes);  // image/png, image/jpeg, image/gif, image/webp or ""
// Downscales so that max(width, height) <= max_side (PNG out); returns the input when it fits or
// cannot be decoded.
Image fit_image(const Image& image, int max_side);
// Area (box-filter) downscale of 8-bit RGB, the weights of OpenCV's INTER_AREA; all-black rows are
// skipped. out_w <= w and out_h <= h.
std::vector<std::uint8_t> downscale_area_rgb(const std::uint8_t* rgb, int w, int h, int out_w, int out_h);

struct ChatRequest {
  std::string call_type;          // decision, react, plan, select, route, reflect, report, score, ...
  std::string system;             // the only system message
  std::vector<std::string> text;  // user content text parts, in order
  std::vector<Image> images;      // after the text parts
  json tools;                     // OpenAI tools array; null = none
  std::string tool_choice;        // "" = the model's default
  std::string schema_name;        // with response_schema: response_format json_schema name
  json response_schema;           // null = free text
  json extra_messages = json::array();  // appended after the user message (repair round-trip)
  json metadata = json::object();       // merged into the trace line
};

struct ToolCall {
  std::string id;
  std::string name;
  std::string raw_arguments;  // as the model wrote them
  json arguments;             // parsed, repaired where safe, defaults filled; null when unusable
  std::string problem;        // "" = valid against the tool's schema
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

// Appends one JSON object per call to <dir>/trace.jsonl (one write(2) per line, O_APPEND).
// Images are written once to <dir>/images/<hash>.<ext> and referenced by path.
class TraceWriter {
 public:
  explicit TraceWriter(std::string dir);
  void append(const json& line);
  std::string store_image(const Image& image);  // relative path
  const std::string& dir() const { return dir_; }
  const std::string& file() const { return file_; }

 private:
  std::mutex mu_;
  std::string dir_, file_;
};

// Tool calls recovered from content text: <tool_call>{...}</tool_call>, fenced or bare JSON of the
// form {"name": ..., "arguments": {...}} (or {"function": {...}}, or a list of them).
std::vector<ToolCall> tool_calls_from_content(const std::string& content);
// Parses and checks one call against the request's tools array; fills arguments/problem.
void check_tool_call(ToolCall& call, const json& tools);

class Client {
 public:
  explicit Client(ModelConfig config, std::shared_ptr<TraceWriter> trace = nullptr);
  const ModelConfig& config() const { return config_; }

  // One call with retries. No tool checking beyond parsing (see decide()).
  ChatResponse chat(const ChatRequest& request);
  // chat(), then every tool call is checked against the request's tools; when one is unusable a
  // single repair round-trip tells the model what was wrong. ok=false when still unusable.
  ChatResponse decide(const ChatRequest& request);

  json request_body(const ChatRequest& request) const;
  // Runs the image path (decode, fit, encode, base64) on a sample frame a few times before the
  // first real call, so the first steps do not pay one-off costs (library initialisation, heap
  // growth and its page faults: 20-40 ms on the first two fits of a 1024x1024 frame).
  void warm_up(const Image& sample, int rounds = 3) const;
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
  unsigned long long jitter_state_;
};

}  // namespace sm::vlm
