# tools.Tools, the one tool endpoint (profile filtering, routing to the tool backends), and
# ToolBackend, the base of every component that serves tools (perception, control, knowledge).
add_library(sm_tool_backend STATIC src/tool_backend.cpp)
target_include_directories(sm_tool_backend PUBLIC include)
target_link_libraries(sm_tool_backend PUBLIC sm_core sm_tools)
sm_component(NAME tools
  COMPONENT src/tools_component.cpp
  TARGET sm_tools_component
  LINKS PUBLIC sm_core sm_tools)
