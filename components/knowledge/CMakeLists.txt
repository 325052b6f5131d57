# knowledge.Knowledge: the mission knowledge tool.
sm_component(NAME knowledge
  LOGIC src/knowledge_text.cpp
  LOGIC_LINKS PUBLIC nlohmann_json::nlohmann_json
  COMPONENT knowledge.cpp
  LINKS PUBLIC sm_tool_backend PRIVATE sm_paths)
