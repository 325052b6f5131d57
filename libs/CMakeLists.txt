# Libraries: plain code with no ports and no DDS, used by components, adapters and programs.
# Each has its headers under include/spacemind/<name>/ and one CMake target.

# Typed parameters (specs with type, default, range, unit, doc; values checked on load): what every
# component, and every library that builds from a component's params, declares. Plain data: the
# bottom of the libraries, which components/core builds on.
add_library(sm_params STATIC params/src/params.cpp)
target_include_directories(sm_params PUBLIC params/include)

# The machine-wide DDS domain allocator (one lock file per domain id): run, campaigns, tests.
add_library(sm_domain STATIC domain/src/domain_lease.cpp)
target_include_directories(sm_domain PUBLIC domain/include)

# Where SpaceMind finds config/, skills/ and deployment/ at run time ($SPACEMIND_HOME, else
# <program>/../share/spacemind).
add_library(sm_paths STATIC paths/src/paths.cpp paths/src/atomic_file.cpp paths/src/safe_name.cpp)
target_include_directories(sm_paths PUBLIC paths/include)

# A small certificate authority for DDS Security (spacemind pki): EC keys, X.509 certificates,
# S/MIME-signed governance and permissions, the revocation list (OpenSSL's libcrypto).
find_package(OpenSSL 3 REQUIRED COMPONENTS Crypto)
add_library(sm_pki STATIC pki/src/pki.cpp)
target_include_directories(sm_pki PUBLIC pki/include)
target_link_libraries(sm_pki PRIVATE OpenSSL::Crypto sm_paths)

# The episode record: the episode folder's files (summary.json, steps.jsonl, trace, sim-truth,
# frames), with the one writer and the one reader of each.
add_library(sm_record STATIC record/src/episode_record.cpp)
target_include_directories(sm_record PUBLIC record/include)
target_link_libraries(sm_record PUBLIC nlohmann_json::nlohmann_json PRIVATE sm_paths)

# Command-line options: declared per program, unknown ones refused with "did you mean".
add_library(sm_cli STATIC cli/src/cli.cpp)
target_include_directories(sm_cli PUBLIC cli/include)
target_link_libraries(sm_cli PUBLIC sm_params)

# The one image codec: PNG encode/decode (own fast deflate and libdeflate inflate, libpng and zlib
# for the rest) and base64.
find_package(PNG REQUIRED)
find_package(ZLIB REQUIRED)
pkg_check_modules(LIBDEFLATE REQUIRED IMPORTED_TARGET libdeflate)
add_library(sm_codec STATIC codec/src/png.cpp codec/src/base64.cpp codec/src/buffers.cpp)
target_include_directories(sm_codec PUBLIC codec/include)
target_link_libraries(sm_codec PRIVATE PNG::PNG ZLIB::ZLIB PkgConfig::LIBDEFLATE)
target_compile_options(sm_codec PRIVATE -O3)

# The Redis client (hiredis) and the Redis contract (names, every payload parsed and formatted).
add_library(sm_redis STATIC redis/src/client.cpp)
target_include_directories(sm_redis PUBLIC redis/include)
target_link_libraries(sm_redis PUBLIC PkgConfig::HIREDIS)
add_library(sm_redis_contract STATIC redis/src/contract.cpp)
target_include_directories(sm_redis_contract PUBLIC redis/include)
target_link_libraries(sm_redis_contract PUBLIC nlohmann_json::nlohmann_json PRIVATE sm_codec)

# The one LiDAR summary.
add_library(sm_lidar STATIC lidar/src/summary.cpp)
target_include_directories(sm_lidar PUBLIC lidar/include)

# The lab robot's motion plan (legs, speeds, modelled duration): control, gateway_ros2, the AGV emulator.
# The protocol an episode follows (paper | spacemind) and what it chooses by default.
add_library(sm_protocol INTERFACE)
target_include_directories(sm_protocol INTERFACE protocol/include)

add_library(sm_motion STATIC motion/src/legs.cpp)
target_include_directories(sm_motion PUBLIC motion/include)

# Tools as the model sees them: registry, schema checks, profiles, the execute_code sandbox, MCP
# request handling; and the MCP server (stdio and Streamable HTTP).
pkg_check_modules(LUA REQUIRED IMPORTED_TARGET lua5.4)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET GLOBAL cpp-httplib)
# The Lua runtime alone (the sandbox program links only this), then the tools library around it.
add_library(sm_lua_runtime STATIC tools/src/lua_sandbox.cpp)
target_include_directories(sm_lua_runtime PUBLIC tools/include)
target_link_libraries(sm_lua_runtime PRIVATE PkgConfig::LUA)
add_executable(sm-lua-sandbox tools/src/lua_sandbox_main.cpp)
target_link_libraries(sm-lua-sandbox PRIVATE sm_lua_runtime nlohmann_json::nlohmann_json)
set_target_properties(sm-lua-sandbox PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
add_library(sm_tools STATIC tools/src/lua_isolated.cpp tools/src/tool_registry.cpp tools/src/builtin_tools.cpp tools/src/tool_service.cpp)
target_include_directories(sm_tools PUBLIC tools/include)
target_link_libraries(sm_tools PUBLIC nlohmann_json::nlohmann_json sm_lua_runtime PRIVATE sm_paths)
add_dependencies(sm_tools sm-lua-sandbox)  # execute_code starts it: whatever links sm_tools needs it at run time
add_library(sm_mcp_server STATIC tools/src/mcp_server.cpp)
target_link_libraries(sm_mcp_server PUBLIC sm_tools PRIVATE PkgConfig::HTTPLIB Threads::Threads)

# The VLM client: OpenAI-compatible chat completions (libcurl), model config, tool-call recovery,
# trace, image fit, and the one model-endpoint parameter set.
find_package(CURL REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
add_library(sm_vlm_client STATIC vlm_client/src/config.cpp vlm_client/src/client.cpp vlm_client/src/tool_calls.cpp
  vlm_client/src/trace.cpp vlm_client/src/json_text.cpp vlm_client/src/image.cpp vlm_client/src/endpoint.cpp)
target_include_directories(sm_vlm_client PUBLIC vlm_client/include PRIVATE ${OpenCV_INCLUDE_DIRS})
target_link_libraries(sm_vlm_client PUBLIC nlohmann_json::nlohmann_json sm_params PRIVATE sm_tools sm_paths sm_codec sm_record CURL::libcurl ${OpenCV_LIBS})
set_source_files_properties(vlm_client/src/image.cpp PROPERTIES COMPILE_OPTIONS -O3)  # the resize loops vectorise

# Skills: SKILL.md files, catalogues, the manifest and system-prompt assembly.
find_package(yaml-cpp REQUIRED)
add_library(sm_skills STATIC skills/src/skill.cpp skills/src/manifest.cpp)
target_include_directories(sm_skills PUBLIC skills/include)
target_link_libraries(sm_skills PUBLIC nlohmann_json::nlohmann_json PRIVATE sm_paths yaml-cpp)

# Campaigns: campaign files (the experiment matrix), the results database (SQLite), reports, and
# the machine-wide DDS domain allocator.
find_package(SQLite3 REQUIRED)
add_library(sm_campaign STATIC campaign/src/campaign.cpp campaign/src/results.cpp campaign/src/report.cpp campaign/src/report_tables.cpp campaign/src/report_aggregates.cpp
  campaign/src/paper_tables.cpp)
target_include_directories(sm_campaign PUBLIC campaign/include)
target_link_libraries(sm_campaign PUBLIC nlohmann_json::nlohmann_json PRIVATE SQLite::SQLite3 yaml-cpp sm_paths sm_cli sm_codec sm_skills)

# Skill self-evolution, the pure logic: the mutation schema, the quality gate and its text
# measures, and the learned-skill store (versioned files, the audit log, retrieval, outcomes).
add_library(sm_evolution STATIC evolution/src/gate.cpp evolution/src/store.cpp)
target_include_directories(sm_evolution PUBLIC evolution/include)
target_link_libraries(sm_evolution PUBLIC nlohmann_json::nlohmann_json sm_skills PRIVATE sm_paths yaml-cpp)

# MCAP recordings (the ground recorder's format): writer that survives being killed, sequential reader.
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)
pkg_check_modules(LZ4 REQUIRED IMPORTED_TARGET liblz4)
add_library(sm_mcap STATIC mcap/src/writer.cpp mcap/src/reader.cpp)
target_include_directories(sm_mcap PUBLIC mcap/include)
target_link_libraries(sm_mcap PRIVATE PkgConfig::ZSTD PkgConfig::LZ4 ZLIB::ZLIB)
