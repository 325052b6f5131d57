# Routing rules (plain logic, no DDS): the routing prompt, the validation of the model's answer and
# the fallback to the task's declared skills; they live here and only here (public:
# spacemind/skill_gateway/router.hpp, which `spacemind prompt` uses). And the component.
sm_component(NAME skill_gateway
  LOGIC src/router.cpp
  LOGIC_TARGET sm_skill_router
  LOGIC_LINKS PUBLIC sm_skills nlohmann_json::nlohmann_json PRIVATE sm_vlm_client
  COMPONENT skill_gateway.cpp
  LINKS PUBLIC sm_core sm_skills sm_tools sm_vlm_client sm_paths)
