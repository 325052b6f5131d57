add_library(sm_control STATIC control.cpp)
target_link_libraries(sm_control PUBLIC sm_tool_backend)
