# The VLM client: OpenAI-compatible chat completions over libcurl, tool-call recovery and checks,
# JSON-in-text helpers and the call trace. A library used by the agent, the skill gateway and
# evolution; no DDS.
find_package(CURL REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
add_library(sm_vlm STATIC src/vlm_client.cpp src/json_text.cpp src/image_fit.cpp)
target_include_directories(sm_vlm PUBLIC src)
target_link_libraries(sm_vlm PUBLIC nlohmann_json::nlohmann_json sm_tools_core PRIVATE CURL::libcurl sm_codec ${OpenCV_LIBS})
target_include_directories(sm_vlm PRIVATE ${OpenCV_INCLUDE_DIRS})
target_compile_definitions(sm_vlm PRIVATE SM_CONFIG_DIR="${CMAKE_SOURCE_DIR}/config")
set_source_files_properties(src/image_fit.cpp PROPERTIES COMPILE_OPTIONS -O3)  # the resize loops vectorise
