find_package(yaml-cpp REQUIRED)
# Skill files (SKILL.md), catalogues, the manifest, prompt assembly and routing rules: plain classes, no DDS.
add_library(sm_skills STATIC src/skill.cpp src/manifest.cpp src/router.cpp)
target_include_directories(sm_skills PUBLIC src)
target_link_libraries(sm_skills PUBLIC nlohmann_json::nlohmann_json sm_vlm PRIVATE yaml-cpp)
target_compile_definitions(sm_skills PRIVATE SM_CONFIG_DIR="${CMAKE_SOURCE_DIR}/config")

# The component (link WHOLE_ARCHIVE so it registers).
add_library(sm_skill_gateway STATIC skill_gateway.cpp)
target_link_libraries(sm_skill_gateway PUBLIC sm_core sm_skills sm_tools_core sm_vlm)
target_compile_definitions(sm_skill_gateway PRIVATE SM_SKILLS_DIR="${CMAKE_SOURCE_DIR}/skills")
