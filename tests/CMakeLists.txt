find_package(GTest REQUIRED)
include(GoogleTest)

# A separate process that echoes samples back, for tests and benchmarks that must cross a transport.
add_executable(sm-bus-echo support/bus_echo.cpp)
target_link_libraries(sm-bus-echo PRIVATE sm_core)
set_target_properties(sm-bus-echo PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

add_library(sm_test_support STATIC support/test_support.cpp)
target_include_directories(sm_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(sm_test_support PRIVATE
  SM_TEST_PROFILES_DIR="${CMAKE_SOURCE_DIR}/deployment/profiles"
  SM_TEST_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
  SM_TEST_SPACEMIND_EXE="$<TARGET_FILE:spacemind>"
  SM_TEST_GROUND_LISTEN_EXE="$<TARGET_FILE:sm-ground-listen>"
  SM_TEST_BUS_ECHO_EXE="$<TARGET_FILE:sm-bus-echo>")
target_link_libraries(sm_test_support PUBLIC Threads::Threads)

# Unit and component tests: run in parallel.
add_executable(sm_tests test_core_units.cpp test_deployment.cpp test_component.cpp test_bus.cpp)
target_link_libraries(sm_tests PRIVATE sm_test_support sm_deployment "$<LINK_LIBRARY:WHOLE_ARCHIVE,sm_components>"
  GTest::gtest_main)
add_dependencies(sm_tests sm-bus-echo)
gtest_discover_tests(sm_tests DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 120)

# System tests: whole deployments; serial, because they compare /dev/shm before and after and time health.
add_executable(sm_system_tests test_launcher.cpp)
target_link_libraries(sm_system_tests PRIVATE sm_test_support sm_core GTest::gtest_main)
add_dependencies(sm_system_tests spacemind sm-ground-listen)
gtest_discover_tests(sm_system_tests DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 180 RUN_SERIAL TRUE)
