# Redis client shared by the gateway and the simulator.
add_library(sm_redis STATIC src/redis_client.cpp)
target_include_directories(sm_redis PUBLIC src)
target_link_libraries(sm_redis PUBLIC PkgConfig::HIREDIS)
