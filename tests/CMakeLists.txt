find_package(GTest REQUIRED)
include(GoogleTest)
pkg_check_modules(HTTPLIB_T REQUIRED IMPORTED_TARGET cpp-httplib)
find_package(PNG REQUIRED)
find_package(ZLIB REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
find_package(SQLite3 REQUIRED)

# The tests, grouped by the layer of what they test (tests/README.md). Each executable is one
# sm_test_suite (cmake/SpaceMindComponents.cmake) and carries one ctest label, chosen by what it needs:
#   unit       plain logic in the test process: no bus, no Redis, no HTTP, no child programs;
#   component  a real bus, Redis, HTTP or child programs (sm-sim, sm-vlm-standin, spacemind prompt,
#              sm-lua-sandbox, node), but not a whole deployment;
#   system     whole deployments, episodes, campaigns, the launcher, the browser;
#   fault      the fault matrix (scripts/fault-matrix.sh).
# scripts/sanitize.sh runs unit and component under the sanitizers.
set(STANDIN "SM_STANDIN_EXE=\"$<TARGET_FILE:sm-vlm-standin>\"")
set(OUTPUT_DIR "SM_TEST_OUTPUT_DIR=\"${CMAKE_BINARY_DIR}/test-output\"")

# ---------------------------------------------------------------- libraries (libs/)
# the episode record (summary schema and versions, the .jsonl readers, frames); typed options
sm_test_suite(sm_lib_tests LABEL unit TIMEOUT 60
  SOURCES libs/test_episode_record.cpp libs/test_cli_options.cpp LINKS sm_record sm_cli)
sm_test_suite(sm_skills_tests LABEL unit TIMEOUT 60 SOURCES libs/test_skills.cpp LINKS sm_skills sm_tools)
# the tool registry and the Lua sandbox (its own process, killed at its limits)
sm_test_suite(sm_tools_tests LABEL component TIMEOUT 120
  SOURCES libs/test_lua_sandbox.cpp libs/test_tool_registry.cpp LINKS sm_tools sm_mcp_server)
# the model client against misbehaving local HTTP servers; the image fit
sm_test_suite(sm_vlm_tests LABEL component TIMEOUT 120
  SOURCES libs/test_vlm_client.cpp libs/test_image_fit.cpp
  LINKS sm_vlm_client sm_codec PkgConfig::HTTPLIB_T Threads::Threads ${OpenCV_LIBS})
target_include_directories(sm_vlm_tests PRIVATE ${OpenCV_INCLUDE_DIRS})
# the learned-skill store, the gate, the mutation schema
sm_test_suite(sm_evolution_tests LABEL component TIMEOUT 120
  SOURCES libs/test_evolution.cpp LINKS sm_evolution sm_skills sm_tools DEPENDS spacemind)
# MCAP writer and reader, a killed writer's file, and the official MCAP readers (tests/ground_js)
sm_test_suite(sm_mcap_tests LABEL component TIMEOUT 120
  SOURCES libs/test_mcap.cpp LINKS sm_mcap nlohmann_json::nlohmann_json DEFINES "SM_SOURCE_DIR=\"${CMAKE_SOURCE_DIR}\"")

# ---------------------------------------------------------------- core, components and adapters
# over a real bus, Redis and HTTP, in parallel
sm_test_suite(sm_tests LABEL component TIMEOUT 120
  SOURCES core/test_core_units.cpp core/test_component_docs.cpp core/test_component.cpp core/test_bus.cpp
          components/test_control.cpp components/test_perception_component.cpp components/test_tools_component.cpp
          components/test_evolution_component.cpp components/test_lab_completion.cpp components/test_memory_component.cpp
          components/test_referee_component.cpp
          adapters/test_gateway.cpp adapters/test_follower.cpp programs/test_deployment.cpp
  LINKS sm_ground_follow sm_deployment sm_redis sm_redis_contract sm_codec sm_sim PkgConfig::HTTPLIB_T
  DEPENDS sm-bus-echo sm-vlm-standin sm-sim DEFINES ${STANDIN})
sm_link_components(sm_tests)
# the components' plain logic, synchronously
sm_test_suite(sm_control_tests LABEL unit TIMEOUT 60
  SOURCES components/test_safety_limits.cpp components/test_motion_lifecycle.cpp LINKS sm_control_logic WHITE_BOX control)
sm_test_suite(sm_agent_tests LABEL unit TIMEOUT 120
  SOURCES components/test_agent_modes.cpp components/test_episode.cpp
  LINKS sm_agent_logic sm_paths PkgConfig::HTTPLIB_T Threads::Threads WHITE_BOX agent)
sm_test_suite(sm_memory_referee_tests LABEL unit TIMEOUT 60
  SOURCES components/test_memory_referee.cpp LINKS sm_memory_logic sm_referee_logic WHITE_BOX memory referee)
sm_test_suite(sm_perception_tests LABEL unit TIMEOUT 120 SOURCES components/test_perception_tools.cpp LINKS sm_perception_tools sm_sim sm_codec)
# the skill gateway: routing rules and the component over a real bus and real HTTP
sm_test_suite(sm_gateway_tests LABEL component TIMEOUT 120
  SOURCES components/test_skill_gateway.cpp
  LINKS sm_skills sm_skill_router "$<LINK_LIBRARY:WHOLE_ARCHIVE,sm_skill_gateway>" PkgConfig::HTTPLIB_T)
# the reference's skill rules, each quantity in the shipped SKILL.md text
sm_test_suite(sm_skill_rules_tests LABEL unit TIMEOUT 60 SOURCES libs/test_skill_rules.cpp)
# knowledge_base's answers beside the inspection labels, per protocol (the overlap figure)
sm_test_suite(sm_knowledge_tests LABEL unit TIMEOUT 60 SOURCES components/test_knowledge_overlap.cpp LINKS sm_knowledge_logic WHITE_BOX knowledge)
# the Redis contract (sm-sim + real redis-server)
sm_test_suite(sm_redis_tests LABEL component TIMEOUT 120
  SOURCES adapters/test_redis_contract.cpp libs/test_contract_payloads.cpp LINKS sm_redis sm_redis_contract sm_codec sm_sim DEPENDS sm-sim)
# gateway_ros2 (Fast DDS) against a ROS 2 robot of ours on Cyclone DDS (idlc types of idl/Ros2.idl,
# ROS 2's topic and type names): frames, scans, Twist legs, the e-stop; and its plain logic
sm_test_suite(sm_gateway_ros2_tests LABEL component TIMEOUT 120
  SOURCES adapters/test_gateway_ros2.cpp
  LINKS sm_core sm_codec sm_redis sm_redis_contract sm_gateway_ros2_logic sm_control_logic
        "$<LINK_LIBRARY:WHOLE_ARCHIVE,sm_gateway_ros2,sm_gateway,sm_control>" sm_types_cyclone CycloneDDS::ddsc opencv_core opencv_imgcodecs
  WHITE_BOX control)

# ---------------------------------------------------------------- programs
# the launcher and whole deployments; serial: they compare /dev/shm before and after and time health
sm_test_suite(sm_system_tests LABEL system TIMEOUT 180 SERIAL
  SOURCES programs/test_launcher.cpp LINKS sm_core DEPENDS spacemind sm-ground-listen sm-sim sm-sim-drive sm-vlm-standin)
if(SPACEMIND_BUILD_BENCH AND TARGET sm_system_tests)
  add_dependencies(sm_system_tests tools_bench sim_bench)  # Programs.EveryProgramRefuses... runs them too
endif()
# the simulator's world and sensors (no Redis), the codec; real meshes (NASA FBX of ../shared)
sm_test_suite(sm_sim_tests LABEL unit TIMEOUT 120
  SOURCES programs/test_sim.cpp libs/test_codec.cpp LINKS sm_sim sm_codec sm_referee_logic PNG::PNG ZLIB::ZLIB WHITE_BOX referee DEFINES ${OUTPUT_DIR})
sm_test_suite(sm_sim_mesh_tests LABEL unit TIMEOUT 120 SOURCES programs/test_sim_mesh.cpp LINKS sm_sim sm_codec DEFINES ${OUTPUT_DIR})
# the MCP server end to end (deployment/tools.xml + spacemind mcp over stdio and HTTP)
sm_test_suite(sm_mcp_tests LABEL system TIMEOUT 180 SERIAL
  SOURCES programs/test_mcp.cpp LINKS sm_mcp_server sm_sim sm_codec nlohmann_json::nlohmann_json PkgConfig::HTTPLIB_T
  DEPENDS spacemind sm-sim DEFINES ${OUTPUT_DIR})
# the stand-in model server over real HTTP, and a simulator rendezvous flown by its decisions
sm_test_suite(sm_standin_tests LABEL component TIMEOUT 180
  SOURCES programs/test_standin.cpp
  LINKS sm_standin sm_vlm_client sm_skills sm_skill_router sm_agent_logic sm_sim sm_codec PkgConfig::HTTPLIB_T
  DEPENDS sm-vlm-standin DEFINES ${STANDIN})
# `spacemind prompt` as a person runs it
sm_test_suite(sm_prompt_tests LABEL component TIMEOUT 120 SOURCES programs/test_prompt_cli.cpp DEPENDS spacemind)

# ---------------------------------------------------------------- whole systems
# whole episodes with `spacemind run` (each on its own domain; heavy, so long timeouts); the installed tree
sm_test_suite(sm_episode_tests LABEL system TIMEOUT 200
  SOURCES system/test_episodes.cpp programs/test_install.cpp LINKS sm_core sm_codec nlohmann_json::nlohmann_json PkgConfig::HTTPLIB_T
  DEPENDS spacemind sm-sim sm-vlm-standin DEFINES ${STANDIN})
# the fault matrix (issue 16 item 3): kill -9 / SIGSTOP / a full disk mid-episode, one row each;
# scripts/fault-matrix.sh prints the table. Heavy and disruptive (tmpfs mounts, SIGSTOP): serial.
sm_test_suite(sm_fault_tests LABEL fault TIMEOUT 240 SERIAL
  SOURCES system/test_faults.cpp LINKS nlohmann_json::nlohmann_json DEPENDS spacemind sm-sim sm-vlm-standin)
# lab sessions on the AGV emulator with a scripted operator, and the UE5 deployment against an
# external backend (both through `spacemind run`, heavy)
sm_test_suite(sm_lab_session_tests LABEL system TIMEOUT 260
  SOURCES system/test_lab_session.cpp LINKS sm_core nlohmann_json::nlohmann_json DEPENDS spacemind sm-sim sm-vlm-standin)
# campaigns: files, the results database, the domain allocator, and whole campaigns (heavy)
sm_test_suite(sm_campaign_tests LABEL system TIMEOUT 300
  SOURCES system/test_campaign.cpp LINKS sm_campaign sm_domain SQLite::SQLite3 nlohmann_json::nlohmann_json
  DEPENDS spacemind sm-sim sm-vlm-standin DEFINES ${STANDIN})
# the ground segment: sm-ground's recorder (official MCAP readers), console commanding, replay, and
# the console in headless Chromium during a live episode (tests/ground_js, tests/ground_browser)
sm_test_suite(sm_ground_tests LABEL system TIMEOUT 240
  SOURCES system/test_ground.cpp LINKS sm_core sm_mcap sm_campaign nlohmann_json::nlohmann_json PkgConfig::HTTPLIB_T
  DEPENDS sm-ground spacemind sm-sim sm-vlm-standin)
# security (issue 16 item 4): exec services get no shell, names cannot leave their folders, prompt
# markers cannot be forged, the HTTP servers refuse foreign origins and tokenless commands
add_executable(sm-argv-json support/argv_json.cpp)
sm_test_suite(sm_security_tests LABEL system TIMEOUT 180
  SOURCES system/test_security.cpp
  LINKS sm_paths sm_campaign sm_evolution sm_skills sm_agent_logic sm_memory_logic nlohmann_json::nlohmann_json PkgConfig::HTTPLIB_T Threads::Threads
  DEPENDS spacemind sm-ground sm-argv-json WHITE_BOX agent memory DEFINES "SM_ARGV_JSON_EXE=\"$<TARGET_FILE:sm-argv-json>\"")

# DDS Security (issue 27): spacemind pki, a secured deployment, intruders, revocation, the Cyclone ground
sm_test_suite(sm_security_dds_tests LABEL system TIMEOUT 240 SERIAL
  SOURCES system/test_dds_security.cpp LINKS sm_pki sm_deployment nlohmann_json::nlohmann_json
  DEPENDS spacemind sm-intruder sm-ground-listen)

# off one box (issue 27): hosts as network namespaces with veth links to a switch (tests/support/netns.hpp);
# needs root and iproute2 (skips with the reason elsewhere, fails in CI)
sm_test_suite(sm_network_tests LABEL system TIMEOUT 300 SERIAL
  SOURCES system/test_network.cpp LINKS sm_mcap nlohmann_json::nlohmann_json PkgConfig::HTTPLIB_T Threads::Threads
  DEPENDS spacemind sm-ground sm-sim sm-vlm-standin sm-intruder)

# ---------------------------------------------------------------- the architecture's layers
# shared/design/ARCHITECTURE.md: include rules, no Embree in the flight binary; and the checker
# itself finds each kind of violation in a seeded tree
add_test(NAME Layers.TheSourceTreeKeepsTheArchitecturesLayers
         COMMAND ${CMAKE_SOURCE_DIR}/scripts/check-layers.sh --root ${CMAKE_SOURCE_DIR} --binary $<TARGET_FILE:spacemind>)
set_tests_properties(Layers.TheSourceTreeKeepsTheArchitecturesLayers PROPERTIES LABELS unit PASS_REGULAR_EXPRESSION "layers: all rules hold")
add_test(NAME Layers.TheCheckerReportsEachKindOfViolation
         COMMAND ${CMAKE_SOURCE_DIR}/scripts/check-layers.sh --root ${CMAKE_SOURCE_DIR}/tests/data/layers-violation)
set_tests_properties(Layers.TheCheckerReportsEachKindOfViolation PROPERTIES LABELS unit
  PASS_REGULAR_EXPRESSION "rule 1.*rule 2.*rule 3.*rule 4.*rule 5.*rule 7.*layers: 6 violation")

# ---------------------------------------------------------------- size (issue 24: no product file over 500 lines, no function over 120)
add_test(NAME CodeSize.NoProductFileOver500LinesAndNoFunctionOver120 COMMAND python3 ${CMAKE_SOURCE_DIR}/scripts/code-size.py --root ${CMAKE_SOURCE_DIR})
set_tests_properties(CodeSize.NoProductFileOver500LinesAndNoFunctionOver120 PROPERTIES LABELS unit)

# ---------------------------------------------------------------- formatting (.clang-format)
add_test(NAME Format.EveryCppFileIsAsClangFormatFormatsIt COMMAND ${CMAKE_SOURCE_DIR}/scripts/check-format.sh --root ${CMAKE_SOURCE_DIR})
set_tests_properties(Format.EveryCppFileIsAsClangFormatFormatsIt PROPERTIES LABELS unit PASS_REGULAR_EXPRESSION "format: all [0-9]+ C\\+\\+ files formatted")
add_test(NAME Format.TheCheckerNamesAnUnformattedFile COMMAND ${CMAKE_SOURCE_DIR}/scripts/check-format.sh --root ${CMAKE_SOURCE_DIR}/tests/data/format-violation)
set_tests_properties(Format.TheCheckerNamesAnUnformattedFile PROPERTIES LABELS unit
  PASS_REGULAR_EXPRESSION "format: unformatted.cpp is not formatted.*format: 1 file\\(s\\) of 2 not formatted")
