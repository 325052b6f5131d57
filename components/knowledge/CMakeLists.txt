add_library(sm_knowledge STATIC knowledge.cpp)
target_link_libraries(sm_knowledge PUBLIC sm_tool_backend PRIVATE sm_paths)
