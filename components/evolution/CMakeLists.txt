# evolution.Evolution: reflection, gate and store (libs/evolution) as a component (WHOLE_ARCHIVE).
add_library(sm_evolution_component STATIC evolution.cpp)
target_link_libraries(sm_evolution_component PUBLIC sm_core sm_evolution sm_skills sm_tools sm_vlm_client sm_types_fast PRIVATE sm_paths)
