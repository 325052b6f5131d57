#include "spacemind/tool_backend.hpp"

#include "spacemind/core/topics.hpp"
#include "spacemind/tools/tool_service.hpp"

namespace sm::tools {

PortSpec ToolBackend::tool_port() {
  return PortSpec::serves<::sm::ToolRequest, ::sm::ToolReply>(
      std::string(topics::kToolService) + "/{name}",
      "MCP tools/list and tools/call for this component's tools (tools.Tools forwards to it)");
}

void ToolBackend::serve_tools() {
  server_ = serve<::sm::ToolRequest, ::sm::ToolReply>(
      topics::tool_backend_service(name()), [this](const ::sm::ToolRequest& req, std::function<void(::sm::ToolReply)> reply) {
        post([this, req, reply = std::move(reply)] {
          auto send = [this, reply](const json& body, bool is_error) {
            ::sm::ToolReply r;
            r.responder(name());
            r.is_error(is_error);
            r.mcp_json(body.dump());
            reply(r);
          };
          json request = json::parse(req.mcp_json(), nullptr, false);
          if (request.is_discarded()) return send({{"error", {{"code", -32700}, {"message", "mcp_json is not valid JSON"}}}}, true);
          count("tool_requests");
          if (request.value("method", "") == "tools/call" && request.contains("params") && request["params"].is_object()) {
            const auto& p = request["params"];
            const std::string tool = p.value("name", "");
            const ToolSpec* spec = registry_.find(tool);
            if (spec) {
              json args;
              std::string err = validate_arguments(spec->input_schema, p.value("arguments", json::object()), &args);
              if (!err.empty()) return send(ToolResult::error(tool + ": " + err).to_mcp(), false);
              if (call_async(tool, args, [send](ToolResult r) { send(r.to_mcp(), false); })) return;
            }
          }
          bool protocol_error = false;
          json result = handle_mcp_request(registry_, request, &protocol_error);
          send(result, protocol_error);
        });
      });
}

}  // namespace sm::tools
