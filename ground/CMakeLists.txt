# Ground segment: Cyclone DDS (C API) programs and libraries using the idlc-generated types.
add_executable(sm-ground-listen src/listener.cpp)
target_link_libraries(sm-ground-listen PRIVATE sm_types_cyclone sm_cli)
set_target_properties(sm-ground-listen PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

# The episode follower of `spacemind run`: a ground observer of one episode.
add_library(sm_ground_follow STATIC src/episode_follower.cpp)
target_include_directories(sm_ground_follow PUBLIC src)
target_link_libraries(sm_ground_follow PRIVATE sm_types_cyclone)
