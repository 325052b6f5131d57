// MCP server for external hosts: the same tools the agent uses, over stdio (newline-delimited
// JSON-RPC, logs on stderr) or Streamable HTTP (one endpoint, session ids, 127.0.0.1 by default,
// optional bearer token, Origin check). Protocol versions 2025-11-25, 2025-06-18 and 2025-03-26.
#pragma once

#include <functional>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

namespace sm::tools {

using nlohmann::json;

// Forwards an MCP request body ({"method", "params"}) to the tools endpoint; returns the result, or
// sets *protocol_error and returns {"error": {"code", "message"}}.
using ToolEndpoint = std::function<json(const json& request, bool* protocol_error)>;

inline const char* const kSupportedProtocolVersions[] = {"2025-11-25", "2025-06-18", "2025-03-26"};

class McpSession {
 public:
  explicit McpSession(ToolEndpoint endpoint) : endpoint_(std::move(endpoint)) {}
  // One JSON-RPC message in, the response out (nullopt for notifications and responses).
  std::optional<json> handle(const json& message);
  // For a raw text line or body: parse errors become a -32700 response.
  std::optional<json> handle_text(const std::string& text);
  const std::string& protocol_version() const { return protocol_version_; }
  bool initialized() const { return !protocol_version_.empty(); }

 private:
  ToolEndpoint endpoint_;
  std::string protocol_version_;
};

// Reads stdin until EOF, answers on stdout. Returns the process exit code.
int serve_stdio(ToolEndpoint endpoint);

struct HttpOptions {
  std::string bind = "127.0.0.1";
  int port = 8050;
  std::string bearer_token;                 // empty: no authentication
  std::vector<std::string> allowed_origins; // besides localhost / 127.0.0.1 origins
};
// Serves POST/GET/DELETE on /mcp until stop is set. Returns the exit code.
int serve_http(ToolEndpoint endpoint, const HttpOptions& options, const std::function<bool()>& stop);

}  // namespace sm::tools
