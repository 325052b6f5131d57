find_package(GTest REQUIRED)
include(GoogleTest)
pkg_check_modules(HTTPLIB_T REQUIRED IMPORTED_TARGET cpp-httplib)

# Every test carries one ctest label (ctest -L unit|component|system), chosen per executable:
#   unit       plain logic in the test process: no bus, no Redis, no HTTP, no child programs;
#   component  a real bus, Redis, HTTP or child programs (sm-sim, sm-vlm-standin, spacemind prompt,
#              sm-lua-sandbox, node), but not a whole deployment;
#   system     whole deployments, episodes, campaigns, the launcher, the browser.
# scripts/sanitize.sh runs unit and component under the sanitizers.

# Unit and component tests: run in parallel.
add_executable(sm_tests test_core_units.cpp test_component_docs.cpp test_deployment.cpp test_component.cpp test_bus.cpp test_gateway.cpp test_control.cpp test_perception_component.cpp test_tools_component.cpp test_follower.cpp test_evolution_component.cpp test_lab_completion.cpp test_memory_component.cpp)
target_link_libraries(sm_tests PRIVATE sm_test_support sm_ground_follow sm_deployment sm_redis sm_redis_contract sm_codec sm_sim "$<LINK_LIBRARY:WHOLE_ARCHIVE,${SM_COMPONENT_LIBS}>"
  PkgConfig::HTTPLIB_T GTest::gtest_main)
target_include_directories(sm_tests PRIVATE support)
add_dependencies(sm_tests sm-bus-echo sm-vlm-standin sm-sim)
target_compile_definitions(sm_tests PRIVATE SM_STANDIN_EXE="$<TARGET_FILE:sm-vlm-standin>")
gtest_discover_tests(sm_tests DISCOVERY_TIMEOUT 30 PROPERTIES LABELS component TIMEOUT 120)

# System tests: whole deployments; serial, because they compare /dev/shm before and after and time health.
add_executable(sm_system_tests test_launcher.cpp)
target_link_libraries(sm_system_tests PRIVATE sm_test_support sm_core GTest::gtest_main)
add_dependencies(sm_system_tests spacemind sm-ground-listen sm-sim sm-sim-drive sm-vlm-standin)
if(SPACEMIND_BUILD_BENCH)
  add_dependencies(sm_system_tests tools_bench sim_bench)  # Programs.EveryProgramRefuses... runs them too
endif()
gtest_discover_tests(sm_system_tests DISCOVERY_TIMEOUT 30 PROPERTIES LABELS system TIMEOUT 180 RUN_SERIAL TRUE)

# Simulator world and sensors (no Redis): parallel.
find_package(PNG REQUIRED)
find_package(ZLIB REQUIRED)
add_executable(sm_sim_tests test_sim.cpp test_codec.cpp)
target_link_libraries(sm_sim_tests PRIVATE sm_sim sm_codec sm_referee_logic sm_test_support PNG::PNG ZLIB::ZLIB GTest::gtest_main)
target_compile_definitions(sm_sim_tests PRIVATE SM_TEST_OUTPUT_DIR="${CMAKE_BINARY_DIR}/test-output")
gtest_discover_tests(sm_sim_tests DISCOVERY_TIMEOUT 30 PROPERTIES LABELS unit TIMEOUT 120)
# Real meshes: the NASA FBX models of ../shared (skipped without it), the mapping rules, bad files.
add_executable(sm_sim_mesh_tests test_sim_mesh.cpp)
target_link_libraries(sm_sim_mesh_tests PRIVATE sm_sim sm_codec sm_test_support GTest::gtest_main)
target_compile_definitions(sm_sim_mesh_tests PRIVATE SM_TEST_OUTPUT_DIR="${CMAKE_BINARY_DIR}/test-output")
gtest_discover_tests(sm_sim_mesh_tests DISCOVERY_TIMEOUT 30 PROPERTIES LABELS unit TIMEOUT 120)

# Redis contract (sm-sim + real redis-server) and gateway_redis (real Redis + real DDS).
add_executable(sm_redis_tests test_redis_contract.cpp test_contract_payloads.cpp)
target_link_libraries(sm_redis_tests PRIVATE sm_test_support sm_redis sm_redis_contract sm_codec sm_sim GTest::gtest_main)
add_dependencies(sm_redis_tests sm-sim)
gtest_discover_tests(sm_redis_tests DISCOVERY_TIMEOUT 30 PROPERTIES LABELS component TIMEOUT 120)

# gateway_ros2 (Fast DDS) against a ROS 2 robot of ours on Cyclone DDS (idlc types of idl/Ros2.idl,
# ROS 2's topic and type names): frames, scans, Twist legs, the e-stop; and its plain logic.
add_executable(sm_gateway_ros2_tests test_gateway_ros2.cpp)
target_link_libraries(sm_gateway_ros2_tests PRIVATE sm_test_support sm_core sm_codec sm_redis sm_redis_contract sm_gateway_ros2_logic sm_control_logic
  "$<LINK_LIBRARY:WHOLE_ARCHIVE,sm_gateway_ros2,sm_gateway,sm_control>" sm_types_cyclone CycloneDDS::ddsc opencv_core opencv_imgcodecs GTest::gtest_main)
gtest_discover_tests(sm_gateway_ros2_tests DISCOVERY_TIMEOUT 30 PROPERTIES LABELS component TIMEOUT 120)

# Control's safety limits and delta-v ledger (plain classes, no DDS).
add_executable(sm_control_tests test_safety_limits.cpp test_motion_lifecycle.cpp)
target_link_libraries(sm_control_tests PRIVATE sm_control_logic GTest::gtest_main)
gtest_discover_tests(sm_control_tests DISCOVERY_TIMEOUT 30 PROPERTIES LABELS unit TIMEOUT 60)

# Tools layer units (no DDS).
add_executable(sm_tools_tests test_lua_sandbox.cpp test_tool_registry.cpp)
target_link_libraries(sm_tools_tests PRIVATE sm_tools sm_mcp_server sm_test_support GTest::gtest_main)
gtest_discover_tests(sm_tools_tests DISCOVERY_TIMEOUT 30 PROPERTIES LABELS component TIMEOUT 120)
add_executable(sm_perception_tests test_perception_tools.cpp)
target_link_libraries(sm_perception_tests PRIVATE sm_perception_tools sm_sim sm_codec GTest::gtest_main)
gtest_discover_tests(sm_perception_tests DISCOVERY_TIMEOUT 30 PROPERTIES LABELS unit TIMEOUT 120)

# MCP server end to end (deployment/tools.xml + spacemind mcp over stdio and HTTP).
add_executable(sm_mcp_tests test_mcp.cpp)
target_link_libraries(sm_mcp_tests PRIVATE sm_test_support sm_mcp_server sm_sim sm_codec nlohmann_json::nlohmann_json PkgConfig::HTTPLIB_T GTest::gtest_main)
add_dependencies(sm_mcp_tests spacemind sm-sim)
target_compile_definitions(sm_mcp_tests PRIVATE SM_TEST_OUTPUT_DIR="${CMAKE_BINARY_DIR}/test-output")
gtest_discover_tests(sm_mcp_tests DISCOVERY_TIMEOUT 30 PROPERTIES LABELS system TIMEOUT 180 RUN_SERIAL TRUE)

add_executable(sm_skills_tests test_skills.cpp)
target_link_libraries(sm_skills_tests PRIVATE sm_skills sm_tools sm_test_support GTest::gtest_main)
gtest_discover_tests(sm_skills_tests DISCOVERY_TIMEOUT 30 PROPERTIES LABELS unit TIMEOUT 60)

# VLM client against misbehaving local HTTP servers.
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
add_executable(sm_vlm_tests test_vlm_client.cpp test_image_fit.cpp)
target_include_directories(sm_vlm_tests PRIVATE support ${OpenCV_INCLUDE_DIRS})
target_link_libraries(sm_vlm_tests PRIVATE sm_vlm_client sm_codec sm_test_support PkgConfig::HTTPLIB_T Threads::Threads ${OpenCV_LIBS} GTest::gtest_main)
gtest_discover_tests(sm_vlm_tests DISCOVERY_TIMEOUT 30 PROPERTIES LABELS component TIMEOUT 120)

# Skill gateway: routing rules and the component over a real bus and real HTTP.
add_executable(sm_gateway_tests test_skill_gateway.cpp)
target_include_directories(sm_gateway_tests PRIVATE support)
target_link_libraries(sm_gateway_tests PRIVATE sm_test_support sm_skills sm_skill_router "$<LINK_LIBRARY:WHOLE_ARCHIVE,sm_skill_gateway>"
  PkgConfig::HTTPLIB_T GTest::gtest_main)
gtest_discover_tests(sm_gateway_tests DISCOVERY_TIMEOUT 30 PROPERTIES LABELS component TIMEOUT 120)

# The stand-in model server over real HTTP, and a simulator rendezvous flown by its decisions.
add_executable(sm_standin_tests test_standin.cpp)
target_include_directories(sm_standin_tests PRIVATE support)
target_link_libraries(sm_standin_tests PRIVATE sm_test_support sm_standin sm_vlm_client sm_skills sm_skill_router sm_agent_logic sm_sim sm_codec PkgConfig::HTTPLIB_T GTest::gtest_main)
add_dependencies(sm_standin_tests sm-vlm-standin)
target_compile_definitions(sm_standin_tests PRIVATE SM_STANDIN_EXE="$<TARGET_FILE:sm-vlm-standin>")
gtest_discover_tests(sm_standin_tests DISCOVERY_TIMEOUT 30 PROPERTIES LABELS component TIMEOUT 180)

# `spacemind prompt` as a person runs it.
add_executable(sm_prompt_tests test_prompt_cli.cpp)
target_include_directories(sm_prompt_tests PRIVATE support)
target_link_libraries(sm_prompt_tests PRIVATE sm_test_support GTest::gtest_main)
add_dependencies(sm_prompt_tests spacemind)
gtest_discover_tests(sm_prompt_tests DISCOVERY_TIMEOUT 30 PROPERTIES LABELS component TIMEOUT 120)

# The reasoning modes' flows with scripted model replies (no simulator, no bus).
add_executable(sm_agent_tests test_agent_modes.cpp test_episode.cpp)
target_include_directories(sm_agent_tests PRIVATE support)
target_link_libraries(sm_agent_tests PRIVATE sm_agent_logic sm_paths sm_test_support PkgConfig::HTTPLIB_T Threads::Threads GTest::gtest_main)
gtest_discover_tests(sm_agent_tests DISCOVERY_TIMEOUT 30 PROPERTIES LABELS unit TIMEOUT 120)

# Memory rendering and the referee (plain logic).
add_executable(sm_memory_referee_tests test_memory_referee.cpp)
target_link_libraries(sm_memory_referee_tests PRIVATE sm_memory_logic sm_referee_logic sm_test_support GTest::gtest_main)
gtest_discover_tests(sm_memory_referee_tests DISCOVERY_TIMEOUT 30 PROPERTIES LABELS unit TIMEOUT 60)

# Whole episodes with `spacemind run` (each on its own domain; heavy, so long timeouts).
add_executable(sm_episode_tests test_episodes.cpp test_install.cpp)
target_link_libraries(sm_episode_tests PRIVATE sm_test_support sm_core nlohmann_json::nlohmann_json PkgConfig::HTTPLIB_T GTest::gtest_main)
add_dependencies(sm_episode_tests spacemind sm-sim sm-vlm-standin)
target_compile_definitions(sm_episode_tests PRIVATE SM_STANDIN_EXE="$<TARGET_FILE:sm-vlm-standin>")
gtest_discover_tests(sm_episode_tests DISCOVERY_TIMEOUT 30 PROPERTIES LABELS system TIMEOUT 200)

# The fault matrix (issue 16 item 3): kill -9 / SIGSTOP / a full disk mid-episode, one row each;
# scripts/fault-matrix.sh prints the table. Heavy and disruptive (tmpfs mounts, SIGSTOP): serial.
add_executable(sm_fault_tests test_faults.cpp)
target_link_libraries(sm_fault_tests PRIVATE sm_test_support nlohmann_json::nlohmann_json GTest::gtest_main)
add_dependencies(sm_fault_tests spacemind sm-sim sm-vlm-standin)
gtest_discover_tests(sm_fault_tests DISCOVERY_TIMEOUT 30 PROPERTIES LABELS fault TIMEOUT 240 RUN_SERIAL TRUE)

# Lab sessions on the AGV emulator with a scripted operator, and the UE5 deployment against an
# external backend (both through `spacemind run`, heavy).
add_executable(sm_lab_session_tests test_lab_session.cpp)
target_link_libraries(sm_lab_session_tests PRIVATE sm_test_support sm_core nlohmann_json::nlohmann_json GTest::gtest_main)
add_dependencies(sm_lab_session_tests spacemind sm-sim sm-vlm-standin)
gtest_discover_tests(sm_lab_session_tests DISCOVERY_TIMEOUT 30 PROPERTIES LABELS system TIMEOUT 260)

# The architecture's layers (shared/design/ARCHITECTURE.md): include rules, no Embree in the flight
# binary; and the checker itself finds each kind of violation in a seeded tree.
add_test(NAME Layers.TheSourceTreeKeepsTheArchitecturesLayers
         COMMAND ${CMAKE_SOURCE_DIR}/scripts/check-layers.sh --root ${CMAKE_SOURCE_DIR} --binary $<TARGET_FILE:spacemind>)
set_tests_properties(Layers.TheSourceTreeKeepsTheArchitecturesLayers PROPERTIES LABELS unit PASS_REGULAR_EXPRESSION "layers: all rules hold")
add_test(NAME Layers.TheCheckerReportsEachKindOfViolation
         COMMAND ${CMAKE_SOURCE_DIR}/scripts/check-layers.sh --root ${CMAKE_SOURCE_DIR}/tests/data/layers-violation)
set_tests_properties(Layers.TheCheckerReportsEachKindOfViolation PROPERTIES LABELS unit
  PASS_REGULAR_EXPRESSION "rule 1.*rule 2.*rule 3.*rule 4.*rule 5.*layers: 5 violation")

# Campaigns: files, the results database, the domain allocator, and whole campaigns (heavy).
find_package(SQLite3 REQUIRED)
add_executable(sm_campaign_tests test_campaign.cpp)
target_link_libraries(sm_campaign_tests PRIVATE sm_test_support sm_campaign sm_domain SQLite::SQLite3 nlohmann_json::nlohmann_json GTest::gtest_main)
target_compile_definitions(sm_campaign_tests PRIVATE SM_STANDIN_EXE="$<TARGET_FILE:sm-vlm-standin>")
add_dependencies(sm_campaign_tests spacemind sm-sim sm-vlm-standin)
gtest_discover_tests(sm_campaign_tests DISCOVERY_TIMEOUT 30 PROPERTIES LABELS system TIMEOUT 300)

add_executable(sm_evolution_tests test_evolution.cpp)
add_dependencies(sm_evolution_tests spacemind)
target_link_libraries(sm_evolution_tests PRIVATE sm_evolution sm_skills sm_tools sm_test_support GTest::gtest_main)
gtest_discover_tests(sm_evolution_tests DISCOVERY_TIMEOUT 30 PROPERTIES LABELS component TIMEOUT 120)

# MCAP writer and reader, a killed writer's file, and the official MCAP readers (tests/ground_js).
add_executable(sm_mcap_tests test_mcap.cpp)
target_link_libraries(sm_mcap_tests PRIVATE sm_mcap sm_test_support nlohmann_json::nlohmann_json GTest::gtest_main)
target_compile_definitions(sm_mcap_tests PRIVATE SM_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
gtest_discover_tests(sm_mcap_tests DISCOVERY_TIMEOUT 30 PROPERTIES LABELS component TIMEOUT 120)

# The ground segment: sm-ground's recorder (official MCAP readers), console commanding, replay, and
# the console in headless Chromium during a live episode (tests/ground_js, tests/ground_browser).
add_executable(sm_ground_tests test_ground.cpp)
target_link_libraries(sm_ground_tests PRIVATE sm_test_support sm_core sm_mcap sm_campaign nlohmann_json::nlohmann_json PkgConfig::HTTPLIB_T GTest::gtest_main)
add_dependencies(sm_ground_tests sm-ground spacemind sm-sim sm-vlm-standin)
gtest_discover_tests(sm_ground_tests DISCOVERY_TIMEOUT 30 PROPERTIES LABELS system TIMEOUT 240)

# Security checks (issue 16 item 4): exec services get no shell, names cannot leave their folders,
# prompt markers cannot be forged, the HTTP servers refuse foreign origins and tokenless commands.
add_executable(sm-argv-json support/argv_json.cpp)
add_executable(sm_security_tests test_security.cpp)
target_include_directories(sm_security_tests PRIVATE support)
target_link_libraries(sm_security_tests PRIVATE sm_test_support sm_paths sm_campaign sm_evolution sm_skills sm_agent_logic sm_memory_logic
  nlohmann_json::nlohmann_json PkgConfig::HTTPLIB_T Threads::Threads GTest::gtest_main)
add_dependencies(sm_security_tests spacemind sm-ground sm-argv-json)
target_compile_definitions(sm_security_tests PRIVATE SM_ARGV_JSON_EXE="$<TARGET_FILE:sm-argv-json>")
gtest_discover_tests(sm_security_tests DISCOVERY_TIMEOUT 30 PROPERTIES LABELS system TIMEOUT 180)

# Libraries' plain logic: the episode record (libs/record: summary schema and versions, the .jsonl
# readers, frames) and the command-line options (libs/cli: typed options, usage).
add_executable(sm_lib_tests test_episode_record.cpp test_cli_options.cpp)
target_link_libraries(sm_lib_tests PRIVATE sm_record sm_cli sm_test_support GTest::gtest_main)
gtest_discover_tests(sm_lib_tests DISCOVERY_TIMEOUT 30 PROPERTIES LABELS unit TIMEOUT 60)
