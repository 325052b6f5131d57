# Control: the safety limits, the execution model and the motion lifecycle as plain classes
# (private to the folder and its tests), and the component.
sm_component(NAME control
  LOGIC src/safety_limits.cpp src/execution_model.cpp src/motion_lifecycle.cpp
  LOGIC_LINKS PUBLIC sm_lidar sm_motion sm_tools
  COMPONENT control.cpp
  LINKS PUBLIC sm_tool_backend sm_lidar)
