# tools.Tools, the one tool endpoint (profile filtering, routing to the tool backends), and
# ToolBackend, the base of every component that serves tools (perception, control, knowledge).
add_library(sm_tool_backend STATIC src/tool_backend.cpp)
target_include_directories(sm_tool_backend PUBLIC include)
target_link_libraries(sm_tool_backend PUBLIC sm_core sm_tools)
add_library(sm_tools_component STATIC src/tools_component.cpp)
target_link_libraries(sm_tools_component PUBLIC sm_core sm_tools)
