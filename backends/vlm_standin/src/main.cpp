// sm-vlm-standin: an OpenAI-compatible HTTP server (POST /v1/chat/completions, GET /v1/models) on
// loopback that answers with the stand-in pilot (pilot.hpp). A stand-in for tests and demos, not a
// VLM. Fault options make it misbehave on purpose, at given rates, from a seed.
#include <httplib.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>
#include <mutex>
#include <random>
#include <sstream>
#include <string>
#include <thread>

#include "pilot.hpp"
#include "spacemind/cli.hpp"
#include "spacemind/codec/buffers.hpp"

namespace {

std::atomic<bool> g_stop{false};
httplib::Server* g_server = nullptr;

struct Faults {
  double malformed = 0, content_tool_call = 0, wrong_tool = 0, timeout = 0, rate_limit = 0, server_error = 0;
  double timeout_s = 60;
  unsigned long long seed = 1;
};

const std::vector<sm::cli::Option>& options() {
  static const std::vector<sm::cli::Option> o = {
      {"port", "P", "listen port (0: any free port; printed) [8765]"},
      {"bind", "ADDR", "loopback address [127.0.0.1]"},
      {"port-file", "F", "write the bound port to F"},
      {"hfov-deg", "D", "camera horizontal field of view [50]"},
      {"max-translation-m", "M", "step limit it keeps to [3]"},
      {"max-rotation-deg", "D", "step limit it keeps to [30]"},
      {"malformed-rate", "R", "fault rate in [0,1]: broken JSON (tool arguments or JSON replies)"},
      {"content-tool-call-rate", "R", "fault rate: tool call written into the content as <tool_call>{...}</tool_call>"},
      {"wrong-tool-rate", "R", "fault rate: a tool that was not offered"},
      {"timeout-rate", "R", "fault rate: answer only after --timeout-s"},
      {"timeout-s", "S", "the slow answer's delay [60]"},
      {"rate-limit-rate", "R", "fault rate: HTTP 429 with Retry-After: 1"},
      {"server-error-rate", "R", "fault rate: HTTP 503"},
      {"seed", "N", "fault draws per request from this seed [1]"},
      {"latency-s", "S", "a served model's time per call: each answer takes at least S seconds [0]"},
      {"concurrency", "N", "calls served at once, like a server's batch; the rest wait their turn (0: no limit) [0]"},
      {"faults", "SPEC", "the same in one word: none | server_error=1,rate_limit=0.2,seed=3,..."},
  };
  return o;
}

void usage(FILE* to = stderr) {
  std::fprintf(to, "sm-vlm-standin: the SpaceMind stand-in pilot behind an OpenAI-compatible API (for tests and demos; not a VLM)\n%s",
               sm::cli::usage("sm-vlm-standin", options()).c_str());
}

}  // namespace

int main(int argc, char** argv) {
  sm::codec::keep_large_buffers_in_heap();  // a decoded frame per call: no fresh page faults each time
  std::string bind = "127.0.0.1", port_file;
  double latency_s = 0;
  int concurrency = 0;
  int port = 8765;
  Faults f;
  sm::standin::PilotOptions opt;
  const auto parsed = sm::cli::parse(argc, argv, 1, options());
  if (!parsed.error.empty()) {
    std::fprintf(stderr, "sm-vlm-standin: %s\n", parsed.error.c_str());
    usage();
    return 64;
  }
  if (parsed.help) return usage(stdout), 0;
  std::string a;  // the option being read, for the error message
  try {
    auto num = [&](const char* name, double fallback) {
      a = std::string("--") + name;
      return parsed.has(name) ? std::stod(parsed.get(name)) : fallback;
    };
    auto rate = [&](const char* name, double& dst) {
      dst = num(name, dst);
      if (!(dst >= 0 && dst <= 1)) throw std::invalid_argument("a rate is in [0,1]");
    };
    port = static_cast<int>(num("port", port));
    bind = parsed.get("bind", bind);
    port_file = parsed.get("port-file", "");
    opt.hfov_deg = num("hfov-deg", opt.hfov_deg);
    opt.max_translation_m = num("max-translation-m", opt.max_translation_m);
    opt.max_rotation_deg = num("max-rotation-deg", opt.max_rotation_deg);
    rate("malformed-rate", f.malformed);
    rate("content-tool-call-rate", f.content_tool_call);
    rate("wrong-tool-rate", f.wrong_tool);
    rate("timeout-rate", f.timeout);
    f.timeout_s = num("timeout-s", f.timeout_s);
    latency_s = num("latency-s", 0);
    concurrency = static_cast<int>(num("concurrency", 0));
    if (latency_s < 0 || latency_s > 600 || concurrency < 0 || concurrency > 4096) {
      std::fprintf(stderr, "sm-vlm-standin: --latency-s must be 0-600 and --concurrency 0-4096\n");
      return 64;
    }
    rate("rate-limit-rate", f.rate_limit);
    rate("server-error-rate", f.server_error);
    f.seed = static_cast<unsigned long long>(num("seed", static_cast<double>(f.seed)));
    // one word for deployments: none | name=rate,... (malformed, content_tool_call, wrong_tool,
    // timeout, timeout_s, rate_limit, server_error, seed)
    a = "--faults";
    const std::string spec = parsed.get("faults", "none");
    if (spec != "none" && !spec.empty()) {
      static const std::vector<std::string> keys = {"malformed", "content_tool_call", "wrong_tool", "timeout",
                                                    "timeout_s", "rate_limit", "server_error", "seed"};
      std::stringstream ss(spec);
      for (std::string kv; std::getline(ss, kv, ',');) {
        auto eq = kv.find('=');
        if (eq == std::string::npos) throw std::invalid_argument("'" + kv + "' is not name=value");
        const std::string k = kv.substr(0, eq);
        const double v = std::stod(kv.substr(eq + 1));
        if (k == "malformed") f.malformed = v;
        else if (k == "content_tool_call") f.content_tool_call = v;
        else if (k == "wrong_tool") f.wrong_tool = v;
        else if (k == "timeout") f.timeout = v;
        else if (k == "timeout_s") f.timeout_s = v;
        else if (k == "rate_limit") f.rate_limit = v;
        else if (k == "server_error") f.server_error = v;
        else if (k == "seed") f.seed = static_cast<unsigned long long>(v);
        else {
          const std::string near = sm::cli::closest(k, keys);
          throw std::invalid_argument("unknown fault '" + k + "'" + (near.empty() ? "" : " (did you mean " + near + "?)"));
        }
      }
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "sm-vlm-standin: bad value for %s: %s\n", a.c_str(), e.what());
    usage();
    return 64;
  }
  if (bind.rfind("127.", 0) != 0 && bind != "localhost") {
    std::fprintf(stderr, "sm-vlm-standin: refusing to bind %s: loopback only\n", bind.c_str());
    return 2;
  }

  std::mt19937_64 rng(f.seed);
  std::mutex rng_mu;
  auto draw = [&](double r) {
    if (r <= 0) return false;
    std::lock_guard<std::mutex> lock(rng_mu);
    return std::uniform_real_distribution<double>(0, 1)(rng) < r;
  };
  std::atomic<unsigned long long> served{0};
  // a served model's batch: at most `concurrency` calls in service, each for at least latency_s
  std::mutex slots_mu;
  std::condition_variable slots_cv;
  int in_service = 0;

  httplib::Server server;
  g_server = &server;
  server.new_task_queue = [] { return new httplib::ThreadPool(64); };  // callers beyond the batch wait in a queue, not at accept
  server.set_payload_max_length(64 << 20);
  server.Get("/v1/models", [](const httplib::Request&, httplib::Response& res) {
    nlohmann::json j = {{"object", "list"},
                        {"data", {{{"id", "spacemind-standin-pilot"}, {"object", "model"}, {"owned_by", "spacemind-standin (rule-based stand-in, not a VLM)"}}}}};
    res.set_content(j.dump(), "application/json");
  });
  server.Post("/v1/chat/completions", [&](const httplib::Request& req, httplib::Response& res) {
    const unsigned long long n = ++served;
    struct Slot {
      std::mutex& mu;
      std::condition_variable& cv;
      int& used;
      bool held = false;
      ~Slot() {
        if (!held) return;
        { std::lock_guard<std::mutex> l(mu); --used; }
        cv.notify_one();
      }
    } slot{slots_mu, slots_cv, in_service};
    const auto service_until = [&] {
      if (concurrency > 0) {
        std::unique_lock<std::mutex> l(slots_mu);
        slots_cv.wait(l, [&] { return in_service < concurrency || g_stop; });
        ++in_service;
        slot.held = true;
      }
      return std::chrono::steady_clock::now() +
             std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(latency_s));
    }();
    nlohmann::json body = nlohmann::json::parse(req.body, nullptr, false);
    if (body.is_discarded() || !body.is_object() || !body.contains("messages")) {
      res.status = 400;
      res.set_content(R"j({"error":{"message":"the body must be a JSON object with messages","type":"invalid_request_error"}})j", "application/json");
      return;
    }
    if (draw(f.rate_limit)) {
      res.status = 429;
      res.set_header("Retry-After", "1");
      res.set_content(R"j({"error":{"message":"rate limit (stand-in fault)","type":"rate_limit"}})j", "application/json");
      std::printf("[standin] #%llu fault=429\n", n);
      std::fflush(stdout);
      return;
    }
    if (draw(f.server_error)) {
      res.status = 503;
      res.set_content(R"j({"error":{"message":"unavailable (stand-in fault)"}})j", "application/json");
      std::printf("[standin] #%llu fault=503\n", n);
      std::fflush(stdout);
      return;
    }
    if (draw(f.timeout)) {
      std::printf("[standin] #%llu fault=timeout (%.1f s)\n", n, f.timeout_s);
      std::fflush(stdout);
      auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(f.timeout_s);
      while (!g_stop && std::chrono::steady_clock::now() < until) std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    sm::standin::CallType type;
    nlohmann::json msg = sm::standin::answer(body, opt, &type);
    std::string fault;
    const bool has_call = msg.contains("tool_calls");
    if (has_call && draw(f.wrong_tool)) {
      msg["tool_calls"][0]["function"]["name"] = "move_forward";
      fault = "wrong_tool";
    }
    if (draw(f.malformed)) {
      if (has_call) msg["tool_calls"][0]["function"]["arguments"] = "{\"dx\": 1.0, \"dy\"";
      else msg["content"] = msg["content"].get<std::string>().substr(0, msg["content"].get<std::string>().size() / 2);
      fault += fault.empty() ? "malformed" : "+malformed";
    }
    if (has_call && draw(f.content_tool_call)) {
      const auto& fn = msg["tool_calls"][0]["function"];
      nlohmann::json args = nlohmann::json::parse(fn["arguments"].get<std::string>(), nullptr, false);
      nlohmann::json call = {{"name", fn["name"]}, {"arguments", args.is_discarded() ? nlohmann::json(fn["arguments"]) : args}};
      msg["content"] = msg["content"].get<std::string>() + "\n<tool_call>\n" + call.dump() + "\n</tool_call>";
      msg.erase("tool_calls");
      fault += fault.empty() ? "content_tool_call" : "+content_tool_call";
    }
    const std::size_t prompt_chars = req.body.size();
    nlohmann::json reply = {{"id", "standin-" + std::to_string(n)},
                            {"object", "chat.completion"},
                            {"created", static_cast<long long>(std::time(nullptr))},
                            {"model", body.value("model", "spacemind-standin-pilot")},
                            {"system_fingerprint", "spacemind-standin"},
                            {"choices", {{{"index", 0}, {"message", msg}, {"finish_reason", msg.contains("tool_calls") ? "tool_calls" : "stop"}}}},
                            {"usage", {{"prompt_tokens", prompt_chars / 4}, {"completion_tokens", msg.dump().size() / 4}, {"total_tokens", prompt_chars / 4 + msg.dump().size() / 4}}}};
    // the modelled service time (a served model's, not synchronisation); the slot is freed after it
    while (!g_stop && std::chrono::steady_clock::now() < service_until)
      std::this_thread::sleep_for(std::min<std::chrono::steady_clock::duration>(service_until - std::chrono::steady_clock::now(),
                                                                                std::chrono::milliseconds(50)));
    res.set_content(reply.dump(), "application/json");
    std::string what = msg.contains("tool_calls") ? msg["tool_calls"][0]["function"]["name"].get<std::string>() : "text";
    std::printf("[standin] #%llu call=%s answer=%s%s%s\n", n, sm::standin::to_string(type), what.c_str(), fault.empty() ? "" : " fault=", fault.c_str());
    std::fflush(stdout);
  });

  std::signal(SIGINT, [](int) { g_stop = true; if (g_server) g_server->stop(); });
  std::signal(SIGTERM, [](int) { g_stop = true; if (g_server) g_server->stop(); });
  if (port == 0) port = server.bind_to_any_port(bind);
  else if (!server.bind_to_port(bind, port)) port = -1;
  if (port <= 0) {
    std::fprintf(stderr, "sm-vlm-standin: cannot listen on %s\n", bind.c_str());
    return 1;
  }
  if (!port_file.empty()) {
    std::string tmp = port_file + ".tmp";
    { std::ofstream(tmp) << port << "\n"; }
    std::rename(tmp.c_str(), port_file.c_str());
  }
  std::printf("sm-vlm-standin: stand-in pilot (not a VLM) listening on http://%s:%d/v1\n", bind.c_str(), port);
  std::fflush(stdout);
  server.listen_after_bind();
  return 0;
}
