# The referee: plain logic (sm_referee_logic) and the component (sm_referee, WHOLE_ARCHIVE).
add_library(sm_referee_logic STATIC src/referee.cpp)
target_include_directories(sm_referee_logic PUBLIC src)
target_link_libraries(sm_referee_logic PUBLIC nlohmann_json::nlohmann_json)
add_library(sm_referee STATIC referee_component.cpp)
target_link_libraries(sm_referee PUBLIC sm_core sm_referee_logic sm_vlm_client sm_paths sm_lidar sm_record)
