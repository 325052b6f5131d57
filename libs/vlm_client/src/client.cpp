#include "spacemind/vlm/client.hpp"

#include <curl/curl.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <ctime>
#include <random>
#include <thread>

#include "spacemind/codec/base64.hpp"
#include "spacemind/tools/tool_registry.hpp"
#include "spacemind/vlm/json_text.hpp"

namespace sm::vlm {

namespace {

std::string now_iso() {
  auto now = std::chrono::system_clock::now();
  std::time_t t = std::chrono::system_clock::to_time_t(now);
  auto ms = std::chrono::duration_cast<std::chrono::milliseconds>(now.time_since_epoch()).count() % 1000;
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[40];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%S", &tm);
  char out[48];
  std::snprintf(out, sizeof out, "%s.%03dZ", buf, static_cast<int>(ms));
  return out;
}

size_t on_body(char* data, size_t size, size_t n, void* user) {
  static_cast<std::string*>(user)->append(data, size * n);
  return size * n;
}

size_t on_header(char* data, size_t size, size_t n, void* user) {
  std::string line(data, size * n);
  const std::string key = "retry-after:";
  if (line.size() > key.size()) {
    std::string head = line.substr(0, key.size());
    for (auto& ch : head) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
    if (head == key) {
      std::string v = line.substr(key.size());
      while (!v.empty() && (v.front() == ' ' || v.front() == '\t')) v.erase(v.begin());
      while (!v.empty() && (v.back() == '\r' || v.back() == '\n' || v.back() == ' ')) v.pop_back();
      *static_cast<std::string*>(user) = v;
    }
  }
  return size * n;
}

// Retry-After: delta-seconds or an HTTP date. Negative when absent or unreadable.
double retry_after_seconds(const std::string& v) {
  if (v.empty()) return -1;
  char* end = nullptr;
  double s = std::strtod(v.c_str(), &end);
  if (end && *end == '\0' && s >= 0) return s;
  std::time_t t = curl_getdate(v.c_str(), nullptr);
  if (t < 0) return -1;
  return std::max(0.0, static_cast<double>(t - std::time(nullptr)));
}

std::string text_of_content(const json& c) {
  if (c.is_string()) return c.get<std::string>();
  std::string out;
  if (c.is_array())
    for (const auto& p : c)
      if (p.is_object() && p.value("type", "") == "text" && p.contains("text") && p["text"].is_string())
        out += p["text"].get<std::string>();
  return out;
}

struct CurlGlobal {
  CurlGlobal() { curl_global_init(CURL_GLOBAL_DEFAULT); }
};

}  // namespace

Client::Client(ModelConfig config, std::shared_ptr<TraceWriter> trace) : config_(std::move(config)), trace_(std::move(trace)) {
  static CurlGlobal global;
  std::random_device rd;
  jitter_state_ = (static_cast<unsigned long long>(rd()) << 32) ^ rd();
  sleeper = [this](double s) {  // a retry wait that a cancellation ends early
    const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(s);
    while (!cancelled() && std::chrono::steady_clock::now() < until) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  };
}

void Client::warm_up(const Image& sample, int rounds) const {
  ChatRequest r;
  r.images = {sample};
  for (int i = 0; i < rounds; ++i) (void)request_body(r).dump();
}

json Client::request_body(const ChatRequest& request) const {
  ChatRequest r = request;
  for (auto& img : r.images) img = fit_image(img, config_.max_image_side);
  return body_of(r);
}

ChatRequest Client::prepared(const ChatRequest& request) {
  ChatRequest r = request;
  for (auto& img : r.images) {
    std::lock_guard<std::mutex> lock(cache_mu_);
    auto hit = std::find_if(fit_cache_.begin(), fit_cache_.end(), [&](const auto& e) { return e.first == img.bytes; });
    if (hit != fit_cache_.end()) {
      img = hit->second;
      continue;
    }
    Image fitted = fit_image(img, config_.max_image_side);
    fit_cache_.emplace_back(img.bytes, fitted);
    if (fit_cache_.size() > 4) fit_cache_.erase(fit_cache_.begin());
    img = std::move(fitted);
  }
  return r;
}

json Client::body_of(const ChatRequest& r) const {
  json content = json::array();
  for (const auto& t : r.text) content.push_back({{"type", "text"}, {"text", t}});
  for (const auto& fitted : r.images) {
    std::string mime = fitted.mime.empty() ? detect_mime(fitted.bytes) : fitted.mime;
    if (mime.empty()) mime = "application/octet-stream";
    content.push_back({{"type", "image_url"}, {"image_url", {{"url", "data:" + mime + ";base64," + codec::base64_encode(fitted.bytes)}}}});
  }
  json messages = json::array();
  if (!r.system.empty()) messages.push_back({{"role", "system"}, {"content", r.system}});
  messages.push_back({{"role", "user"}, {"content", content}});
  for (const auto& m : r.extra_messages) messages.push_back(m);
  json body = {{"model", config_.model}, {"messages", messages}, {"max_tokens", config_.max_tokens}, {"temperature", config_.temperature},
               {"top_p", config_.top_p}, {"stream", false}};
  if (r.tools.is_array() && !r.tools.empty()) {
    body["tools"] = r.tools;
    body["tool_choice"] = r.tool_choice.empty() ? config_.tool_choice : r.tool_choice;
  }
  if (!r.response_schema.is_null() && config_.supports_response_format)
    body["response_format"] = {{"type", "json_schema"},
                               {"json_schema", {{"name", r.schema_name.empty() ? "reply" : r.schema_name}, {"schema", r.response_schema}}}};
  for (auto it = config_.extra_body.begin(); it != config_.extra_body.end(); ++it) body[it.key()] = it.value();
  return body;
}

ChatResponse Client::attempt(const std::string& body, long& status, std::string& retry_after, bool& retryable) {
  ChatResponse r;
  status = 0;
  retry_after.clear();
  retryable = false;
  CURL* h = curl_easy_init();
  if (!h) {
    r.error = "curl_easy_init failed";
    retryable = true;
    return r;
  }
  std::string response;
  struct curl_slist* headers = nullptr;
  headers = curl_slist_append(headers, "Content-Type: application/json");
  headers = curl_slist_append(headers, "Accept: application/json");
  if (!config_.api_key_env.empty()) {
    const char* key = std::getenv(config_.api_key_env.c_str());
    if (key && *key) headers = curl_slist_append(headers, ("Authorization: Bearer " + std::string(key)).c_str());
  }
  const std::string url = config_.base_url + "/chat/completions";
  curl_easy_setopt(h, CURLOPT_URL, url.c_str());
  curl_easy_setopt(h, CURLOPT_HTTPHEADER, headers);
  curl_easy_setopt(h, CURLOPT_POST, 1L);
  curl_easy_setopt(h, CURLOPT_POSTFIELDS, body.data());
  curl_easy_setopt(h, CURLOPT_POSTFIELDSIZE_LARGE, static_cast<curl_off_t>(body.size()));
  curl_easy_setopt(h, CURLOPT_WRITEFUNCTION, on_body);
  curl_easy_setopt(h, CURLOPT_WRITEDATA, &response);
  curl_easy_setopt(h, CURLOPT_HEADERFUNCTION, on_header);
  curl_easy_setopt(h, CURLOPT_HEADERDATA, &retry_after);
  curl_easy_setopt(h, CURLOPT_NOSIGNAL, 1L);
  // a cancelled call stops at once, not at its timeout
  curl_easy_setopt(h, CURLOPT_NOPROGRESS, 0L);
  curl_easy_setopt(h, CURLOPT_XFERINFODATA, this);
  curl_easy_setopt(
      h, CURLOPT_XFERINFOFUNCTION,
      +[](void* self, curl_off_t, curl_off_t, curl_off_t, curl_off_t) -> int { return static_cast<Client*>(self)->cancelled() ? 1 : 0; });
  curl_easy_setopt(h, CURLOPT_CONNECTTIMEOUT_MS, static_cast<long>(config_.connect_timeout_s * 1000));
  curl_easy_setopt(h, CURLOPT_TIMEOUT_MS, static_cast<long>(config_.timeout_s * 1000));
  curl_easy_setopt(h, CURLOPT_PROXY, "");  // never route a model call through an environment proxy
  char errbuf[CURL_ERROR_SIZE] = {0};
  curl_easy_setopt(h, CURLOPT_ERRORBUFFER, errbuf);
  CURLcode rc = curl_easy_perform(h);
  curl_easy_getinfo(h, CURLINFO_RESPONSE_CODE, &status);
  curl_slist_free_all(headers);
  curl_easy_cleanup(h);
  r.http_status = status;
  if (rc == CURLE_ABORTED_BY_CALLBACK) {
    r.error = "cancelled";
    return r;
  }
  if (rc != CURLE_OK) {
    r.error = std::string("transport: ") + curl_easy_strerror(rc) + (errbuf[0] ? std::string(" (") + errbuf + ")" : "");
    retryable = rc == CURLE_COULDNT_CONNECT || rc == CURLE_OPERATION_TIMEDOUT || rc == CURLE_RECV_ERROR || rc == CURLE_SEND_ERROR ||
                rc == CURLE_GOT_NOTHING || rc == CURLE_PARTIAL_FILE;
    return r;
  }
  if (status != 200) {
    r.error = "HTTP " + std::to_string(status) + ": " + response.substr(0, 300);
    retryable = status == 408 || status == 429 || status >= 500;
    return r;
  }
  if (tools::json_nested_deeper_than(response, kMaxJsonDepth)) {  // json recurses per level: refused unparsed
    r.error = "the server's reply nests JSON deeper than " + std::to_string(kMaxJsonDepth) + " levels";
    return r;
  }
  json j = json::parse(response, nullptr, false);
  if (j.is_discarded() || !j.is_object()) {
    r.error = "the server's reply is not JSON: " + response.substr(0, 200);
    retryable = true;
    return r;
  }
  r.raw = j;
  if (!j.contains("choices") || !j["choices"].is_array() || j["choices"].empty() || !j["choices"][0].is_object() ||
      !j["choices"][0].contains("message") || !j["choices"][0]["message"].is_object()) {
    r.error = "the reply has no choices[0].message";
    retryable = true;
    return r;
  }
  const json& choice = j["choices"][0];
  const json& msg = choice["message"];
  if (msg.contains("content")) r.content = text_of_content(msg["content"]);
  if (msg.contains("reasoning_content") && msg["reasoning_content"].is_string()) r.reasoning_content = msg["reasoning_content"];
  if (choice.contains("finish_reason") && choice["finish_reason"].is_string()) r.finish_reason = choice["finish_reason"];
  if (msg.contains("tool_calls") && msg["tool_calls"].is_array()) {
    int n = 0;
    for (const auto& tc : msg["tool_calls"]) {
      if (!tc.is_object() || !tc.contains("function") || !tc["function"].is_object()) continue;
      ToolCall c;
      c.id = tc.contains("id") && tc["id"].is_string() ? tc["id"].get<std::string>() : "call_" + std::to_string(++n);
      c.name = tc["function"].value("name", "");
      const json& a = tc["function"].contains("arguments") ? tc["function"]["arguments"] : json();
      c.raw_arguments = a.is_string() ? a.get<std::string>() : a.is_null() ? "{}" : a.dump();
      r.tool_calls.push_back(std::move(c));
    }
  }
  if (j.contains("usage") && j["usage"].is_object()) {
    r.prompt_tokens = j["usage"].value("prompt_tokens", 0u);
    r.completion_tokens = j["usage"].value("completion_tokens", 0u);
  }
  if (r.tool_calls.empty() && r.content.find_first_not_of(" \t\r\n") == std::string::npos) {
    r.error = "the reply is empty (no text, no tool call)";
    retryable = true;
    return r;
  }
  r.ok = true;
  return r;
}

ChatResponse Client::chat(const ChatRequest& original) {
  const ChatRequest request = prepared(original);
  const std::string body = body_of(request).dump(-1, ' ', false, json::error_handler_t::replace);
  auto t0 = std::chrono::steady_clock::now();
  ChatResponse r;
  std::mt19937_64 rng(jitter_state_++);
  for (int n = 1; n <= config_.max_attempts; ++n) {
    long status = 0;
    std::string retry_after;
    bool retryable = false;
    r = attempt(body, status, retry_after, retryable);
    r.attempts = n;
    if (r.ok || !retryable || n == config_.max_attempts) break;
    double wait = retry_after_seconds(retry_after);
    if (wait >= 0) {
      wait = std::min(wait, config_.retry_after_max_s);
    } else {
      double base = std::min(config_.backoff_max_s, config_.backoff_initial_s * std::pow(2.0, n - 1));
      wait = base * std::uniform_real_distribution<double>(0.5, 1.0)(rng);  // jitter
    }
    if (cancelled()) break;
    sleeper(wait);
  }
  r.latency_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (r.ok && !request.tools.is_null() && r.tool_calls.empty()) {
    r.tool_calls = tool_calls_from_content(r.content);
    r.tool_calls_from_content = !r.tool_calls.empty();
  }
  if (!request.tools.is_null())
    for (auto& c : r.tool_calls) check_tool_call(c, request.tools);
  trace(request, r);
  return r;
}

ChatResponse Client::decide(const ChatRequest& request) {
  ChatResponse r = chat(request);
  if (!r.ok || request.tools.is_null() || r.tool_calls.empty()) return r;
  std::string problems;
  for (const auto& c : r.tool_calls) {
    if (c.problem.empty()) return r;  // at least one usable call
    problems += (problems.empty() ? "" : "; ") + c.problem;
  }
  ChatRequest repair = request;
  repair.call_type = request.call_type + "_repair";
  std::string said = r.content;
  for (const auto& c : r.tool_calls)
    said += "\n<tool_call>{\"name\": " + json(c.name).dump() + ", \"arguments\": " + json(c.raw_arguments).dump() + "}</tool_call>";
  repair.extra_messages.push_back({{"role", "assistant"}, {"content", said}});
  repair.extra_messages.push_back(
      {{"role", "user"},
       {"content", "Your tool call could not be used: " + problems +
                       ". Reply again with exactly one call to one of the listed tools, with arguments that match its schema."}});
  ChatResponse second = chat(repair);
  second.repaired = true;
  second.attempts += r.attempts;
  second.latency_s += r.latency_s;
  if (!second.ok) return second;
  std::string still;
  for (const auto& c : second.tool_calls) {
    if (c.problem.empty()) return second;
    still += (still.empty() ? "" : "; ") + c.problem;
  }
  if (second.tool_calls.empty()) return second;  // the model chose to answer in text
  second.ok = false;
  second.error = "tool call still unusable after one repair round-trip: " + still;
  return second;
}

void Client::trace(const ChatRequest& request, const ChatResponse& r) {
  if (!trace_) return;
  json messages = json::array();
  if (!request.system.empty()) messages.push_back({{"role", "system"}, {"content", request.system}});
  json content = json::array();
  for (const auto& t : request.text) content.push_back({{"type", "text"}, {"text", t}});
  for (const auto& img : request.images) content.push_back({{"type", "image_file"}, {"path", trace_->store_image(img)}});
  messages.push_back({{"role", "user"}, {"content", content}});
  for (const auto& m : request.extra_messages) messages.push_back(m);
  json line = {{"timestamp", now_iso()},
               {"call_type", request.call_type},
               {"model", config_.model},
               {"model_alias", config_.alias},
               {"base_url", config_.base_url},
               {"max_tokens", config_.max_tokens},
               {"temperature", config_.temperature},
               {"top_p", config_.top_p},
               {"request", {{"messages", messages}, {"tools", request.tools}, {"response_schema", request.response_schema}}},
               {"attempts", r.attempts},
               {"latency_s", r.latency_s},
               {"http_status", r.http_status}};
  if (r.ok) {
    json calls = json::array();
    for (const auto& c : r.tool_calls)
      calls.push_back({{"id", c.id}, {"name", c.name}, {"arguments", c.raw_arguments}, {"problem", c.problem}});
    line["response"] = {{"content", r.content},
                        {"reasoning_content", r.reasoning_content},
                        {"tool_calls", calls},
                        {"tool_calls_from_content", r.tool_calls_from_content},
                        {"finish_reason", r.finish_reason},
                        {"prompt_tokens", r.prompt_tokens},
                        {"completion_tokens", r.completion_tokens}};
    line["error"] = nullptr;
  } else {
    line["response"] = nullptr;
    line["error"] = r.error;
  }
  for (auto it = request.metadata.begin(); it != request.metadata.end(); ++it)
    if (!line.contains(it.key())) line[it.key()] = it.value();
  trace_->append(line);
}

}  // namespace sm::vlm
