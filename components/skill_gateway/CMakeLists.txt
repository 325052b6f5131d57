find_package(yaml-cpp REQUIRED)
# Skill files (SKILL.md) and catalogues: plain classes, no DDS.
add_library(sm_skills STATIC src/skill.cpp)
target_include_directories(sm_skills PUBLIC src)
target_link_libraries(sm_skills PRIVATE yaml-cpp)
