# Episode memory: plain logic (private to the folder and its tests) and the component.
sm_component(NAME memory
  LOGIC src/memory.cpp
  LOGIC_LINKS PUBLIC nlohmann_json::nlohmann_json
  COMPONENT memory_component.cpp
  LINKS PUBLIC sm_core sm_vlm_client PRIVATE sm_paths sm_record)
