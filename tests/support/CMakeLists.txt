# Helpers shared by tests and benchmarks (always built).
# A separate process that echoes samples back, for tests and benchmarks that must cross a transport.
add_executable(sm-bus-echo bus_echo.cpp)
target_link_libraries(sm-bus-echo PRIVATE sm_core)
set_target_properties(sm-bus-echo PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

add_library(sm_test_support STATIC test_support.cpp netns.cpp)
target_include_directories(sm_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_compile_definitions(sm_test_support PRIVATE
  SM_TEST_PROFILES_DIR="${CMAKE_SOURCE_DIR}/deployment/profiles"
  SM_TEST_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
  SM_TEST_BINARY_DIR="${CMAKE_BINARY_DIR}"
  SM_TEST_CMAKE="${CMAKE_COMMAND}"
  SM_TEST_SPACEMIND_EXE="$<TARGET_FILE:spacemind>"
  SM_TEST_GROUND_LISTEN_EXE="$<TARGET_FILE:sm-ground-listen>"
  SM_TEST_BUS_ECHO_EXE="$<TARGET_FILE:sm-bus-echo>"
  SM_TEST_SIM_EXE="$<TARGET_FILE:sm-sim>")
target_link_libraries(sm_test_support PUBLIC Threads::Threads nlohmann_json::nlohmann_json PRIVATE sm_domain sm_record)


# What an attacker on the vehicle's network would try (the security tests): motions, commands,
# camera frames, with whatever DDS identity its environment gives it.
add_executable(sm-intruder intruder.cpp)
target_link_libraries(sm-intruder PRIVATE sm_core sm_cli nlohmann_json::nlohmann_json)
set_target_properties(sm-intruder PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
