find_package(yaml-cpp REQUIRED)
# Skill files (SKILL.md), catalogues, the manifest and prompt assembly: plain classes, no DDS.
add_library(sm_skills STATIC src/skill.cpp src/manifest.cpp)
target_include_directories(sm_skills PUBLIC src)
target_link_libraries(sm_skills PUBLIC nlohmann_json::nlohmann_json PRIVATE yaml-cpp)
target_compile_definitions(sm_skills PRIVATE SM_CONFIG_DIR="${CMAKE_SOURCE_DIR}/config")
