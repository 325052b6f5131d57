#include "spacemind/tools/mcp_server.hpp"

#include <httplib.h>

#include <cstdio>
#include <iostream>
#include <map>
#include <mutex>
#include <random>

namespace sm::tools {

namespace {
json rpc_error(const json& id, int code, const std::string& message) {
  return {{"jsonrpc", "2.0"}, {"id", id}, {"error", {{"code", code}, {"message", message}}}};
}
json rpc_result(const json& id, json result) { return {{"jsonrpc", "2.0"}, {"id", id}, {"result", std::move(result)}}; }
}  // namespace

std::optional<json> McpSession::handle_text(const std::string& text) {
  json msg = json::parse(text, nullptr, false);
  if (msg.is_discarded()) return rpc_error(nullptr, -32700, "parse error: not valid JSON");
  return handle(msg);
}

std::optional<json> McpSession::handle(const json& msg) {
  if (msg.is_array()) return rpc_error(nullptr, -32600, "batch requests are not supported");
  if (!msg.is_object() || msg.value("jsonrpc", "") != "2.0") return rpc_error(msg.is_object() && msg.contains("id") ? msg["id"] : json(), -32600, "not a JSON-RPC 2.0 message");
  if (!msg.contains("method")) return std::nullopt;  // a response to us: we send no requests
  if (!msg["method"].is_string()) return rpc_error(msg.value("id", json()), -32600, "method must be a string");
  const std::string method = msg["method"].get<std::string>();
  const bool notification = !msg.contains("id");
  const json id = notification ? json() : msg["id"];
  const json params = msg.value("params", json::object());
  if (notification) return std::nullopt;  // notifications/initialized, cancelled, ...
  if (method == "initialize") {
    const std::string asked = params.value("protocolVersion", "");
    protocol_version_ = kSupportedProtocolVersions[0];
    for (const char* v : kSupportedProtocolVersions)
      if (asked == v) protocol_version_ = v;
    return rpc_result(id, {{"protocolVersion", protocol_version_},
                           {"capabilities", {{"tools", {{"listChanged", false}}}}},
                           {"serverInfo", {{"name", "spacemind-tools"}, {"title", "SpaceMind tools"}, {"version", "0.1.0"}}},
                           {"instructions", "Tools of a SpaceMind servicing spacecraft: perception, motion in the body "
                                            "frame (metres, degrees), exposure, knowledge and a sandboxed calculator."}});
  }
  if (method == "ping") return rpc_result(id, json::object());
  if (method == "tools/list" || method == "tools/call") {
    if (method == "tools/call" && (!params.is_object() || !params.contains("name") || !params["name"].is_string()))
      return rpc_error(id, -32602, "tools/call needs params.name (a string)");
    if (method == "tools/call" && params.contains("arguments") && !params["arguments"].is_object())
      return rpc_error(id, -32602, "tools/call params.arguments must be an object");
    bool protocol_error = false;
    json out = endpoint_({{"method", method}, {"params", params}}, &protocol_error);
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
    auto reply = session.handle_text(line);
    if (!reply) continue;
    const std::string out = reply->dump() + "\n";
    std::fwrite(out.data(), 1, out.size(), stdout);
    std::fflush(stdout);
  }
  return 0;
}

namespace {
bool local_origin(const std::string& origin) {
  for (const char* p : {"http://localhost", "https://localhost", "http://127.0.0.1", "https://127.0.0.1", "http://[::1]", "https://[::1]"}) {
    const std::string prefix = p;
    if (origin == prefix || origin.rfind(prefix + ":", 0) == 0 || origin.rfind(prefix + "/", 0) == 0) return true;
  }
  return false;
}
std::string new_session_id() {
  static std::mt19937_64 rng{std::random_device{}()};
  char buf[33];
  std::snprintf(buf, sizeof buf, "%016llx%016llx", static_cast<unsigned long long>(rng()), static_cast<unsigned long long>(rng()));
  return buf;
}
}  // namespace

int serve_http(ToolEndpoint endpoint, const HttpOptions& o, const std::function<bool()>& stop) {
  httplib::Server server;
  std::mutex mu;
  std::map<std::string, std::unique_ptr<McpSession>> sessions;
  auto refuse = [](httplib::Response& res, int status, const std::string& message) {
    res.status = status;
    res.set_content(rpc_error(nullptr, -32600, message).dump(), "application/json");
  };
  // Checks shared by every method: Origin (DNS rebinding), bearer token.
  auto admitted = [&](const httplib::Request& req, httplib::Response& res) {
    if (req.has_header("Origin")) {
      const std::string origin = req.get_header_value("Origin");
      bool ok = local_origin(origin);
      for (const auto& a : o.allowed_origins) ok = ok || origin == a;
      if (!ok) return refuse(res, 403, "origin '" + origin + "' is not allowed"), false;
    }
    if (!o.bearer_token.empty() && req.get_header_value("Authorization") != "Bearer " + o.bearer_token) {
      res.set_header("WWW-Authenticate", "Bearer");
      return refuse(res, 401, "missing or wrong bearer token"), false;
    }
    return true;
  };
  server.Post("/mcp", [&](const httplib::Request& req, httplib::Response& res) {
    if (!admitted(req, res)) return;
    json msg = json::parse(req.body, nullptr, false);
    if (msg.is_discarded()) {
      res.status = 400;
      res.set_content(rpc_error(nullptr, -32700, "parse error: not valid JSON").dump(), "application/json");
      return;
    }
    const bool is_init = msg.is_object() && msg.value("method", "") == "initialize";
    McpSession* session = nullptr;
    std::string sid;
    {
      std::lock_guard<std::mutex> l(mu);
      if (is_init) {
        sid = new_session_id();
        session = sessions.emplace(sid, std::make_unique<McpSession>(endpoint)).first->second.get();
      } else {
        sid = req.get_header_value("Mcp-Session-Id");
        auto it = sessions.find(sid);
        if (sid.empty()) return refuse(res, 400, "missing Mcp-Session-Id header (initialize first)");
        if (it == sessions.end()) return refuse(res, 404, "unknown or expired session");
        session = it->second.get();
      }
    }
    if (!is_init && req.has_header("MCP-Protocol-Version")) {
      const std::string v = req.get_header_value("MCP-Protocol-Version");
      bool known = false;
      for (const char* s : kSupportedProtocolVersions) known = known || v == s;
      if (!known) return refuse(res, 400, "unsupported MCP-Protocol-Version " + v);
    }
    auto reply = session->handle(msg);
    res.set_header("Mcp-Session-Id", sid);
    if (!reply) {
      res.status = 202;  // notification or response accepted
      return;
    }
    res.set_content(reply->dump(), "application/json");
  });
  server.Get("/mcp", [&](const httplib::Request& req, httplib::Response& res) {
    if (!admitted(req, res)) return;
    res.status = 405;  // no server-initiated stream: this server sends no requests or notifications
    res.set_header("Allow", "POST, DELETE");
  });
  server.Delete("/mcp", [&](const httplib::Request& req, httplib::Response& res) {
    if (!admitted(req, res)) return;
    std::lock_guard<std::mutex> l(mu);
    res.status = sessions.erase(req.get_header_value("Mcp-Session-Id")) ? 204 : 404;
  });
  if (!server.bind_to_port(o.bind.c_str(), o.port)) {
    std::fprintf(stderr, "cannot listen on %s:%d\n", o.bind.c_str(), o.port);
    return 1;
  }
  std::fprintf(stderr, "MCP Streamable HTTP on http://%s:%d/mcp\n", o.bind.c_str(), o.port);
  std::thread watcher([&] {
    while (!stop()) std::this_thread::sleep_for(std::chrono::milliseconds(100));  // polls the stop flag set by a signal
    server.stop();
  });
  server.listen_after_bind();
  watcher.join();
  return 0;
}

}  // namespace sm::tools
