# Control: the safety limits and the delta-v ledger as plain classes (sm_control_logic), and the
# component (sm_control, WHOLE_ARCHIVE).
add_library(sm_control_logic STATIC src/safety_limits.cpp src/execution_model.cpp src/motion_lifecycle.cpp)
target_include_directories(sm_control_logic PUBLIC src)
target_link_libraries(sm_control_logic PUBLIC sm_lidar sm_motion sm_tools)
add_library(sm_control STATIC control.cpp)
target_link_libraries(sm_control PUBLIC sm_tool_backend sm_control_logic sm_lidar)
