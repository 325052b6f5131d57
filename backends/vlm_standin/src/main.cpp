// sm-vlm-standin: an OpenAI-compatible HTTP server (POST /v1/chat/completions, GET /v1/models) on
// loopback that answers with the stand-in pilot (pilot.hpp). A stand-in for tests and demos, not a
// VLM. Fault options make it misbehave on purpose, at given rates, from a seed.
#include <httplib.h>

#include <atomic>
#include <chrono>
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
#include "spacemind/codec/buffers.hpp"

namespace {

std::atomic<bool> g_stop{false};
httplib::Server* g_server = nullptr;

struct Faults {
  double malformed = 0, content_tool_call = 0, wrong_tool = 0, timeout = 0, rate_limit = 0, server_error = 0;
  double timeout_s = 60;
  unsigned long long seed = 1;
};

void usage() {
  std::fprintf(stderr,
               "sm-vlm-standin: the SpaceMind stand-in pilot behind an OpenAI-compatible API (for tests and demos; not a VLM)\n"
               "  --port P            listen port (0: any free port; printed)      [8765]\n"
               "  --bind ADDR         loopback address                              [127.0.0.1]\n"
               "  --port-file F       write the bound port to F\n"
               "  --hfov-deg D        camera horizontal field of view               [50]\n"
               "  --max-translation-m M / --max-rotation-deg D   step limits it keeps to [3 / 30]\n"
               "faults, each a rate in [0,1], drawn per request from --seed:\n"
               "  --malformed-rate R  broken JSON (tool arguments or JSON replies)\n"
               "  --content-tool-call-rate R  tool call written into the content as <tool_call>{...}</tool_call>\n"
               "  --wrong-tool-rate R a tool that was not offered\n"
               "  --timeout-rate R    answer only after --timeout-s S [60]\n"
               "  --rate-limit-rate R HTTP 429 with Retry-After: 1\n"
               "  --server-error-rate R  HTTP 503\n"
               "  --seed N            [1]\n"
               "  --faults SPEC       the same in one word: none | server_error=1,rate_limit=0.2,seed=3,...\n");
}

}  // namespace

int main(int argc, char** argv) {
  sm::codec::keep_large_buffers_in_heap();  // a decoded frame per call: no fresh page faults each time
  std::string bind = "127.0.0.1", port_file;
  int port = 8765;
  Faults f;
  sm::standin::PilotOptions opt;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "sm-vlm-standin: %s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    auto rate = [&](double& dst) {
      dst = std::stod(next());
      if (dst < 0 || dst > 1) {
        std::fprintf(stderr, "sm-vlm-standin: %s must be in [0,1]\n", a.c_str());
        std::exit(2);
      }
    };
    try {
      if (a == "--port") port = std::stoi(next());
      else if (a == "--bind") bind = next();
      else if (a == "--port-file") port_file = next();
      else if (a == "--hfov-deg") opt.hfov_deg = std::stod(next());
      else if (a == "--max-translation-m") opt.max_translation_m = std::stod(next());
      else if (a == "--max-rotation-deg") opt.max_rotation_deg = std::stod(next());
      else if (a == "--malformed-rate") rate(f.malformed);
      else if (a == "--content-tool-call-rate") rate(f.content_tool_call);
      else if (a == "--wrong-tool-rate") rate(f.wrong_tool);
      else if (a == "--timeout-rate") rate(f.timeout);
      else if (a == "--timeout-s") f.timeout_s = std::stod(next());
      else if (a == "--rate-limit-rate") rate(f.rate_limit);
      else if (a == "--server-error-rate") rate(f.server_error);
      else if (a == "--seed") f.seed = std::stoull(next());
      else if (a == "--faults") {
        // one word for deployments: none | name=rate,... (malformed, content_tool_call, wrong_tool,
        // timeout, timeout_s, rate_limit, server_error, seed)
        std::string spec = next();
        if (spec != "none" && !spec.empty()) {
          std::stringstream ss(spec);
          for (std::string kv; std::getline(ss, kv, ',');) {
            auto eq = kv.find('=');
            if (eq == std::string::npos) throw std::invalid_argument(kv);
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
            else throw std::invalid_argument(k);
          }
        }
      }
      else if (a == "--help" || a == "-h") return usage(), 0;
      else {
        std::fprintf(stderr, "sm-vlm-standin: unknown option %s\n", a.c_str());
        usage();
        return 2;
      }
    } catch (const std::exception&) {
      std::fprintf(stderr, "sm-vlm-standin: bad value for %s\n", a.c_str());
      return 2;
    }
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

  httplib::Server server;
  g_server = &server;
  server.set_payload_max_length(64 << 20);
  server.Get("/v1/models", [](const httplib::Request&, httplib::Response& res) {
    nlohmann::json j = {{"object", "list"},
                        {"data", {{{"id", "spacemind-standin-pilot"}, {"object", "model"}, {"owned_by", "spacemind-standin (rule-based stand-in, not a VLM)"}}}}};
    res.set_content(j.dump(), "application/json");
  });
  server.Post("/v1/chat/completions", [&](const httplib::Request& req, httplib::Response& res) {
    const unsigned long long n = ++served;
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
