# The ROS 2 adapter (registered as gateway.Ros2; linked whole-archive into spacemind): its plain
# translation and timing logic (no DDS), and the component around it.
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs)
add_library(sm_gateway_ros2_logic STATIC src/ros2_conversion.cpp src/leg_executor.cpp)
target_include_directories(sm_gateway_ros2_logic PUBLIC src PRIVATE ${OpenCV_INCLUDE_DIRS})
target_link_libraries(sm_gateway_ros2_logic PRIVATE sm_codec opencv_core opencv_imgproc opencv_imgcodecs PUBLIC sm_motion Threads::Threads)
add_library(sm_gateway_ros2 STATIC src/gateway_ros2.cpp src/lab_executor.cpp src/leg_driven.cpp)
target_link_libraries(sm_gateway_ros2 PUBLIC sm_core sm_gateway_ros2_logic PRIVATE sm_redis sm_redis_contract)
sm_register_components(sm_gateway_ros2)
