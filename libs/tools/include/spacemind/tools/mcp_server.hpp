// MCP server for external hosts: the same tools the agent uses, over stdio (newline-delimited
// JSON-RPC, logs on stderr) or Streamable HTTP (one endpoint, session ids, 127.0.0.1 by default,
// bearer token compared in constant time and required off loopback, Origin check, sessions bounded
// and expiring). Protocol versions 2025-11-25, 2025-06-18 and 2025-03-26.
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

// The deepest nesting of arrays and objects a message may have (MCP messages have a handful of
// levels; deeper ones are refused before parsing: the json value recurses per level).
inline constexpr int kMaxMessageDepth = 64;
// A message's text parsed, or nullopt and *error the JSON-RPC error response (-32700 not JSON,
// -32600 nested deeper than kMaxMessageDepth).
std::optional<json> parse_message(const std::string& text, json* error);

class McpSession {
 public:
  explicit McpSession(ToolEndpoint endpoint) : endpoint_(std::move(endpoint)) {}
  // One JSON-RPC message in, the response out (nullopt for notifications and responses).
  std::optional<json> handle(const json& message);
  // For a raw text line or body: parse errors become a -32700 response, nesting deeper than
  // kMaxMessageDepth a -32600 one.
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
  std::string bearer_token;                  // every request needs it; empty (loopback binds only): reads are
                                             // open and tools/call needs a token drawn at start and printed
  std::vector<std::string> allowed_origins;  // besides our own (http://127.0.0.1|localhost|[::1]|<bind>:<port>)
  int max_sessions = 64;                     // at the bound, initialize drops the least recently used
  double session_idle_s = 1800;              // a session unused this long is gone (404: initialize again)
};
// "" when the options may be served, else why not (a non-loopback bind without a token, ...).
std::string check_http_options(const HttpOptions& options);
bool is_loopback_address(const std::string& host);
// Constant-time in the position of the first difference.
bool tokens_equal(const std::string& given, const std::string& expected);
// Serves POST/GET/DELETE on /mcp until stop is set. Returns the exit code.
int serve_http(ToolEndpoint endpoint, const HttpOptions& options, const std::function<bool()>& stop);

}  // namespace sm::tools
