cmake_minimum_required(VERSION 3.25)
# C is required: idlc (Cyclone DDS) emits C99.
project(spacemind VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_C_STANDARD 99)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "" FORCE)
endif()

option(SPACEMIND_BUILD_TESTS "Build the test suite" ON)
# The system tests (label system/fault: whole deployments) are not run under the sanitizers
# (scripts/sanitize.sh runs unit|component), so the sanitizer presets do not build them.
option(SPACEMIND_BUILD_SYSTEM_TESTS "Build the system and fault tests (whole deployments)" ON)
# RelWithDebInfo's debug information: lines (-g1: file, line and function in backtraces, perf and
# sanitizer reports; a third less compile time, so a cold CI run fits its budget) or full (-g: gdb
# sees variables and types). Reconfigure with -DSPACEMIND_DEBUG_INFO=full to debug.
set(SPACEMIND_DEBUG_INFO "lines" CACHE STRING "RelWithDebInfo debug info: lines (-g1) or full (-g)")
set_property(CACHE SPACEMIND_DEBUG_INFO PROPERTY STRINGS lines full)
if(SPACEMIND_DEBUG_INFO STREQUAL "lines")
  add_compile_options($<$<CONFIG:RelWithDebInfo>:-g1>)
elseif(NOT SPACEMIND_DEBUG_INFO STREQUAL "full")
  message(FATAL_ERROR "SPACEMIND_DEBUG_INFO=${SPACEMIND_DEBUG_INFO}: write lines or full")
endif()
option(SPACEMIND_BUILD_BENCH "Build benchmark programs" ON)
# libFuzzer targets (fuzz/): with clang, configured with -fsanitize=fuzzer-no-link,address,undefined
# (scripts/fuzz.sh). Without it the same targets are built as replay programs for the tests.
option(SPACEMIND_BUILD_FUZZ "Build the libFuzzer targets of fuzz/ (clang; see scripts/fuzz.sh)" OFF)

# Sanitizers for every target, compile and link (CMakePresets.json: asan-ubsan, tsan;
# scripts/sanitize.sh). The programs the tests spawn are then sanitized too. UBSan does not recover,
# so undefined behaviour fails the test; the run-time options and suppressions are in scripts/sanitizers/.
set(SPACEMIND_SANITIZE "" CACHE STRING "Sanitizers: empty, address,undefined or thread")
set_property(CACHE SPACEMIND_SANITIZE PROPERTY STRINGS "" "address,undefined" "thread")
if(SPACEMIND_SANITIZE)
  if(NOT SPACEMIND_SANITIZE MATCHES "^(address|undefined|address,undefined|undefined,address|thread)$")
    message(FATAL_ERROR "SPACEMIND_SANITIZE=${SPACEMIND_SANITIZE}: write address,undefined or thread (or nothing)")
  endif()
  set(SM_SANITIZE_FLAGS -fsanitize=${SPACEMIND_SANITIZE} -fno-omit-frame-pointer)
  if(SPACEMIND_SANITIZE MATCHES "undefined")
    list(APPEND SM_SANITIZE_FLAGS -fno-sanitize-recover=undefined)
  endif()
  add_compile_options(${SM_SANITIZE_FLAGS})
  add_link_options(${SM_SANITIZE_FLAGS})
endif()

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_C_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

find_package(Threads REQUIRED)
find_package(fastcdr REQUIRED)               # target: fastcdr
find_package(fastrtps 2.9 REQUIRED)          # target: fastrtps
find_package(CycloneDDS 0.10 REQUIRED)       # target: CycloneDDS::ddsc
find_package(nlohmann_json 3.10 REQUIRED)    # target: nlohmann_json::nlohmann_json
find_package(PkgConfig REQUIRED)
pkg_check_modules(TINYXML2 REQUIRED IMPORTED_TARGET tinyxml2)
pkg_check_modules(HIREDIS REQUIRED IMPORTED_TARGET GLOBAL hiredis)

add_compile_options($<$<COMPILE_LANGUAGE:CXX>:-Wall> $<$<COMPILE_LANGUAGE:CXX>:-Wextra>)

# The SpaceMind home (config/, skills/, deployment/) is found at run time next to the programs:
# <bin>/../share/spacemind. In the build tree it links to the sources, so edits need no rebuild;
# `cmake --install` copies it (libs/paths).
set(SM_BUILD_HOME ${CMAKE_BINARY_DIR}/share/spacemind)
file(MAKE_DIRECTORY ${SM_BUILD_HOME})
foreach(d config skills deployment campaigns)
  file(CREATE_LINK ${CMAKE_CURRENT_SOURCE_DIR}/${d} ${SM_BUILD_HOME}/${d} SYMBOLIC)
endforeach()

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(SpaceMindComponents)

add_subdirectory(idl)
add_subdirectory(libs)
add_subdirectory(components)
add_subdirectory(ground)
add_subdirectory(gateway_redis)
add_subdirectory(gateway_ros2)
add_subdirectory(backends/sim)
add_subdirectory(backends/vlm_standin)
add_subdirectory(cli)  # the spacemind program: on top, it uses everything above
add_subdirectory(tests/support)
if(SPACEMIND_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(SPACEMIND_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(SPACEMIND_BUILD_TESTS OR SPACEMIND_BUILD_FUZZ)
  add_subdirectory(fuzz)  # replay programs + Fuzz.* tests, or (SPACEMIND_BUILD_FUZZ, clang) libFuzzer programs
endif()

# Install: the programs in bin/, the home in share/spacemind/ (what the programs read at run time).
include(GNUInstallDirs)
install(TARGETS spacemind sm-sim sm-sim-drive sm-vlm-standin sm-ground-listen sm-lua-sandbox RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY config skills campaigns DESTINATION ${CMAKE_INSTALL_DATADIR}/spacemind)
install(DIRECTORY deployment/ DESTINATION ${CMAKE_INSTALL_DATADIR}/spacemind/deployment
        FILES_MATCHING PATTERN "*.xml" PATTERN "README.md")
