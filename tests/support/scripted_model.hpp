// A scripted OpenAI-compatible endpoint on a loopback port, for client and gateway tests: each
// request gets the next scripted reply (status, body, headers, delay); the requests are recorded.
// Header-only; needs cpp-httplib.
#pragma once

#include <httplib.h>

#include <atomic>
#include <chrono>
#include <deque>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "spacemind/vlm/config.hpp"

namespace sm::test {

struct ScriptedReply {
  int status = 200;
  std::string body;
  std::vector<std::pair<std::string, std::string>> headers;
  double delay_s = 0;  // the server is slow (for timeout tests)
};

// A chat.completion body with a text reply and optional tool calls [{name, arguments-string}].
inline std::string completion(const std::string& content, const std::vector<std::pair<std::string, std::string>>& calls = {}) {
  nlohmann::json msg = {{"role", "assistant"}, {"content", content}};
  if (!calls.empty()) {
    msg["tool_calls"] = nlohmann::json::array();
    int n = 0;
    for (const auto& [name, args] : calls)
      msg["tool_calls"].push_back(
          {{"id", "call_" + std::to_string(++n)}, {"type", "function"}, {"function", {{"name", name}, {"arguments", args}}}});
  }
  return nlohmann::json({{"id", "x"},
                         {"object", "chat.completion"},
                         {"choices", {{{"index", 0}, {"message", msg}, {"finish_reason", "stop"}}}},
                         {"usage", {{"prompt_tokens", 11}, {"completion_tokens", 7}}}})
      .dump();
}

class ScriptedModel {
 public:
  ScriptedModel() {
    server_.Post("/v1/chat/completions", [this](const httplib::Request& req, httplib::Response& res) {
      ScriptedReply r;
      {
        std::lock_guard<std::mutex> lock(mu_);
        bodies_.push_back(nlohmann::json::parse(req.body, nullptr, false));
        auth_.push_back(req.get_header_value("Authorization"));
        if (!script_.empty()) {
          r = script_.front();
          script_.pop_front();
        } else {
          r = fallback_;
        }
      }
      auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(r.delay_s);
      while (!stopping_ && std::chrono::steady_clock::now() < until) std::this_thread::sleep_for(std::chrono::milliseconds(10));
      res.status = r.status;
      for (const auto& [k, v] : r.headers) res.set_header(k, v);
      res.set_content(r.body, "application/json");
    });
    port_ = server_.bind_to_any_port("127.0.0.1");
    thread_ = std::thread([this] { server_.listen_after_bind(); });
  }
  ~ScriptedModel() {
    stopping_ = true;
    server_.stop();
    thread_.join();
  }
  int port() const { return port_; }
  std::string base_url() const { return "http://127.0.0.1:" + std::to_string(port_) + "/v1"; }
  void push(ScriptedReply r) {
    std::lock_guard<std::mutex> lock(mu_);
    script_.push_back(std::move(r));
  }
  void push_ok(const std::string& body) { push({200, body, {}, 0}); }
  void set_fallback(ScriptedReply r) {
    std::lock_guard<std::mutex> lock(mu_);
    fallback_ = std::move(r);
  }
  std::size_t requests() const {
    std::lock_guard<std::mutex> lock(mu_);
    return bodies_.size();
  }
  nlohmann::json request(std::size_t i) const {
    std::lock_guard<std::mutex> lock(mu_);
    return bodies_.at(i);
  }
  std::string authorization(std::size_t i) const {
    std::lock_guard<std::mutex> lock(mu_);
    return auth_.at(i);
  }

 private:
  httplib::Server server_;
  std::thread thread_;
  int port_ = 0;
  std::atomic<bool> stopping_{false};
  mutable std::mutex mu_;
  std::deque<ScriptedReply> script_;
  ScriptedReply fallback_{500, R"({"error":"script exhausted"})", {}, 0};
  std::vector<nlohmann::json> bodies_;
  std::vector<std::string> auth_;
};

// A tool's argument schema: an object of these properties, all required; closed: nothing else allowed.
inline nlohmann::json object_schema(const nlohmann::json& properties, bool closed = true) {
  std::vector<std::string> required;
  for (auto it = properties.begin(); it != properties.end(); ++it) required.push_back(it.key());
  nlohmann::json o = {{"type", "object"}, {"properties", properties}, {"required", required}};
  if (closed) o["additionalProperties"] = false;
  return o;
}
// A tool as an OpenAI-compatible request lists it.
inline nlohmann::json openai_tool(const std::string& name, const std::string& description, const nlohmann::json& parameters) {
  return {{"type", "function"}, {"function", {{"name", name}, {"description", description}, {"parameters", parameters}}}};
}

// A model config for a scripted server: one attempt, 5 s (the tests of what a caller does with each
// reply, not of the client's retries).
inline sm::vlm::ModelConfig scripted_config(const ScriptedModel& server) {
  sm::vlm::ModelConfig c;
  c.base_url = server.base_url();
  c.model = "scripted";
  c.max_attempts = 1;
  c.timeout_s = 5;
  return c;
}

}  // namespace sm::test
