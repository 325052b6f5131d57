#include "spacemind/tools/tool_service.hpp"

namespace sm::tools {

json handle_mcp_request(const ToolRegistry& registry, const json& request, bool* protocol_error) {
  *protocol_error = false;
  auto fail = [&](int code, const std::string& message) {
    *protocol_error = true;
    return json{{"error", {{"code", code}, {"message", message}}}};
  };
  if (!request.is_object() || !request.contains("method") || !request["method"].is_string())
    return fail(-32600, "request needs a string \"method\"");
  const std::string method = request["method"].get<std::string>();
  if (method == "tools/list") {
    json tools = json::array();
    for (const auto& n : registry.names()) tools.push_back(registry.find(n)->to_mcp());
    return json{{"tools", tools}};
  }
  if (method == "tools/call") {
    const json params = request.value("params", json::object());
    if (!params.is_object() || !params.contains("name") || !params["name"].is_string()) return fail(-32602, "tools/call needs params.name");
    const std::string name = params["name"].get<std::string>();
    if (!registry.find(name)) return fail(-32602, "unknown tool '" + name + "'");
    return registry.call(name, params.value("arguments", json::object())).to_mcp();
  }
  return fail(-32601, "method '" + method + "' not found");
}

}  // namespace sm::tools
