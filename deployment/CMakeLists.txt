add_library(sm_deployment STATIC src/deployment.cpp src/launcher.cpp src/launch_status.cpp)
target_include_directories(sm_deployment PUBLIC src)
target_link_libraries(sm_deployment PUBLIC sm_core sm_cli PkgConfig::TINYXML2 PRIVATE sm_paths)

# The one command-line entry point: launch, validate, components, command, container, mcp, prompt, run.
add_executable(spacemind src/main.cpp src/prompt_cmd.cpp src/run_cmd.cpp src/campaign_cmd.cpp src/child_process.cpp src/warm_session.cpp src/skills_cmd.cpp src/operator_cmd.cpp)
target_link_libraries(spacemind PRIVATE sm_deployment sm_cli sm_mcp_server sm_agent_logic sm_skill_router sm_paths sm_codec sm_ground_follow sm_campaign sm_domain sm_evolution sm_record PkgConfig::HTTPLIB
  "$<LINK_LIBRARY:WHOLE_ARCHIVE,${SM_COMPONENT_LIBS}>")
set_target_properties(spacemind PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
