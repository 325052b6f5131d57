# evolution.Evolution: reflection, gate and store (libs/evolution) as a component.
sm_component(NAME evolution
  COMPONENT evolution.cpp
  TARGET sm_evolution_component
  LINKS PUBLIC sm_core sm_evolution sm_skills sm_tools sm_vlm_client sm_types_fast PRIVATE sm_paths)
