// Serves a ToolRegistry over the bus: MCP JSON in sm::ToolRequest, MCP results in sm::ToolReply.
//   request mcp_json: {"method": "tools/list"} or {"method": "tools/call", "params": {"name", "arguments"}}
//   reply mcp_json:   the MCP result object ({"tools": [...]} or a CallToolResult); is_error for
//                     protocol errors, with {"error": {"code", "message"}} (JSON-RPC codes).
#pragma once

#include "spacemind/tools/tool_registry.hpp"

namespace sm::tools {

// Answers one MCP request against the registry (pure; the bus glue calls it).
json handle_mcp_request(const ToolRegistry& registry, const json& request, bool* protocol_error);

}  // namespace sm::tools
