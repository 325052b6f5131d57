// Tools that need no sensor or actuator: terminate_navigation and the sandboxed execute_code.
#pragma once

#include "spacemind/tools/lua_sandbox.hpp"
#include "spacemind/tools/tool_registry.hpp"

namespace sm::tools {

void add_terminate_navigation(ToolRegistry& registry);
void add_execute_code(ToolRegistry& registry, SandboxLimits limits = {});

}  // namespace sm::tools
