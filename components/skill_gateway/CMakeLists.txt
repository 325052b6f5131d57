# Routing rules (plain logic, no DDS): the routing prompt, the validation of the model's answer and
# the fallback to the task's declared skills. They live here and only here.
add_library(sm_skill_router STATIC src/router.cpp)
target_include_directories(sm_skill_router PUBLIC src)
target_link_libraries(sm_skill_router PUBLIC sm_skills nlohmann_json::nlohmann_json PRIVATE sm_vlm_client)

# The component (link WHOLE_ARCHIVE so it registers).
add_library(sm_skill_gateway STATIC skill_gateway.cpp)
target_link_libraries(sm_skill_gateway PUBLIC sm_core sm_skill_router sm_skills sm_tools sm_vlm_client sm_paths)
