# The stand-in model server: a rule-based pilot behind an OpenAI-compatible API, for tests and demos.
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
add_library(sm_standin STATIC src/pilot.cpp src/replies.cpp)
target_include_directories(sm_standin PUBLIC src PRIVATE ${OpenCV_INCLUDE_DIRS})
target_link_libraries(sm_standin PUBLIC nlohmann_json::nlohmann_json sm_vlm_client PRIVATE sm_codec ${OpenCV_LIBS})
add_executable(sm-vlm-standin src/main.cpp)
target_link_libraries(sm-vlm-standin PRIVATE sm_standin sm_codec sm_cli PkgConfig::HTTPLIB Threads::Threads)
set_target_properties(sm-vlm-standin PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
