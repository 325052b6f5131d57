# The agent's plain logic (prompt building); the agent component itself comes with the decision loop.
add_library(sm_agent_logic STATIC src/prompt.cpp)
target_include_directories(sm_agent_logic PUBLIC src)
target_link_libraries(sm_agent_logic PUBLIC sm_skills sm_tools_core sm_vlm nlohmann_json::nlohmann_json)
