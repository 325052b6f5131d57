// sm-vlm-standin: an OpenAI-compatible HTTP server (POST /v1/chat/completions, GET /v1/models) on
// loopback that answers with the stand-in pilot (pilot.hpp). A stand-in for tests and demos, not a
// VLM. Fault options make it misbehave on purpose, at given rates, from a seed.
#include <httplib.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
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
  double seed = 1;  // a whole number (the options say so); kept as a number like the others
};

// Each fault knob once: its option, its key in --faults, its field, its range and doc.
struct FaultKnob {
  const char* option;
  const char* key;
  double Faults::*field;
  double max;
  const char* doc;
};
const std::vector<FaultKnob>& fault_knobs() {
  static const std::vector<FaultKnob> k = {
      {"malformed-rate", "malformed", &Faults::malformed, 1, "fault rate: broken JSON (tool arguments or JSON replies)"},
      {"content-tool-call-rate", "content_tool_call", &Faults::content_tool_call, 1,
       "fault rate: tool call written into the content as <tool_call>{...}</tool_call>"},
      {"wrong-tool-rate", "wrong_tool", &Faults::wrong_tool, 1, "fault rate: a tool that was not offered"},
      {"timeout-rate", "timeout", &Faults::timeout, 1, "fault rate: answer only after --timeout-s"},
      {"timeout-s", "timeout_s", &Faults::timeout_s, 3600, "the slow answer's delay, s"},
      {"rate-limit-rate", "rate_limit", &Faults::rate_limit, 1, "fault rate: HTTP 429 with Retry-After: 1"},
      {"server-error-rate", "server_error", &Faults::server_error, 1, "fault rate: HTTP 503"},
  };
  return k;
}

const std::vector<sm::cli::Option>& options() {
  using O = sm::cli::Option;
  static const std::vector<sm::cli::Option> o = {
      O::Int("port", "P", "listen port (0: any free port; printed)", 0, 65535, 8765),
      O::Text("bind", "ADDR", "loopback address [127.0.0.1]"),
      O::Text("port-file", "F", "write the bound port to F"),
      O::Number("hfov-deg", "D", "camera horizontal field of view", 1, 179, 50, "deg"),
      O::Number("max-translation-m", "M", "step limit it keeps to", 0.01, 1000, 3, "m"),
      O::Number("max-rotation-deg", "D", "step limit it keeps to", 0.1, 360, 30, "deg"),
      O::Int("seed", "N", "fault draws per request from this seed", 0, 9.0e15, 1),
      O::Number("latency-s", "S", "a served model's time per call: each answer takes at least S seconds", 0, 600, 0, "s"),
      O::Int("concurrency", "N", "calls served at once, like a server's batch; the rest wait their turn (0: no limit)", 0, 4096, 0),
      O::Text("faults", "SPEC", "the same in one word: none | server_error=1,rate_limit=0.2,seed=3,..."),
  };
  static const std::vector<sm::cli::Option> all = [] {
    std::vector<sm::cli::Option> v = o;
    for (const auto& k : fault_knobs()) v.push_back(O::Number(k.option, k.max == 1 ? "R" : "S", k.doc, 0, k.max, Faults{}.*k.field));
    return v;
  }();
  return all;
}

void usage(FILE* to = stderr) {
  std::fprintf(to, "sm-vlm-standin: the SpaceMind stand-in pilot behind an OpenAI-compatible API (for tests and demos; not a VLM)\n%s",
               sm::cli::usage("sm-vlm-standin", options()).c_str());
}

// What the command line asks for.
struct Config {
  std::string bind = "127.0.0.1", port_file;
  int port = 8765;
  double latency_s = 0;
  int concurrency = 0;
  Faults faults;
  sm::standin::PilotOptions pilot;
};

// --faults: one word for deployments, none | name=value,... (malformed, content_tool_call,
// wrong_tool, timeout, timeout_s, rate_limit, server_error, seed). Throws naming the bad entry.
void read_fault_spec(const std::string& spec, Faults& f) {
  if (spec == "none" || spec.empty()) return;
  std::vector<std::string> keys = {"seed"};
  for (const auto& k : fault_knobs()) keys.push_back(k.key);
  std::stringstream ss(spec);
  for (std::string kv; std::getline(ss, kv, ',');) {
    auto eq = kv.find('=');
    if (eq == std::string::npos) throw std::invalid_argument("'" + kv + "' is not name=value");
    const std::string key = kv.substr(0, eq);
    const double v = sm::cli::number_or(kv.substr(eq + 1), std::nan(""));
    if (!std::isfinite(v) || v < 0) throw std::invalid_argument("'" + kv + "' needs a number >= 0");
    if (key == "seed") {
      f.seed = std::floor(v);
      continue;
    }
    const auto k = std::find_if(fault_knobs().begin(), fault_knobs().end(), [&](const FaultKnob& x) { return key == x.key; });
    if (k == fault_knobs().end()) {
      const std::string near = sm::cli::closest(key, keys);
      throw std::invalid_argument("unknown fault '" + key + "'" + (near.empty() ? "" : " (did you mean " + near + "?)"));
    }
    if (v > k->max)
      throw std::invalid_argument(
          "'" + kv + "': " + (k->max == 1 ? std::string("a rate is in [0,1]") : "at most " + std::to_string(static_cast<int>(k->max))));
    f.*k->field = v;
  }
}

// The options (typed: ranges checked when parsed, defaults the declared ones); exits 0 on --help
// and 64 on a bad option, 2 on a bind address off loopback.
Config read_config(int argc, char** argv) {
  const auto parsed = sm::cli::parse(argc, argv, 1, options());
  if (parsed.help) usage(stdout), std::exit(0);
  if (!parsed.error.empty()) std::fprintf(stderr, "sm-vlm-standin: %s\n", parsed.error.c_str()), usage(), std::exit(64);
  Config c;
  Faults& f = c.faults;
  c.port = static_cast<int>(parsed.integer("port", c.port));
  c.bind = parsed.get("bind", c.bind);
  c.port_file = parsed.get("port-file", "");
  c.pilot.hfov_deg = parsed.number("hfov-deg", c.pilot.hfov_deg);
  c.pilot.max_translation_m = parsed.number("max-translation-m", c.pilot.max_translation_m);
  c.pilot.max_rotation_deg = parsed.number("max-rotation-deg", c.pilot.max_rotation_deg);
  for (const auto& k : fault_knobs()) f.*k.field = parsed.number(k.option, f.*k.field);
  f.seed = static_cast<double>(parsed.integer("seed", static_cast<std::int64_t>(f.seed)));
  c.latency_s = parsed.number("latency-s", 0);
  c.concurrency = static_cast<int>(parsed.integer("concurrency", 0));
  try {
    read_fault_spec(parsed.get("faults", "none"), f);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "sm-vlm-standin: bad value for --faults: %s\n", e.what());
    usage();
    std::exit(64);
  }
  if (c.bind.rfind("127.", 0) != 0 && c.bind != "localhost") {
    std::fprintf(stderr, "sm-vlm-standin: refusing to bind %s: loopback only\n", c.bind.c_str());
    std::exit(2);
  }
  return c;
}

void say(const char* fmt, unsigned long long n, const std::string& what) {
  std::printf(fmt, n, what.c_str());
  std::fflush(stdout);
}

// The chat endpoint: the pilot's answer, with the configured faults drawn from the seed, served
// like a model behind a batch (at most --concurrency calls at once, each at least --latency-s).
class Service {
 public:
  explicit Service(const Config& c) : c_(c), rng_(static_cast<std::uint64_t>(c.faults.seed)) {}

  void chat(const httplib::Request& req, httplib::Response& res) {
    const unsigned long long n = ++served_;
    Slot slot{*this};
    const auto service_until = slot.take();
    nlohmann::json body = nlohmann::json::parse(req.body, nullptr, false);
    if (body.is_discarded() || !body.is_object() || !body.contains("messages")) {
      res.status = 400;
      res.set_content(R"j({"error":{"message":"the body must be a JSON object with messages","type":"invalid_request_error"}})j",
                      "application/json");
      return;
    }
    if (http_fault(n, res)) return;
    sm::standin::CallType type;
    nlohmann::json msg = sm::standin::answer(body, c_.pilot, &type);
    const std::string fault = reply_faults(msg);
    const nlohmann::json reply = completion(n, body, msg, req.body.size());
    // the modelled service time (a served model's, not synchronisation); the slot is freed after it
    while (!g_stop && std::chrono::steady_clock::now() < service_until)
      std::this_thread::sleep_for(
          std::min<std::chrono::steady_clock::duration>(service_until - std::chrono::steady_clock::now(), std::chrono::milliseconds(50)));
    res.set_content(reply.dump(), "application/json");
    const std::string what = msg.contains("tool_calls") ? msg["tool_calls"][0]["function"]["name"].get<std::string>() : "text";
    std::printf("[standin] #%llu call=%s answer=%s%s%s\n", n, sm::standin::to_string(type), what.c_str(),
                fault.empty() ? "" : " fault=", fault.c_str());
    std::fflush(stdout);
  }

 private:
  // A place in the batch, held for the call's service time (none when the concurrency is unlimited).
  struct Slot {
    Service& s;
    bool held = false;
    std::chrono::steady_clock::time_point take() {
      if (s.c_.concurrency > 0) {
        std::unique_lock<std::mutex> l(s.slots_mu_);
        s.slots_cv_.wait(l, [&] { return s.in_service_ < s.c_.concurrency || g_stop; });
        ++s.in_service_;
        held = true;
      }
      return std::chrono::steady_clock::now() +
             std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(s.c_.latency_s));
    }
    ~Slot() {
      if (!held) return;
      {
        std::lock_guard<std::mutex> l(s.slots_mu_);
        --s.in_service_;
      }
      s.slots_cv_.notify_one();
    }
  };

  bool draw(double r) {
    if (r <= 0) return false;
    std::lock_guard<std::mutex> lock(rng_mu_);
    return std::uniform_real_distribution<double>(0, 1)(rng_) < r;
  }

  // 429, 503 (answered here: true) or a slow answer (then the call goes on).
  bool http_fault(unsigned long long n, httplib::Response& res) {
    const Faults& f = c_.faults;
    if (draw(f.rate_limit)) {
      res.status = 429;
      res.set_header("Retry-After", "1");
      res.set_content(R"j({"error":{"message":"rate limit (stand-in fault)","type":"rate_limit"}})j", "application/json");
      say("[standin] #%llu fault=%s\n", n, "429");
      return true;
    }
    if (draw(f.server_error)) {
      res.status = 503;
      res.set_content(R"j({"error":{"message":"unavailable (stand-in fault)"}})j", "application/json");
      say("[standin] #%llu fault=%s\n", n, "503");
      return true;
    }
    if (draw(f.timeout)) {
      char secs[32];
      std::snprintf(secs, sizeof secs, "%.1f", f.timeout_s);
      say("[standin] #%llu fault=timeout (%s s)\n", n, secs);
      auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(f.timeout_s);
      while (!g_stop && std::chrono::steady_clock::now() < until) std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    return false;
  }

  // The faults in the answer itself (a tool not offered, broken JSON, the call in the content);
  // returns their names.
  std::string reply_faults(nlohmann::json& msg) {
    const Faults& f = c_.faults;
    std::string fault;
    const bool has_call = msg.contains("tool_calls");
    if (has_call && draw(f.wrong_tool)) {
      msg["tool_calls"][0]["function"]["name"] = "move_forward";
      fault = "wrong_tool";
    }
    if (draw(f.malformed)) {
      if (has_call)
        msg["tool_calls"][0]["function"]["arguments"] = "{\"dx\": 1.0, \"dy\"";
      else
        msg["content"] = msg["content"].get<std::string>().substr(0, msg["content"].get<std::string>().size() / 2);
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
    return fault;
  }

  static nlohmann::json completion(unsigned long long n, const nlohmann::json& body, const nlohmann::json& msg, std::size_t prompt_chars) {
    return {{"id", "standin-" + std::to_string(n)},
            {"object", "chat.completion"},
            {"created", static_cast<long long>(std::time(nullptr))},
            {"model", body.value("model", "spacemind-standin-pilot")},
            {"system_fingerprint", "spacemind-standin"},
            {"choices", {{{"index", 0}, {"message", msg}, {"finish_reason", msg.contains("tool_calls") ? "tool_calls" : "stop"}}}},
            {"usage",
             {{"prompt_tokens", prompt_chars / 4},
              {"completion_tokens", msg.dump().size() / 4},
              {"total_tokens", prompt_chars / 4 + msg.dump().size() / 4}}}};
  }

  const Config& c_;
  std::mt19937_64 rng_;
  std::mutex rng_mu_;
  std::atomic<unsigned long long> served_{0};
  std::mutex slots_mu_;
  std::condition_variable slots_cv_;
  int in_service_ = 0;
};

}  // namespace

int main(int argc, char** argv) {
  sm::codec::keep_large_buffers_in_heap();  // a decoded frame per call: no fresh page faults each time
  const Config c = read_config(argc, argv);
  Service service(c);
  httplib::Server server;
  g_server = &server;
  server.new_task_queue = [] { return new httplib::ThreadPool(64); };  // callers beyond the batch wait in a queue, not at accept
  server.set_payload_max_length(64 << 20);
  server.Get("/v1/models", [](const httplib::Request&, httplib::Response& res) {
    nlohmann::json j = {
        {"object", "list"},
        {"data",
         {{{"id", "spacemind-standin-pilot"}, {"object", "model"}, {"owned_by", "spacemind-standin (rule-based stand-in, not a VLM)"}}}}};
    res.set_content(j.dump(), "application/json");
  });
  server.Post("/v1/chat/completions", [&](const httplib::Request& req, httplib::Response& res) { service.chat(req, res); });
  std::signal(SIGINT, [](int) {
    g_stop = true;
    if (g_server) g_server->stop();
  });
  std::signal(SIGTERM, [](int) {
    g_stop = true;
    if (g_server) g_server->stop();
  });
  int port = c.port;
  if (port == 0)
    port = server.bind_to_any_port(c.bind);
  else if (!server.bind_to_port(c.bind, port))
    port = -1;
  if (port <= 0) {
    std::fprintf(stderr, "sm-vlm-standin: cannot listen on %s\n", c.bind.c_str());
    return 1;
  }
  if (!c.port_file.empty()) {
    std::string tmp = c.port_file + ".tmp";
    { std::ofstream(tmp) << port << "\n"; }
    std::rename(tmp.c_str(), c.port_file.c_str());
  }
  std::printf("sm-vlm-standin: stand-in pilot (not a VLM) listening on http://%s:%d/v1\n", c.bind.c_str(), port);
  std::fflush(stdout);
  server.listen_after_bind();
  return 0;
}
