#include "vlm_client.hpp"

#include <curl/curl.h>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <algorithm>
#include <fstream>
#include <random>
#include <set>
#include <thread>

#include "json_text.hpp"
#include "tool_registry.hpp"

namespace sm::vlm {

namespace fs = std::filesystem;

// ---------------------------------------------------------------- configuration

std::string default_models_file() { return std::string(SM_CONFIG_DIR) + "/models.json"; }

namespace {

json read_json_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw ConfigError(path + ": cannot open");
  json j = json::parse(in, nullptr, false);
  if (j.is_discarded() || !j.is_object()) throw ConfigError(path + ": not a JSON object");
  if (!j.contains("models") || !j["models"].is_object()) throw ConfigError(path + ": needs an object \"models\"");
  return j;
}

std::string short_number(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%g", v);
  return b;
}

}  // namespace

std::vector<std::string> model_aliases(const std::string& path) {
  json j = read_json_file(path);
  std::vector<std::string> out;
  for (auto it = j["models"].begin(); it != j["models"].end(); ++it) out.push_back(it.key());
  return out;
}

ModelConfig load_model_config(const std::string& path, const std::string& alias) {
  json j = read_json_file(path);
  const json& models = j["models"];
  if (!models.contains(alias)) {
    std::string names;
    for (auto it = models.begin(); it != models.end(); ++it) names += (names.empty() ? "" : ", ") + it.key();
    throw ConfigError(path + ": no model \"" + alias + "\" (known: " + names + ")");
  }
  const json& m = models[alias];
  if (!m.is_object()) throw ConfigError(path + ": models." + alias + " must be an object");
  ModelConfig c;
  c.alias = alias;
  const std::string where = path + ": models." + alias;
  auto str = [&](const char* k, std::string& out, bool required) {
    if (!m.contains(k)) {
      if (required) throw ConfigError(where + ": missing \"" + k + "\"");
      return;
    }
    if (!m[k].is_string()) throw ConfigError(where + "." + k + " must be a string");
    out = m[k].get<std::string>();
  };
  auto num = [&](const char* k, double& out, double lo, double hi) {
    if (!m.contains(k)) return;
    if (!m[k].is_number() || m[k].get<double>() < lo || m[k].get<double>() > hi)
      throw ConfigError(where + "." + k + " must be a number in [" + short_number(lo) + ", " + short_number(hi) + "]");
    out = m[k].get<double>();
  };
  auto integer = [&](const char* k, int& out, int lo, int hi) {
    double v = out;
    num(k, v, lo, hi);
    if (m.contains(k) && !m[k].is_number_integer()) throw ConfigError(where + "." + k + " must be an integer");
    out = static_cast<int>(v);
  };
  static const std::set<std::string> known = {"comment", "base_url", "model", "api_key_env", "max_tokens", "temperature",
                                              "top_p", "extra_body", "supports_response_format", "tool_choice",
                                              "connect_timeout_s", "timeout_s", "max_attempts", "backoff_initial_s",
                                              "backoff_max_s", "retry_after_max_s", "max_image_side"};
  for (auto it = m.begin(); it != m.end(); ++it)
    if (!known.count(it.key())) throw ConfigError(where + ": unknown field \"" + it.key() + "\"");
  str("base_url", c.base_url, true);
  str("model", c.model, true);
  str("api_key_env", c.api_key_env, false);
  str("tool_choice", c.tool_choice, false);
  integer("max_tokens", c.max_tokens, 1, 1 << 20);
  num("temperature", c.temperature, 0, 2);
  num("top_p", c.top_p, 0, 1);
  num("connect_timeout_s", c.connect_timeout_s, 0.1, 600);
  num("timeout_s", c.timeout_s, 0.1, 3600);
  integer("max_attempts", c.max_attempts, 1, 20);
  num("backoff_initial_s", c.backoff_initial_s, 0, 60);
  num("backoff_max_s", c.backoff_max_s, 0, 600);
  num("retry_after_max_s", c.retry_after_max_s, 0, 3600);
  integer("max_image_side", c.max_image_side, 0, 16384);
  if (m.contains("extra_body")) {
    if (!m["extra_body"].is_object()) throw ConfigError(where + ".extra_body must be an object");
    c.extra_body = m["extra_body"];
  }
  if (m.contains("supports_response_format")) {
    if (!m["supports_response_format"].is_boolean()) throw ConfigError(where + ".supports_response_format must be true or false");
    c.supports_response_format = m["supports_response_format"].get<bool>();
  }
  if (c.base_url.rfind("http://", 0) != 0 && c.base_url.rfind("https://", 0) != 0)
    throw ConfigError(where + ".base_url must start with http:// or https://");
  while (!c.base_url.empty() && c.base_url.back() == '/') c.base_url.pop_back();
  return c;
}

// ---------------------------------------------------------------- helpers

namespace {

const char* kB64 = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";

std::string base64(const std::string& in) {
  std::string out;
  out.reserve((in.size() + 2) / 3 * 4);
  std::size_t i = 0;
  for (; i + 2 < in.size(); i += 3) {
    unsigned v = (static_cast<unsigned char>(in[i]) << 16) | (static_cast<unsigned char>(in[i + 1]) << 8) | static_cast<unsigned char>(in[i + 2]);
    out += kB64[(v >> 18) & 63];
    out += kB64[(v >> 12) & 63];
    out += kB64[(v >> 6) & 63];
    out += kB64[v & 63];
  }
  if (i < in.size()) {
    unsigned v = static_cast<unsigned char>(in[i]) << 16;
    if (i + 1 < in.size()) v |= static_cast<unsigned char>(in[i + 1]) << 8;
    out += kB64[(v >> 18) & 63];
    out += kB64[(v >> 12) & 63];
    out += i + 1 < in.size() ? kB64[(v >> 6) & 63] : '=';
    out += '=';
  }
  return out;
}

std::uint64_t fnv1a(const std::string& s) {
  std::uint64_t h = 1469598103934665603ull;
  for (unsigned char c : s) h = (h ^ c) * 1099511628211ull;
  return h;
}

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
      if (p.is_object() && p.value("type", "") == "text" && p.contains("text") && p["text"].is_string()) out += p["text"].get<std::string>();
  return out;
}

struct CurlGlobal {
  CurlGlobal() { curl_global_init(CURL_GLOBAL_DEFAULT); }
};

}  // namespace

std::string detect_mime(const std::string& b) {
  if (b.size() >= 8 && b.compare(0, 8, "\x89PNG\r\n\x1a\n") == 0) return "image/png";
  if (b.size() >= 3 && static_cast<unsigned char>(b[0]) == 0xFF && static_cast<unsigned char>(b[1]) == 0xD8 &&
      static_cast<unsigned char>(b[2]) == 0xFF)
    return "image/jpeg";
  if (b.size() >= 6 && (b.compare(0, 6, "GIF87a") == 0 || b.compare(0, 6, "GIF89a") == 0)) return "image/gif";
  if (b.size() >= 12 && b.compare(0, 4, "RIFF") == 0 && b.compare(8, 4, "WEBP") == 0) return "image/webp";
  return "";
}

// ---------------------------------------------------------------- trace

TraceWriter::TraceWriter(std::string dir) : dir_(std::move(dir)) {
  fs::create_directories(fs::path(dir_) / "images");
  file_ = (fs::path(dir_) / "trace.jsonl").string();
}

std::string TraceWriter::store_image(const Image& image) {
  std::string mime = image.mime.empty() ? detect_mime(image.bytes) : image.mime;
  std::string ext = mime == "image/png" ? "png" : mime == "image/jpeg" ? "jpg" : mime == "image/gif" ? "gif" : mime == "image/webp" ? "webp" : "bin";
  char name[32];
  std::snprintf(name, sizeof name, "%016llx", static_cast<unsigned long long>(fnv1a(image.bytes)));
  std::string rel = std::string("images/") + name + "." + ext;
  fs::path full = fs::path(dir_) / rel;
  std::lock_guard<std::mutex> lock(mu_);
  if (!fs::exists(full)) {
    // temp + fsync + rename: a reader never sees a half-written image
    fs::path tmp = full;
    tmp += ".tmp";
    int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (fd >= 0) {
      std::size_t off = 0;
      while (off < image.bytes.size()) {
        ssize_t w = ::write(fd, image.bytes.data() + off, image.bytes.size() - off);
        if (w <= 0) break;
        off += static_cast<std::size_t>(w);
      }
      ::close(fd);  // rename makes it appear whole; see append() for why there is no fsync
      if (off == image.bytes.size()) fs::rename(tmp, full);
      else fs::remove(tmp);
    }
  }
  return rel;
}

void TraceWriter::append(const json& line) {
  std::string s = line.dump(-1, ' ', false, json::error_handler_t::replace) + "\n";
  std::lock_guard<std::mutex> lock(mu_);
  int fd = ::open(file_.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (fd < 0) return;
  ssize_t w = ::write(fd, s.data(), s.size());  // one write: lines never interleave or tear
  (void)w;
  ::close(fd);  // no fsync per line (it cost up to 40 ms): a crash can lose the tail, never earlier lines
}

// ---------------------------------------------------------------- tool calls

namespace {

bool calls_from_json(const json& j, std::vector<ToolCall>& out) {
  if (j.is_array()) {
    bool any = false;
    for (const auto& e : j) any = calls_from_json(e, out) || any;
    return any;
  }
  if (!j.is_object()) return false;
  if (j.contains("function") && j["function"].is_object()) return calls_from_json(j["function"], out);
  if (!j.contains("name") || !j["name"].is_string()) return false;
  const json* args = j.contains("arguments") ? &j["arguments"] : j.contains("parameters") ? &j["parameters"] : nullptr;
  ToolCall c;
  c.name = j["name"].get<std::string>();
  if (!args) c.raw_arguments = "{}";
  else c.raw_arguments = args->is_string() ? args->get<std::string>() : args->dump();
  out.push_back(std::move(c));
  return true;
}

}  // namespace

std::vector<ToolCall> tool_calls_from_content(const std::string& content) {
  std::vector<ToolCall> out;
  if (content.find("<tool_call>") != std::string::npos) {
    for (std::size_t pos = 0; (pos = content.find("<tool_call>", pos)) != std::string::npos;) {
      std::size_t start = pos + 11;
      std::size_t end = content.find("</tool_call>", start);
      std::string body = content.substr(start, end == std::string::npos ? std::string::npos : end - start);
      if (auto j = extract_json_object(body)) calls_from_json(*j, out);
      pos = start;
    }
    if (!out.empty()) return out;
  }
  for (const auto& cand : json_candidates(content)) {
    auto j = parse_lenient(cand);
    if (j && calls_from_json(*j, out)) break;
  }
  int n = 0;
  for (auto& c : out) c.id = "content_call_" + std::to_string(++n);
  return out;
}

void check_tool_call(ToolCall& call, const json& tools) {
  call.problem.clear();
  const json* schema = nullptr;
  std::string names;
  if (tools.is_array())
    for (const auto& t : tools) {
      const json& f = t.contains("function") ? t["function"] : t;
      std::string n = f.value("name", "");
      names += (names.empty() ? "" : ", ") + n;
      if (n == call.name) schema = f.contains("parameters") ? &f["parameters"] : nullptr;
    }
  if (!schema) {
    call.problem = "unknown tool '" + call.name + "'; the available tools are: " + names;
    call.arguments = nullptr;
    return;
  }
  std::string raw = call.raw_arguments;
  while (!raw.empty() && std::isspace(static_cast<unsigned char>(raw.back()))) raw.pop_back();
  std::optional<json> args = raw.empty() ? std::optional<json>(json::object()) : parse_lenient(raw);
  if (args && args->is_string()) args = parse_lenient(args->get<std::string>());  // double-encoded
  if (!args || !args->is_object()) {
    call.problem = "the arguments of '" + call.name + "' are not a JSON object: " + raw.substr(0, 200);
    call.arguments = nullptr;
    return;
  }
  // safe coercion: a number written as a string where the schema asks for a number
  if (schema->contains("properties") && (*schema)["properties"].is_object())
    for (auto it = args->begin(); it != args->end(); ++it) {
      if (!(*schema)["properties"].contains(it.key()) || !it->is_string()) continue;
      const std::string type = (*schema)["properties"][it.key()].value("type", "");
      if (type != "number" && type != "integer") continue;
      std::string s = it->get<std::string>();
      if (!s.empty() && s[0] == '+') s.erase(0, 1);
      char* end = nullptr;
      double v = std::strtod(s.c_str(), &end);
      if (!s.empty() && end && *end == '\0' && std::isfinite(v)) {
        if (type == "integer" && v == std::floor(v)) *it = static_cast<long long>(v);
        else if (type == "number") *it = v;
      }
    }
  json filled;
  std::string err = sm::tools::validate_arguments(*schema, *args, &filled);
  if (!err.empty()) {
    call.problem = call.name + ": " + err;
    call.arguments = *args;
    return;
  }
  call.arguments = filled;
}

// ---------------------------------------------------------------- client

Client::Client(ModelConfig config, std::shared_ptr<TraceWriter> trace) : config_(std::move(config)), trace_(std::move(trace)) {
  static CurlGlobal global;
  std::random_device rd;
  jitter_state_ = (static_cast<unsigned long long>(rd()) << 32) ^ rd();
  sleeper = [](double s) { std::this_thread::sleep_for(std::chrono::duration<double>(s)); };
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
    content.push_back({{"type", "image_url"}, {"image_url", {{"url", "data:" + mime + ";base64," + base64(fitted.bytes)}}}});
  }
  json messages = json::array();
  if (!r.system.empty()) messages.push_back({{"role", "system"}, {"content", r.system}});
  messages.push_back({{"role", "user"}, {"content", content}});
  for (const auto& m : r.extra_messages) messages.push_back(m);
  json body = {{"model", config_.model},
               {"messages", messages},
               {"max_tokens", config_.max_tokens},
               {"temperature", config_.temperature},
               {"top_p", config_.top_p},
               {"stream", false}};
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
  if (rc != CURLE_OK) {
    r.error = std::string("transport: ") + curl_easy_strerror(rc) + (errbuf[0] ? std::string(" (") + errbuf + ")" : "");
    retryable = rc == CURLE_COULDNT_CONNECT || rc == CURLE_OPERATION_TIMEDOUT || rc == CURLE_RECV_ERROR ||
                rc == CURLE_SEND_ERROR || rc == CURLE_GOT_NOTHING || rc == CURLE_PARTIAL_FILE;
    return r;
  }
  if (status != 200) {
    r.error = "HTTP " + std::to_string(status) + ": " + response.substr(0, 300);
    retryable = status == 408 || status == 429 || status >= 500;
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
  for (const auto& c : r.tool_calls) said += "\n<tool_call>{\"name\": " + json(c.name).dump() + ", \"arguments\": " + json(c.raw_arguments).dump() + "}</tool_call>";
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
