// `spacemind mcp`: the deployment's tools over MCP for an external host (stdio, or Streamable HTTP).
#include <csignal>
#include <cstdlib>

#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "spacemind/core/bus.hpp"
#include "spacemind/core/topics.hpp"
#include "spacemind/exit_codes.hpp"
#include "spacemind/tools/mcp_server.hpp"

namespace sm::cli {

namespace {
// An MCP server for external hosts, in front of the deployment's tools endpoint (tools.Tools).
volatile std::sig_atomic_t g_mcp_stop = 0;
}  // namespace

int cmd_mcp(const Parsed& a, const std::string&) {
  const int domain = static_cast<int>(a.has("domain") ? a.integer("domain") : env_integer("SPACEMIND_DOMAIN_ID", 0, 232, 0));
  const double timeout_s = a.number("timeout");
  sm::tools::HttpOptions o;
  if (a.has("http")) {  // refused before anything starts
    o.port = static_cast<int>(a.integer("http"));
    o.bind = a.get("bind", "127.0.0.1");
    o.bearer_token = a.get("token", std::getenv("SPACEMIND_MCP_TOKEN") ? std::getenv("SPACEMIND_MCP_TOKEN") : "");
    o.max_sessions = static_cast<int>(a.integer("max-sessions"));
    o.session_idle_s = a.number("session-idle-s");
    if (const std::string why = sm::tools::check_http_options(o); !why.empty()) {
      std::fprintf(stderr, "spacemind mcp: %s\n", why.c_str());
      return sm::exit_code::kUsage;
    }
  }
  sm::bus::Participant p({domain, "mcp-server", ""});
  sm::bus::Client<sm::ToolRequest, sm::ToolReply> client(p, sm::topics::kToolService);
  auto endpoint = [&](const nlohmann::json& request, bool* protocol_error) -> nlohmann::json {
    *protocol_error = false;
    if (!client.wait_for_service(sm::bus::Millis(5000))) {
      *protocol_error = true;
      return {{"error", {{"code", -32603}, {"message", "no tools endpoint (tools.Tools) on domain " + std::to_string(domain)}}}};
    }
    sm::ToolRequest req;
    const auto& params = request.contains("params") ? request["params"] : nlohmann::json();
    if (params.is_object() && params.contains("name") && params["name"].is_string()) req.tool(params["name"].get<std::string>());
    req.mcp_json(request.dump());
    auto rep = client.call(req, sm::bus::Millis(static_cast<long>(timeout_s * 1000)));
    if (!rep) {
      *protocol_error = true;
      return {{"error", {{"code", -32603}, {"message", "the tools endpoint did not answer in time"}}}};
    }
    nlohmann::json body = nlohmann::json::parse(rep->mcp_json(), nullptr, false);
    *protocol_error = rep->is_error();
    return body;
  };
  if (!a.has("http")) return sm::tools::serve_stdio(endpoint);
  std::signal(SIGINT, [](int) { g_mcp_stop = 1; });
  std::signal(SIGTERM, [](int) { g_mcp_stop = 1; });
  return sm::tools::serve_http(endpoint, o, [] { return g_mcp_stop != 0; });
}

}  // namespace sm::cli
