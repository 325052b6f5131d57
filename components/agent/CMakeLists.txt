# The agent: plain logic (prompt building: public, spacemind/agent/prompt.hpp, `spacemind prompt`
# uses it; the step runner for the three modes and the episode: private) and the component.
sm_component(NAME agent
  LOGIC src/prompt.cpp src/step.cpp src/episode.cpp
  LOGIC_LINKS PUBLIC sm_skills sm_tools sm_vlm_client sm_lidar sm_types_fast nlohmann_json::nlohmann_json PRIVATE sm_codec
  COMPONENT agent.cpp
  LINKS PUBLIC sm_core sm_skills sm_paths sm_evolution sm_record)
