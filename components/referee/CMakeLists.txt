# The referee: its pure verdict (private to the folder and its tests) and the component.
sm_component(NAME referee
  LOGIC src/referee.cpp
  LOGIC_LINKS PUBLIC nlohmann_json::nlohmann_json sm_protocol
  COMPONENT referee_component.cpp
  LINKS PUBLIC sm_core sm_vlm_client sm_paths sm_lidar sm_record sm_protocol)
