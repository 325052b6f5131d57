add_library(sm_knowledge STATIC knowledge.cpp)
target_link_libraries(sm_knowledge PUBLIC sm_tool_backend)
target_compile_definitions(sm_knowledge PRIVATE SM_KNOWLEDGE_DIR="${CMAKE_SOURCE_DIR}/config/knowledge")
