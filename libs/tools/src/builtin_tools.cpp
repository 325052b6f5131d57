#include "spacemind/tools/builtin_tools.hpp"

namespace sm::tools {

void add_terminate_navigation(ToolRegistry& registry) {
  registry.add(ToolSpec{"terminate_navigation",
                        "End the episode",
                        "End the episode once the task is done (or cannot be done). Call it only after the last motion has "
                        "been observed: for a hold, when the target is centred and the LiDAR range is inside the requested "
                        "band. Give the reason in one sentence; for an inspection, put the report in the reason.",
                        {{"type", "object"},
                         {"properties",
                          {{"reason",
                            {{"type", "string"},
                             {"default", "Task completed"},
                             {"maxLength", 8000},
                             {"description", "why the episode ends (the inspection report, if any)"}}}}},
                         {"additionalProperties", false}},
                        {{"type", "object"},
                         {"properties", {{"terminated", {{"type", "boolean"}}}, {"reason", {{"type", "string"}}}}},
                         {"required", {"terminated", "reason"}}},
                        [](const json& args) {
                          const std::string reason = args.at("reason").get<std::string>();
                          return ToolResult::text("Navigation terminated. Reason: " + reason, {{"terminated", true}, {"reason", reason}});
                        }});
}

void add_execute_code(ToolRegistry& registry, SandboxLimits limits) {
  registry.add(ToolSpec{"execute_code",
                        "Run a small Lua calculation",
                        "Run a short Lua 5.4 script for geometry, unit conversions, interpolation or thresholds; the value of "
                        "the last line is returned, and print() output is captured. Sandboxed: no files, processes or network "
                        "(io, os, require do not exist); limited instructions, memory and time (2 s). Example: "
                        "local r = 9.8; local fov = math.rad(50); return 2 * r * math.tan(fov / 2)  -- metres visible across "
                        "the image at 9.8 m. It computes; it never moves the spacecraft: turn the result into set_position or "
                        "set_attitude in a later step.",
                        {{"type", "object"},
                         {"properties",
                          {{"code", {{"type", "string"}, {"minLength", 1}, {"maxLength", 20000}, {"description", "Lua 5.4 source"}}},
                           {"runtime", {{"type", "string"}, {"enum", {"lua"}}, {"default", "lua"}, {"description", "only \"lua\""}}}}},
                         {"required", {"code"}},
                         {"additionalProperties", false}},
                        {{"type", "object"},
                         {"properties",
                          {{"ok", {{"type", "boolean"}}},
                           {"stdout", {{"type", "string"}}},
                           {"value", {{"type", "string"}}},
                           {"error", {{"type", "string"}}},
                           {"wall_ms", {{"type", "number"}}}}},
                         {"required", {"ok", "stdout", "value", "error", "wall_ms"}}},
                        [limits](const json& args) {
                          SandboxResult r = run_lua_isolated(args.at("code").get<std::string>(), limits);
                          std::string text = "runtime=lua\nexit_code=" + std::string(r.ok ? "0" : "1") + "\nstdout:\n" +
                                             (r.output.empty() ? "(empty)" : r.output);
                          if (!r.value.empty()) text += "\nvalue:\n" + r.value;
                          if (!r.ok) text += "\nerror:\n" + r.error;
                          ToolResult res = ToolResult::text(
                              text, {{"ok", r.ok}, {"stdout", r.output}, {"value", r.value}, {"error", r.error}, {"wall_ms", r.wall_ms}});
                          res.is_error = !r.ok;
                          return res;
                        }});
}

}  // namespace sm::tools
