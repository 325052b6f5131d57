# Ground segment: Cyclone DDS (C API) programs using the idlc-generated types.
add_executable(sm-ground-listen listener.cpp)
target_link_libraries(sm-ground-listen PRIVATE sm_types_cyclone)
set_target_properties(sm-ground-listen PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
