# components/core: the bus, the component framework, the container (typed params: libs/params).
# sm_bus_names: the topic names and the QoS presets, vendor-free headers the ground side (Cyclone)
# reads too, without the rest of core.
add_library(sm_bus_names INTERFACE)
target_include_directories(sm_bus_names INTERFACE core/interface/include)
add_library(sm_core STATIC
  core/src/bus_fast.cpp
  core/src/types_fast.cpp
  core/src/component.cpp
  core/src/container.cpp
  core/src/docs.cpp
  core/src/executor.cpp
  core/src/logger.cpp
  core/src/registry.cpp
  core/src/shm.cpp)
target_include_directories(sm_core PUBLIC core/include)
target_link_libraries(sm_core PUBLIC sm_params sm_bus_names sm_types_fast nlohmann_json::nlohmann_json Threads::Threads)

# Every component type, registered by name. Link with $<LINK_LIBRARY:WHOLE_ARCHIVE,sm_components>.
add_library(sm_components STATIC
  health/health_monitor.cpp
  demo/demo_components.cpp)
target_include_directories(sm_components PUBLIC health)
target_link_libraries(sm_components PUBLIC sm_core sm_redis sm_lidar)
sm_register_components(sm_components)
add_subdirectory(tools)
add_subdirectory(perception)
add_subdirectory(control)
add_subdirectory(knowledge)
add_subdirectory(skill_gateway)
add_subdirectory(memory)
add_subdirectory(referee)
add_subdirectory(agent)
add_subdirectory(evolution)
# Every library that registers component types (sm_component, sm_register_components) is kept in
# one list; programs hosting components link them all with sm_link_components(<target>).
