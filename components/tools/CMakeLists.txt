pkg_check_modules(LUA REQUIRED IMPORTED_TARGET lua5.4)
# Plain classes of the tools layer (no DDS): the execute_code sandbox.
add_library(sm_tools_core STATIC src/lua_sandbox.cpp)
target_include_directories(sm_tools_core PUBLIC src)
target_link_libraries(sm_tools_core PRIVATE PkgConfig::LUA)
