pkg_check_modules(LUA REQUIRED IMPORTED_TARGET lua5.4)
# Plain classes of the tools layer (no DDS): registry, schema checks, profiles, the execute_code sandbox.
add_library(sm_tools_core STATIC src/lua_sandbox.cpp src/tool_registry.cpp src/builtin_tools.cpp src/tool_service.cpp)
target_include_directories(sm_tools_core PUBLIC src)
target_link_libraries(sm_tools_core PUBLIC nlohmann_json::nlohmann_json PRIVATE PkgConfig::LUA)
target_compile_definitions(sm_tools_core PRIVATE SM_CONFIG_DIR="${CMAKE_SOURCE_DIR}/config")

# The bus side: components that serve tools (needs sm_core).
add_library(sm_tool_backend STATIC src/tool_backend.cpp)
target_link_libraries(sm_tool_backend PUBLIC sm_core sm_tools_core)
add_library(sm_tools_component STATIC src/tools_component.cpp)
target_link_libraries(sm_tools_component PUBLIC sm_core sm_tools_core)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
add_library(sm_mcp STATIC src/mcp_server.cpp)
target_include_directories(sm_mcp PUBLIC src)
target_link_libraries(sm_mcp PUBLIC nlohmann_json::nlohmann_json PRIVATE PkgConfig::HTTPLIB Threads::Threads)
