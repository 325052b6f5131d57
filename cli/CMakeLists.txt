# The spacemind program (the programs layer: it may use everything below it).
#   src/main.cpp          the subcommand table: options declared once, typed; usage and help made from it
#   src/launch/           the deployment loader (XML -> Deployment, every error with file:line) and the
#                         launcher (services, processes, supervision, the status file); a library,
#                         because the tests and the fuzzers load deployments too
#   src/security/         DDS Security: roles and their permissions from the components' ports, the
#                         governance, `spacemind pki` (in the library: the launcher and tests use it)
#   src/commands/         one file per subcommand: run (one episode), prompt, skills, operator, mcp, and
#                         the deployment's own (launch, validate, container, components, command);
#                         the warm session that campaigns run episodes in
#   src/campaign/         `spacemind campaign`, by job (campaign_run.hpp lists the files)
add_library(sm_deployment STATIC src/launch/deployment.cpp src/launch/deployment_check.cpp src/launch/deployment_hosts.cpp src/launch/deployment_vars.cpp src/launch/launcher.cpp src/launch/launch_hosts.cpp src/launch/launch_start.cpp src/launch/launch_watch.cpp src/security/dds_security.cpp src/security/pki_cmd.cpp
  src/launch/launch_status.cpp src/launch/child_process.cpp)
target_include_directories(sm_deployment PUBLIC src/launch src/security)
target_link_libraries(sm_deployment PUBLIC sm_core sm_cli PkgConfig::TINYXML2 PRIVATE sm_paths sm_redis sm_pki nlohmann_json::nlohmann_json)

add_executable(spacemind src/main.cpp
  src/commands/deployment_cmds.cpp src/commands/mcp_cmd.cpp src/commands/prompt_cmd.cpp src/commands/run_cmd.cpp
  src/commands/skills_cmd.cpp src/commands/operator_cmd.cpp src/commands/warm_session.cpp src/commands/console_link.cpp
  src/campaign/campaign_cmd.cpp src/campaign/common.cpp src/campaign/worker.cpp src/campaign/local_executor.cpp
  src/campaign/slurm_executor.cpp src/campaign/task_files.cpp src/campaign/progress.cpp src/campaign/report_cmd.cpp)
target_include_directories(spacemind PRIVATE src src/commands src/campaign)
target_link_libraries(spacemind PRIVATE sm_deployment sm_cli sm_mcp_server sm_agent_logic sm_skill_router sm_paths sm_codec sm_ground_follow
  sm_campaign sm_domain sm_evolution sm_record sm_skills PkgConfig::HTTPLIB)
sm_link_components(spacemind)
set_target_properties(spacemind PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
