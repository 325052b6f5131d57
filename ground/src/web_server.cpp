#include "web_server.hpp"

#include <httplib.h>

#include <atomic>
#include <filesystem>
#include <map>
#include <thread>

#include "spacemind/campaign/results.hpp"
#include "web_assets.hpp"

namespace sm::ground {

using nlohmann::json;

namespace {

void send_json(httplib::Response& res, int status, const json& j) {
  res.status = status;
  res.set_content(j.dump(-1, ' ', false, json::error_handler_t::replace), "application/json");
  res.set_header("Cache-Control", "no-store");
}

// Compares without stopping at the first difference.
bool same_token(const std::string& a, const std::string& b) {
  if (a.size() != b.size() || a.empty()) return false;
  unsigned char diff = 0;
  for (std::size_t i = 0; i < a.size(); ++i) diff |= static_cast<unsigned char>(a[i] ^ b[i]);
  return diff == 0;
}

std::string outcome_of(const campaign::Row& r) {
  if (r.state != "done") return r.state;
  if (r.success && *r.success) return "success";
  return r.failure.empty() ? "failed" : r.failure;
}

}  // namespace

json campaign_json(const std::string& dir) {
  const std::string path = (std::filesystem::path(dir) / "results.sqlite").string();
  if (dir.empty() || !std::filesystem::exists(path)) return {{"available", false}};
  campaign::ResultsDb db(path);
  const auto rows = db.rows();
  struct Group {
    std::size_t episodes = 0, done = 0, ok = 0;
    double steps = 0, dv = 0;
    std::size_t dv_n = 0;
  };
  std::map<std::string, Group> groups;
  std::size_t done = 0, ok = 0, aborted = 0;
  std::vector<const campaign::Row*> finished;
  for (const auto& r : rows) {
    Group& g = groups[r.group];
    ++g.episodes;
    if (r.state != "done") continue;
    ++done;
    ++g.done;
    g.steps += r.steps_taken;
    if (r.delta_v_used) {
      g.dv += *r.delta_v_used;
      ++g.dv_n;
    }
    if (r.success && *r.success) {
      ++ok;
      ++g.ok;
    }
    if (r.failure == "aborted") ++aborted;
    finished.push_back(&r);
  }
  json gj = json::array();
  for (const auto& [name, g] : groups)
    gj.push_back({{"group", name},
                  {"episodes", g.episodes},
                  {"done", g.done},
                  {"success_rate", g.done ? json(double(g.ok) / g.done) : json(nullptr)},
                  {"mean_steps", g.done ? json(g.steps / g.done) : json(nullptr)},
                  {"mean_delta_v", g.dv_n ? json(g.dv / g.dv_n) : json(nullptr)}});
  std::sort(finished.begin(), finished.end(), [](auto* a, auto* b) { return a->finished_at > b->finished_at; });
  json recent = json::array();
  for (std::size_t i = 0; i < finished.size() && i < 20; ++i)
    recent.push_back({{"episode_id", finished[i]->key},
                      {"group", finished[i]->group},
                      {"outcome", outcome_of(*finished[i])},
                      {"steps", finished[i]->steps_taken},
                      {"delta_v", finished[i]->delta_v_used ? json(*finished[i]->delta_v_used) : json(nullptr)}});
  const json meta = db.meta();
  return {{"available", true},    {"name", meta.value("campaign", json::object()).value("name", std::string())},
          {"total", rows.size()}, {"done", done},
          {"succeeded", ok},      {"failed", done - ok},
          {"aborted", aborted},   {"success_rate", done ? json(double(ok) / done) : json(nullptr)},
          {"groups", gj},         {"recent", recent}};
}

struct WebServer::Impl {
  WebOptions options;
  ConsoleState& state;
  Commander* commander;
  httplib::Server server;
  std::thread thread;
  int port = 0;
  std::atomic<bool> stopping{false};

  Impl(WebOptions o, ConsoleState& s, Commander* c) : options(std::move(o)), state(s), commander(c) {}

  bool same_origin(const httplib::Request& req) const {
    if (!req.has_header("Origin")) return true;  // not a browser's cross-site request
    const std::string origin = req.get_header_value("Origin");
    const std::string p = std::to_string(port);
    return origin == "http://127.0.0.1:" + p || origin == "http://localhost:" + p || origin == "http://" + options.bind + ":" + p;
  }

  // DNS rebinding: a page of another site whose name was made to resolve to 127.0.0.1 reaches us
  // as "same origin", with its own name in Host; the reads are open, so the Host must be ours.
  bool own_host(const httplib::Request& req) const {
    if (!req.has_header("Host")) return true;                            // HTTP/1.0 clients; a browser always sends it
    if (options.bind == "0.0.0.0" || options.bind == "::") return true;  // served under names we cannot know
    const std::string host = req.get_header_value("Host"), p = ":" + std::to_string(port);
    const std::string bind = options.bind.find(':') != std::string::npos ? "[" + options.bind + "]" : options.bind;
    for (const std::string& h : {std::string("127.0.0.1"), std::string("localhost"), std::string("[::1]"), bind})
      if (host == h + p || host == h) return true;
    return false;
  }

  void routes() {
    server.set_pre_routing_handler([this](const httplib::Request& req, httplib::Response& res) {
      if (own_host(req)) return httplib::Server::HandlerResponse::Unhandled;
      send_json(res, 403, {{"error", "Host '" + req.get_header_value("Host") + "' is not this console"}});
      return httplib::Server::HandlerResponse::Handled;
    });
    server.Get(R"(/|/index\.html|/assets/.*)", [](const httplib::Request& req, httplib::Response& res) {
      const WebAsset* a = find_web_asset(req.path);
      if (!a) return send_json(res, 404, {{"error", "no such file"}});
      res.set_content(reinterpret_cast<const char*>(a->data), a->size, std::string(a->content_type).c_str());
    });
    server.Get("/api/state", [this](const httplib::Request& req, httplib::Response& res) {
      send_json(res, 200, state.snapshot(req.has_param("truth") && req.get_param_value("truth") == "1"));
    });
    server.Get("/api/frame", [this](const httplib::Request&, httplib::Response& res) {
      std::string type, bytes;
      if (!state.frame(type, bytes)) return send_json(res, 404, {{"error", "no camera frame yet"}});
      res.set_header("Cache-Control", "no-store");
      res.set_content(bytes, type.c_str());
    });
    server.Get("/api/campaign", [this](const httplib::Request&, httplib::Response& res) {
      try {
        send_json(res, 200, campaign_json(options.campaign_dir));
      } catch (const std::exception& e) { send_json(res, 500, {{"available", false}, {"error", e.what()}}); }
    });
    server.Get("/api/command/(\\d+)", [this](const httplib::Request& req, httplib::Response& res) {
      auto c = state.command(std::stoull(req.matches[1]));
      if (!c) return send_json(res, 404, {{"error", "no such command"}});
      send_json(res, 200, *c);
    });
    server.Get("/api/stream", [this](const httplib::Request& req, httplib::Response& res) { stream(req, res); });
    server.Post("/api/command", [this](const httplib::Request& req, httplib::Response& res) { command(req, res); });
  }

  void stream(const httplib::Request& req, httplib::Response& res) {
    std::uint64_t after = state.last_event_id();
    if (req.has_header("Last-Event-ID")) after = std::strtoull(req.get_header_value("Last-Event-ID").c_str(), nullptr, 10);
    res.set_header("Cache-Control", "no-store");
    res.set_chunked_content_provider("text/event-stream", [this, after](size_t, httplib::DataSink& sink) mutable {
      if (stopping) return false;
      const auto events = state.events_after(after, std::chrono::milliseconds(2000));
      std::string out;
      if (!events.empty() && events.front().id > after + 1) out += "event: reset\ndata: {}\n\n";  // fell behind
      for (const SseEvent& e : events) {
        out += "id: " + std::to_string(e.id) + "\nevent: " + e.name + "\ndata: " + e.data + "\n\n";
        after = e.id;
      }
      if (out.empty()) out = ": ping\n\n";
      return sink.write(out.data(), out.size());
    });
  }

  void command(const httplib::Request& req, httplib::Response& res) {
    if (!same_origin(req)) return send_json(res, 403, {{"error", "cross-origin command refused"}});
    const std::string auth = req.get_header_value("Authorization");
    const std::string prefix = "Bearer ";
    if (auth.rfind(prefix, 0) != 0 || !same_token(auth.substr(prefix.size()), options.token))
      return send_json(res, 401, {{"error", "a command needs the console token"}});
    if (!commander) return send_json(res, 409, {{"error", "this console sends no commands"}});
    json body = json::parse(req.body, nullptr, false);
    if (body.is_discarded() || !body.is_object()) return send_json(res, 400, {{"error", "the body is not a JSON object"}});
    try {
      const std::uint64_t id = commander->send(body.value("target", std::string()), body.value("name", std::string()),
                                               body.value("args", json::object()), "console " + req.remote_addr);
      send_json(res, 202, {{"correlation_id", id}});
    } catch (const std::exception& e) { send_json(res, 400, {{"error", e.what()}}); }
  }
};

WebServer::WebServer(WebOptions options, ConsoleState& state, Commander* commander)
    : impl_(std::make_unique<Impl>(std::move(options), state, commander)) {}

WebServer::~WebServer() { stop(); }

int WebServer::start() {
  Impl& m = *impl_;
  // each open page holds a thread for its event stream
  m.server.new_task_queue = [] { return new httplib::ThreadPool(32); };
  m.server.set_payload_max_length(64 * 1024);  // a command is a few hundred bytes
  m.routes();
  m.port = m.options.port == 0 ? m.server.bind_to_any_port(m.options.bind)
                               : (m.server.bind_to_port(m.options.bind, m.options.port) ? m.options.port : -1);
  if (m.port < 0) throw std::runtime_error("the console cannot listen on " + m.options.bind + ":" + std::to_string(m.options.port));
  m.thread = std::thread([&m] { m.server.listen_after_bind(); });
  return m.port;
}

void WebServer::stop() {
  Impl& m = *impl_;
  m.stopping = true;
  m.server.stop();
  if (m.thread.joinable()) m.thread.join();
}

std::string WebServer::url() const { return "http://" + impl_->options.bind + ":" + std::to_string(impl_->port) + "/"; }

}  // namespace sm::ground
