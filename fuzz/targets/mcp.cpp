// MCP JSON-RPC request handling (libs/tools McpSession, no sockets): each input line is one message
// of one session, as a host sends them over stdio, answered by a real tool registry
// (handle_mcp_request) with tools whose arguments are checked against their JSON Schemas.
#include <cstddef>
#include <cstdint>
#include <string>

#include "spacemind/tools/builtin_tools.hpp"
#include "spacemind/tools/mcp_server.hpp"
#include "spacemind/tools/tool_registry.hpp"
#include "spacemind/tools/tool_service.hpp"

using nlohmann::json;

namespace {

const sm::tools::ToolRegistry& registry() {
  static const sm::tools::ToolRegistry r = [] {
    sm::tools::ToolRegistry reg;
    sm::tools::add_terminate_navigation(reg);
    sm::tools::ToolSpec move;
    move.name = "set_position";
    move.description = "Moves the servicer by dx, dy, dz metres in the camera frame.";
    move.input_schema = json::parse(R"({"type": "object", "additionalProperties": false, "required": ["dx", "dy", "dz"],
      "properties": {"dx": {"type": "number", "minimum": -10, "maximum": 10},
                     "dy": {"type": "number", "minimum": -10, "maximum": 10},
                     "dz": {"type": "number", "minimum": -10, "maximum": 10}}})");
    move.output_schema = json::parse(R"({"type": "object", "properties": {"moved": {"type": "number"}}})");
    move.handler = [](const json& a) { return sm::tools::ToolResult::text("moved", {{"moved", a.value("dx", 0.0)}}); };
    reg.add(std::move(move));
    sm::tools::ToolSpec zoom;
    zoom.name = "image_zoom";
    zoom.description = "Zooms the latest frame.";
    zoom.input_schema =
        json::parse(R"({"type": "object", "properties": {"scale": {"type": "number", "minimum": 1, "maximum": 8, "default": 2},
      "mode": {"type": "string", "enum": ["center", "target"], "maxLength": 16}}})");
    zoom.handler = [](const json&) { return sm::tools::ToolResult::text("zoomed").add_image("iVBORw0KGgo=", "image/png"); };
    reg.add(std::move(zoom));
    return reg;
  }();
  return r;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  sm::tools::McpSession session(
      [](const json& request, bool* protocol_error) { return sm::tools::handle_mcp_request(registry(), request, protocol_error); });
  std::size_t start = 0;
  while (start <= text.size()) {
    std::size_t end = text.find('\n', start);
    if (end == std::string::npos) end = text.size();
    const auto reply = session.handle_text(text.substr(start, end - start));
    if (reply) (void)reply->dump();  // what goes back on the wire must serialise
    start = end + 1;
  }
  // The whole input as one HTTP body (a batch or one message).
  sm::tools::McpSession body_session(
      [](const json& request, bool* protocol_error) { return sm::tools::handle_mcp_request(registry(), request, protocol_error); });
  if (const auto reply = body_session.handle_text(text)) (void)reply->dump();
  return 0;
}
