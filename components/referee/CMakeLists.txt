# The referee: plain logic (sm_referee_logic) and the component (sm_referee, WHOLE_ARCHIVE).
add_library(sm_referee_logic STATIC src/referee.cpp)
target_include_directories(sm_referee_logic PUBLIC src)
target_link_libraries(sm_referee_logic PUBLIC nlohmann_json::nlohmann_json)
add_library(sm_referee STATIC referee_component.cpp)
target_link_libraries(sm_referee PUBLIC sm_core sm_referee_logic sm_skills sm_tools_core sm_vlm)
target_compile_definitions(sm_referee PRIVATE SM_SATELLITES_FILE="${CMAKE_SOURCE_DIR}/backends/sim/data/satellites.json"
  SM_KNOWLEDGE_DIR="${CMAKE_SOURCE_DIR}/config/knowledge")
