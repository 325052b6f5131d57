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
add_subdirectory(tools)
add_subdirectory(perception)
add_subdirectory(control)
add_subdirectory(knowledge)
add_subdirectory(skill_gateway)
add_subdirectory(memory)
add_subdirectory(referee)
add_subdirectory(agent)
add_subdirectory(evolution)

# Every library that registers component types; programs hosting components link these with
# "$<LINK_LIBRARY:WHOLE_ARCHIVE,${SM_COMPONENT_LIBS}>" so the registrations are kept.
set(SM_COMPONENT_LIBS "sm_components,sm_gateway,sm_gateway_ros2,sm_control,sm_perception,sm_knowledge,sm_tools_component,sm_skill_gateway,sm_memory,sm_referee,sm_agent,sm_evolution_component" CACHE INTERNAL "")
