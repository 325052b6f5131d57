add_library(sm_deployment STATIC src/deployment.cpp src/launcher.cpp)
target_include_directories(sm_deployment PUBLIC src)
target_link_libraries(sm_deployment PUBLIC sm_core PkgConfig::TINYXML2)
target_compile_definitions(sm_deployment PRIVATE SM_PROFILES_DIR="${CMAKE_CURRENT_SOURCE_DIR}/profiles")

# The one command-line entry point: launch, validate, components, command, container.
add_executable(spacemind src/main.cpp src/prompt_cmd.cpp src/run_cmd.cpp)
target_compile_definitions(spacemind PRIVATE SM_SKILLS_DIR="${CMAKE_SOURCE_DIR}/skills" SM_PROFILES_DIR="${CMAKE_CURRENT_SOURCE_DIR}/profiles" SM_DEPLOYMENT_DIR="${CMAKE_CURRENT_SOURCE_DIR}"
  SM_CONFIG_DIR="${CMAKE_SOURCE_DIR}/config" SM_SIM_DATA_DIR="${CMAKE_SOURCE_DIR}/backends/sim/data")
target_link_libraries(spacemind PRIVATE sm_deployment sm_mcp sm_agent_logic sm_codec "$<LINK_LIBRARY:WHOLE_ARCHIVE,${SM_COMPONENT_LIBS}>")
set_target_properties(spacemind PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
