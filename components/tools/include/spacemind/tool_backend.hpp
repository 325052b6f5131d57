// A component that owns tools: its ToolRegistry is served on tool_backend_service(<name>) as MCP
// tools/list and tools/call over the bus. Handlers run on the component's executor thread; a tool
// whose result must wait for the world (a motion waiting for a newer observation) overrides
// call_async() and replies later.
#pragma once

#include <memory>

#include "spacemind/core/component.hpp"
#include "spacemind/tools/tool_registry.hpp"

namespace sm::tools {

class ToolBackend : public Component {
 public:
  using Reply = std::function<void(ToolResult)>;
  // The port every tool backend declares in its ComponentInfo.
  static PortSpec tool_port();

 protected:
  ToolBackend(Context ctx, const ComponentInfo& info) : Component(std::move(ctx), info) {}
  ToolRegistry& tools() { return registry_; }
  // Starts answering requests; call at the end of on_configure() once the tools are added.
  void serve_tools();
  // Return true when the call was taken over (reply() will be called later, exactly once).
  virtual bool call_async(const std::string& /*name*/, const json& /*arguments*/, Reply /*reply*/) { return false; }

 private:
  ToolRegistry registry_;
  std::unique_ptr<bus::Server<::sm::ToolRequest, ::sm::ToolReply>> server_;
};

}  // namespace sm::tools
