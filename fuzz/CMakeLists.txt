# Fuzz targets: each fuzz/targets/<name>.cpp defines LLVMFuzzerTestOneInput for one parser of
# untrusted input. Two ways to build them:
#  - SPACEMIND_BUILD_FUZZ=ON with clang (scripts/fuzz.sh; the whole build compiled with
#    -fsanitize=fuzzer-no-link,address,undefined): fuzz-<name>, libFuzzer programs, in build/fuzz/;
#  - always, with the tests: fuzz-replay-<name>, the same target with replay_main.cpp, which ctest
#    runs over fuzz/corpus/<name> and fuzz/regressions/<name> (Fuzz.<name>.ReplaysSeedsAndRegressions),
#    so every crash a fuzzer found stays a test of the normal suite.

# name -> libraries, and the sources of a library the target takes alone (so a fuzz build compiles
# only the code under test, not the model client's HTTP and image code or the whole bus)
set(SM_FUZZ_TARGETS tool_calls mcp redis_contract png_base64 skill_md deployment campaign lua_sandbox)
set(SM_FUZZ_SRCS_tool_calls ${PROJECT_SOURCE_DIR}/libs/vlm_client/src/tool_calls.cpp ${PROJECT_SOURCE_DIR}/libs/vlm_client/src/json_text.cpp)
set(SM_FUZZ_INCS_tool_calls ${PROJECT_SOURCE_DIR}/libs/vlm_client/include)
set(SM_FUZZ_LIBS_tool_calls sm_tools nlohmann_json::nlohmann_json)
set(SM_FUZZ_LIBS_mcp sm_mcp_server sm_tools)
set(SM_FUZZ_LIBS_redis_contract sm_redis_contract sm_codec)
set(SM_FUZZ_LIBS_png_base64 sm_codec)
set(SM_FUZZ_LIBS_skill_md sm_skills)
# the loader and the registry, without the bus
set(SM_FUZZ_SRCS_deployment ${PROJECT_SOURCE_DIR}/cli/src/launch/deployment.cpp ${PROJECT_SOURCE_DIR}/cli/src/launch/deployment_check.cpp ${PROJECT_SOURCE_DIR}/cli/src/launch/deployment_hosts.cpp ${PROJECT_SOURCE_DIR}/cli/src/launch/deployment_vars.cpp ${PROJECT_SOURCE_DIR}/components/core/src/registry.cpp)
set(SM_FUZZ_INCS_deployment ${PROJECT_SOURCE_DIR}/cli/src/launch ${PROJECT_SOURCE_DIR}/components/core/include)
set(SM_FUZZ_LIBS_deployment sm_types_fast sm_params sm_bus_names sm_cli sm_paths PkgConfig::TINYXML2 nlohmann_json::nlohmann_json)
set(SM_FUZZ_LIBS_campaign sm_campaign)
# the replay programs of the normal build link the libraries that hold those sources instead of
# compiling them a second time
set(SM_FUZZ_REPLAY_LIBS_tool_calls sm_vlm_client sm_tools nlohmann_json::nlohmann_json)
set(SM_FUZZ_REPLAY_LIBS_deployment sm_deployment sm_core sm_params sm_cli sm_paths PkgConfig::TINYXML2 nlohmann_json::nlohmann_json)
set(SM_FUZZ_LIBS_lua_sandbox sm_lua_runtime)

set(SM_FUZZ_LIBFUZZER OFF)
if(SPACEMIND_BUILD_FUZZ)
  if(CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    set(SM_FUZZ_LIBFUZZER ON)
  else()
    message(WARNING "SPACEMIND_BUILD_FUZZ needs clang (CC=clang CXX=clang++, scripts/fuzz.sh); building the replay programs only")
  endif()
endif()

foreach(name ${SM_FUZZ_TARGETS})
  set(src ${CMAKE_CURRENT_SOURCE_DIR}/targets/${name}.cpp)
  if(SM_FUZZ_LIBFUZZER)
    add_executable(fuzz-${name} ${src} ${SM_FUZZ_SRCS_${name}})
    target_link_options(fuzz-${name} PRIVATE -fsanitize=fuzzer,address,undefined)
    set(exe fuzz-${name})
  else()
    set(exe fuzz-replay-${name})
    if(DEFINED SM_FUZZ_REPLAY_LIBS_${name})
      add_executable(${exe} ${src} replay_main.cpp)
      target_link_libraries(${exe} PRIVATE ${SM_FUZZ_REPLAY_LIBS_${name}})
    else()
      add_executable(${exe} ${src} ${SM_FUZZ_SRCS_${name}} replay_main.cpp)
      target_link_libraries(${exe} PRIVATE ${SM_FUZZ_LIBS_${name}})
    endif()
  endif()
  if(SM_FUZZ_LIBFUZZER)
    target_link_libraries(${exe} PRIVATE ${SM_FUZZ_LIBS_${name}})
  endif()
  target_include_directories(${exe} PRIVATE ${SM_FUZZ_INCS_${name}})
  target_compile_definitions(${exe} PRIVATE SM_FUZZ_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  set_target_properties(${exe} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
  if(SPACEMIND_BUILD_TESTS AND NOT SM_FUZZ_LIBFUZZER)
    add_test(NAME Fuzz.${name}.ReplaysSeedsAndRegressions
             COMMAND ${exe} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name} ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name})
    set_tests_properties(Fuzz.${name}.ReplaysSeedsAndRegressions PROPERTIES TIMEOUT 120 LABELS unit)
  endif()
endforeach()
