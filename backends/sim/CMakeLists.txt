# Embedded simulator: a library (world, sensors, codecs; no I/O) and the sm-sim program (Redis).
find_package(embree 3 REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(PNG REQUIRED)
find_package(ZLIB REQUIRED)

find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBDEFLATE REQUIRED IMPORTED_TARGET libdeflate)

# The project's one PNG and base64 path (the Redis contract, perception, the model client, the stand-in).
add_library(sm_codec STATIC src/codec.cpp)
target_include_directories(sm_codec PUBLIC include)
target_link_libraries(sm_codec PRIVATE PNG::PNG ZLIB::ZLIB PkgConfig::LIBDEFLATE)
target_compile_options(sm_codec PRIVATE -O3)

add_library(sm_sim STATIC src/frames.cpp src/model.cpp src/renderer.cpp src/simulator.cpp src/contract.cpp)
target_include_directories(sm_sim PUBLIC include)
target_link_libraries(sm_sim PUBLIC sm_codec Eigen3::Eigen nlohmann_json::nlohmann_json PRIVATE embree Threads::Threads)
target_compile_options(sm_sim PRIVATE -O3)  # the per-pixel loops vectorize at -O3
target_compile_definitions(sm_sim PRIVATE SM_SIM_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data")

add_executable(sm-sim src/main.cpp)
target_link_libraries(sm-sim PRIVATE sm_sim sm_redis)
set_target_properties(sm-sim PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

add_executable(sm-sim-drive src/drive.cpp)
target_link_libraries(sm-sim-drive PRIVATE sm_sim sm_redis)
set_target_properties(sm-sim-drive PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
