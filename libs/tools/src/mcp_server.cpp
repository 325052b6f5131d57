#include "spacemind/tools/mcp_server.hpp"
#include "spacemind/tools/tool_registry.hpp"

#include <httplib.h>

#include <arpa/inet.h>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <mutex>
#include <random>
#include <thread>
#include <tuple>

namespace sm::tools {

namespace {
json rpc_error(const json& id, int code, const std::string& message) {
  return {{"jsonrpc", "2.0"}, {"id", id}, {"error", {{"code", code}, {"message", message}}}};
}
json rpc_result(const json& id, json result) { return {{"jsonrpc", "2.0"}, {"id", id}, {"result", std::move(result)}}; }
}  // namespace

std::optional<json> parse_message(const std::string& text, json* error) {
  if (json_nested_deeper_than(text, kMaxMessageDepth)) {  // json recurses per level: refused before parsing
    *error = rpc_error(nullptr, -32600, "invalid request: nested deeper than " + std::to_string(kMaxMessageDepth) + " levels");
    return std::nullopt;
  }
  json msg = json::parse(text, nullptr, false);
  if (msg.is_discarded()) {
    *error = rpc_error(nullptr, -32700, "parse error: not valid JSON");
    return std::nullopt;
  }
  return msg;
}

std::optional<json> McpSession::handle_text(const std::string& text) {
  json error;
  auto msg = parse_message(text, &error);
  if (!msg) return error;
  return handle(*msg);
}

std::optional<json> McpSession::handle(const json& msg) {
  if (msg.is_array()) return rpc_error(nullptr, -32600, "batch requests are not supported");
  const json no_id;
  if (!msg.is_object() || !msg.contains("jsonrpc") || msg["jsonrpc"] != "2.0")
    return rpc_error(msg.is_object() && msg.contains("id") ? msg["id"] : no_id, -32600, "not a JSON-RPC 2.0 message");
  if (!msg.contains("method")) return std::nullopt;  // a response to us: we send no requests
  if (!msg["method"].is_string()) return rpc_error(msg.contains("id") ? msg["id"] : no_id, -32600, "method must be a string");
  const std::string method = msg["method"].get<std::string>();
  const bool notification = !msg.contains("id");
  const json id = notification ? json() : msg["id"];
  if (notification) return std::nullopt;  // notifications/initialized, cancelled, ...
  const json params = msg.contains("params") ? msg["params"] : json::object();
  if (!params.is_object()) return rpc_error(id, -32602, "params must be an object");
  if (method == "initialize") {
    const std::string asked =
        params.contains("protocolVersion") && params["protocolVersion"].is_string() ? params["protocolVersion"].get<std::string>() : "";
    protocol_version_ = kSupportedProtocolVersions[0];
    for (const char* v : kSupportedProtocolVersions)
      if (asked == v) protocol_version_ = v;
    return rpc_result(id, {{"protocolVersion", protocol_version_},
                           {"capabilities", {{"tools", {{"listChanged", false}}}}},
                           {"serverInfo", {{"name", "spacemind-tools"}, {"title", "SpaceMind tools"}, {"version", "0.1.0"}}},
                           {"instructions",
                            "Tools of a SpaceMind servicing spacecraft: perception, motion in the body "
                            "frame (metres, degrees), exposure, knowledge and a sandboxed calculator."}});
  }
  if (method == "ping") return rpc_result(id, json::object());
  if (method == "tools/list" || method == "tools/call") {
    if (method == "tools/call" && (!params.is_object() || !params.contains("name") || !params["name"].is_string()))
      return rpc_error(id, -32602, "tools/call needs params.name (a string)");
    if (method == "tools/call" && params.contains("arguments") && !params["arguments"].is_object())
      return rpc_error(id, -32602, "tools/call params.arguments must be an object");
    bool protocol_error = false;
    json out;
    try {  // whatever the endpoint throws is this request's error, never the server's end
      out = endpoint_({{"method", method}, {"params", params}}, &protocol_error);
    } catch (const std::exception& e) { return rpc_error(id, -32603, std::string("internal error: ") + e.what()); }
    if (!out.is_object()) return rpc_error(id, -32603, "internal error: the tools endpoint gave no JSON object");
    if (protocol_error) {
      const json& e = out.value("error", json::object());
      return rpc_error(id, e.value("code", -32603), e.value("message", "internal error"));
    }
    if (method == "tools/list") out.erase("_meta");
    return rpc_result(id, out);
  }
  return rpc_error(id, -32601, "method '" + method + "' not found");
}

int serve_stdio(ToolEndpoint endpoint) {
  McpSession session(std::move(endpoint));
  std::string line;
  while (std::getline(std::cin, line)) {
    if (line.empty() || line == "\r") continue;
    std::optional<json> reply;
    try {
      reply = session.handle_text(line);
    } catch (const std::exception& e) { reply = rpc_error(nullptr, -32603, std::string("internal error: ") + e.what()); }
    if (!reply) continue;
    const std::string out = reply->dump() + "\n";
    std::fwrite(out.data(), 1, out.size(), stdout);
    std::fflush(stdout);
  }
  return 0;
}

namespace {
// The server's own origins: http (we serve no TLS) on our port, by the loopback names or the bind
// address. Another local port is another site (a page served by some other local program), so it
// is refused like any foreign origin; --allow-origin style exceptions go in allowed_origins.
bool own_origin(const std::string& origin, const HttpOptions& o) {
  const std::string port = ":" + std::to_string(o.port);
  const std::string bind = o.bind.find(':') != std::string::npos ? "[" + o.bind + "]" : o.bind;
  for (const std::string& host : {std::string("127.0.0.1"), std::string("localhost"), std::string("[::1]"), bind})
    if (origin == "http://" + host + port) return true;
  return false;
}
// 128 bits from the kernel's generator: a session id is a capability, so it must not be guessable
// from earlier ones (a seeded mt19937_64 is).
std::string new_session_id() {
  unsigned char raw[16] = {};
  std::ifstream urandom("/dev/urandom", std::ios::binary);
  urandom.read(reinterpret_cast<char*>(raw), sizeof raw);
  if (!urandom) {  // not expected on Linux; still unpredictable enough for a loopback default
    std::random_device rd;
    for (auto& b : raw) b = static_cast<unsigned char>(rd());
  }
  char buf[33];
  for (int i = 0; i < 16; ++i) std::snprintf(buf + 2 * i, 3, "%02x", raw[i]);
  return buf;
}
}  // namespace

bool tokens_equal(const std::string& given, const std::string& expected) {
  // Time depends on the expected token's length only, never on where the first difference is.
  unsigned char diff = given.size() == expected.size() ? 0 : 1;
  for (std::size_t i = 0; i < expected.size(); ++i) diff |= static_cast<unsigned char>((i < given.size() ? given[i] : 0) ^ expected[i]);
  return diff == 0;
}

bool is_loopback_address(const std::string& host) {
  if (host == "localhost") return true;
  in_addr v4{};
  if (::inet_pton(AF_INET, host.c_str(), &v4) == 1) return (ntohl(v4.s_addr) >> 24) == 127;
  in6_addr v6{};
  if (::inet_pton(AF_INET6, host.c_str(), &v6) == 1) return IN6_IS_ADDR_LOOPBACK(&v6);
  return false;
}

std::string check_http_options(const HttpOptions& o) {
  if (o.port < 1 || o.port > 65535) return "port " + std::to_string(o.port) + " is not in 1..65535";
  if (!is_loopback_address(o.bind) && o.bearer_token.empty())
    return "binding " + o.bind + " (not loopback) needs a bearer token (--token T or SPACEMIND_MCP_TOKEN): the tools move the spacecraft";
  if (!o.bearer_token.empty() && o.bearer_token.size() < 16 && !is_loopback_address(o.bind))
    return "a token for a bind that is not loopback must have at least 16 characters";
  if (o.max_sessions < 1) return "max_sessions must be at least 1";
  return "";
}

namespace {

// The HTTP sessions: bounded in number (the least recently used goes first) and expiring when idle;
// a request holds its session by shared_ptr, so a DELETE or an eviction never frees one in use.
class SessionTable {
 public:
  using Clock = std::chrono::steady_clock;
  SessionTable(std::size_t max_sessions, double idle_s)
      : max_(max_sessions), idle_(std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(idle_s))) {}

  // A new session (for initialize), making room first.
  std::pair<std::string, std::shared_ptr<McpSession>> open(const ToolEndpoint& endpoint) {
    std::lock_guard<std::mutex> l(mu_);
    const auto now = Clock::now();
    for (auto it = sessions_.begin(); it != sessions_.end();) it = now - it->second.last_used > idle_ ? sessions_.erase(it) : std::next(it);
    while (sessions_.size() >= max_) {
      auto oldest = sessions_.begin();
      for (auto it = sessions_.begin(); it != sessions_.end(); ++it)
        if (it->second.last_used < oldest->second.last_used) oldest = it;
      sessions_.erase(oldest);
    }
    const std::string sid = new_session_id();
    auto session = std::make_shared<McpSession>(endpoint);
    sessions_[sid] = Entry{session, now};
    return {sid, session};
  }
  // The session, touched; null when unknown or expired (an expired one is dropped).
  std::shared_ptr<McpSession> find(const std::string& sid) {
    std::lock_guard<std::mutex> l(mu_);
    const auto now = Clock::now();
    auto it = sessions_.find(sid);
    if (it == sessions_.end()) return nullptr;
    if (now - it->second.last_used > idle_) return sessions_.erase(it), nullptr;
    it->second.last_used = now;
    return it->second.session;
  }
  bool erase(const std::string& sid) {
    std::lock_guard<std::mutex> l(mu_);
    return sessions_.erase(sid) > 0;
  }

 private:
  struct Entry {
    std::shared_ptr<McpSession> session;
    Clock::time_point last_used;
  };
  const std::size_t max_;
  const Clock::duration idle_;
  std::mutex mu_;
  std::map<std::string, Entry> sessions_;
};

void refuse(httplib::Response& res, int status, const std::string& message) {
  res.status = status;
  res.set_content(rpc_error(nullptr, -32600, message).dump(), "application/json");
}

// The /mcp endpoint: the checks every method shares, and POST (JSON-RPC in a session).
class HttpFront {
 public:
  HttpFront(ToolEndpoint endpoint, const HttpOptions& o)
      : endpoint_(std::move(endpoint)),
        o_(o),
        sessions_(static_cast<std::size_t>(o.max_sessions), o.session_idle_s),
        // Commanding needs a token even on loopback (any local process can reach the port): without
        // --token, tools/call takes one drawn here and printed once; initialize, tools/list, ping and
        // DELETE stay open there (they read, and the official conformance suite sends no token).
        call_token_(o.bearer_token.empty() ? new_session_id() + new_session_id() : o.bearer_token) {}

  const std::string& call_token() const { return call_token_; }
  SessionTable& sessions() { return sessions_; }

  // Origin (DNS rebinding) and the bearer token.
  bool admitted(const httplib::Request& req, httplib::Response& res) const {
    if (req.has_header("Origin")) {
      const std::string origin = req.get_header_value("Origin");
      bool ok = own_origin(origin, o_);
      for (const auto& a : o_.allowed_origins) ok = ok || origin == a;
      if (!ok) return refuse(res, 403, "origin '" + origin + "' is not allowed"), false;
    }
    if (!o_.bearer_token.empty() && !tokens_equal(req.get_header_value("Authorization"), "Bearer " + o_.bearer_token)) {
      res.set_header("WWW-Authenticate", "Bearer");
      return refuse(res, 401, "missing or wrong bearer token"), false;
    }
    return true;
  }

  void post(const httplib::Request& req, httplib::Response& res) {
    if (!admitted(req, res)) return;
    json parse_error;
    auto parsed = parse_message(req.body, &parse_error);
    if (!parsed) {
      res.status = 400;
      res.set_content(parse_error.dump(), "application/json");
      return;
    }
    json msg = std::move(*parsed);
    const bool commands = msg.is_object() && msg.contains("method") && msg["method"] == "tools/call";
    if (commands && !tokens_equal(req.get_header_value("Authorization"), "Bearer " + call_token_)) {
      res.set_header("WWW-Authenticate", "Bearer");
      return refuse(res, 401, "tools/call needs the bearer token (--token, SPACEMIND_MCP_TOKEN, or the one printed at start)");
    }
    const bool is_init = msg.is_object() && msg.value("method", "") == "initialize";
    std::shared_ptr<McpSession> session;
    std::string sid;
    if (is_init) {
      std::tie(sid, session) = sessions_.open(endpoint_);
    } else {
      sid = req.get_header_value("Mcp-Session-Id");
      if (sid.empty()) return refuse(res, 400, "missing Mcp-Session-Id header (initialize first)");
      session = sessions_.find(sid);
      if (!session) return refuse(res, 404, "unknown or expired session");
      if (req.has_header("MCP-Protocol-Version")) {
        const std::string v = req.get_header_value("MCP-Protocol-Version");
        bool known = false;
        for (const char* s : kSupportedProtocolVersions) known = known || v == s;
        if (!known) return refuse(res, 400, "unsupported MCP-Protocol-Version " + v);
      }
    }
    std::optional<json> reply;
    try {
      reply = session->handle(msg);
    } catch (const std::exception& e) { reply = rpc_error(nullptr, -32603, std::string("internal error: ") + e.what()); }
    res.set_header("Mcp-Session-Id", sid);
    if (!reply) {
      res.status = 202;  // notification or response accepted
      return;
    }
    res.set_content(reply->dump(), "application/json");
  }

 private:
  ToolEndpoint endpoint_;
  const HttpOptions& o_;
  SessionTable sessions_;
  const std::string call_token_;
};

}  // namespace

int serve_http(ToolEndpoint endpoint, const HttpOptions& o, const std::function<bool()>& stop) {
  if (const std::string why = check_http_options(o); !why.empty()) {
    std::fprintf(stderr, "MCP HTTP refused: %s\n", why.c_str());
    return 64;
  }
  httplib::Server server;
  server.set_payload_max_length(16u << 20);  // a tools/call body is small; a MiB image never comes this way
  server.set_read_timeout(30, 0);
  HttpFront front(std::move(endpoint), o);
  server.Post("/mcp", [&](const httplib::Request& req, httplib::Response& res) { front.post(req, res); });
  server.Get("/mcp", [&](const httplib::Request& req, httplib::Response& res) {
    if (!front.admitted(req, res)) return;
    res.status = 405;  // no server-initiated stream: this server sends no requests or notifications
    res.set_header("Allow", "POST, DELETE");
  });
  server.Delete("/mcp", [&](const httplib::Request& req, httplib::Response& res) {
    if (!front.admitted(req, res)) return;
    res.status = front.sessions().erase(req.get_header_value("Mcp-Session-Id")) ? 204 : 404;
  });
  if (!server.bind_to_port(o.bind.c_str(), o.port)) {
    std::fprintf(stderr, "cannot listen on %s:%d\n", o.bind.c_str(), o.port);
    return 1;
  }
  std::fprintf(stderr, "MCP Streamable HTTP on http://%s:%d/mcp\n", o.bind.c_str(), o.port);
  if (o.bearer_token.empty())
    std::fprintf(stderr, "MCP tools/call token: %s (header Authorization: Bearer <token>)\n", front.call_token().c_str());
  std::thread watcher([&] {
    while (!stop()) std::this_thread::sleep_for(std::chrono::milliseconds(100));  // polls the stop flag set by a signal
    server.stop();
  });
  server.listen_after_bind();
  watcher.join();
  return 0;
}

}  // namespace sm::tools
