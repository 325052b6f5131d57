find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs)
# Perception tools' logic (OpenCV, no DDS).
add_library(sm_perception_tools STATIC perception_tools.cpp)
target_include_directories(sm_perception_tools PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${OpenCV_INCLUDE_DIRS})
target_link_libraries(sm_perception_tools PUBLIC sm_tools sm_lidar opencv_core opencv_imgproc PRIVATE opencv_imgcodecs sm_codec)
sm_component(NAME perception
  COMPONENT perception.cpp
  LINKS PUBLIC sm_perception_tools sm_tool_backend PRIVATE sm_codec sm_paths)
