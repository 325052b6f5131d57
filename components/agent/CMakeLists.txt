# The agent: plain logic (prompt building, the step runner for the three modes, the episode) in
# sm_agent_logic, and the component, its DDS wiring (sm_agent, WHOLE_ARCHIVE).
add_library(sm_agent_logic STATIC src/prompt.cpp src/step.cpp src/episode.cpp)
target_include_directories(sm_agent_logic PUBLIC src)
target_link_libraries(sm_agent_logic PUBLIC sm_skills sm_tools sm_vlm_client sm_lidar sm_types_fast nlohmann_json::nlohmann_json PRIVATE sm_codec)
add_library(sm_agent STATIC agent.cpp)
target_link_libraries(sm_agent PUBLIC sm_core sm_agent_logic sm_skills sm_paths sm_evolution sm_record)
