# The agent: plain logic (prompt building, the step runner for the three modes) in sm_agent_logic,
# and the component (sm_agent, WHOLE_ARCHIVE).
add_library(sm_agent_logic STATIC src/prompt.cpp src/step.cpp)
target_include_directories(sm_agent_logic PUBLIC src)
target_link_libraries(sm_agent_logic PUBLIC sm_skills sm_tools_core sm_vlm nlohmann_json::nlohmann_json)
add_library(sm_agent STATIC agent.cpp)
target_link_libraries(sm_agent PUBLIC sm_core sm_agent_logic sm_skills)
target_compile_definitions(sm_agent PRIVATE SM_SKILLS_DIR="${CMAKE_SOURCE_DIR}/skills")
