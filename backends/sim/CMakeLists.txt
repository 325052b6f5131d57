# Embedded simulator: a library (world, sensors; no I/O) and the sm-sim program (Redis contract).
find_package(embree 3 REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(assimp REQUIRED)  # the NASA FBX meshes (--mesh-dir)

add_library(sm_sim STATIC src/frames.cpp src/mesh_loader.cpp src/model.cpp src/renderer.cpp src/simulator.cpp)
target_include_directories(sm_sim PUBLIC include)
target_link_libraries(sm_sim PUBLIC sm_redis_contract Eigen3::Eigen nlohmann_json::nlohmann_json PRIVATE sm_paths embree assimp::assimp Threads::Threads)
target_compile_options(sm_sim PRIVATE -O3)  # the per-pixel loops vectorize at -O3

add_executable(sm-sim src/main.cpp src/agv_drive.cpp src/scene.cpp)
target_link_libraries(sm-sim PRIVATE sm_sim sm_redis sm_redis_contract sm_codec sm_cli sm_paths sm_motion sm_record sm_protocol)
set_target_properties(sm-sim PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

add_executable(sm-sim-drive src/drive.cpp)
target_link_libraries(sm-sim-drive PRIVATE sm_sim sm_redis sm_redis_contract sm_codec sm_cli)
set_target_properties(sm-sim-drive PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
