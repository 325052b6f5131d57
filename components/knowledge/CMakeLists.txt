# knowledge.Knowledge: the mission knowledge tool.
sm_component(NAME knowledge
  COMPONENT knowledge.cpp
  LINKS PUBLIC sm_tool_backend PRIVATE sm_paths)
