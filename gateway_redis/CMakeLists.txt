# Redis client shared by the gateway and the simulator.
add_library(sm_redis STATIC src/redis_client.cpp)
target_include_directories(sm_redis PUBLIC src)
target_link_libraries(sm_redis PUBLIC PkgConfig::HIREDIS)

# The gateway component (registered as gateway.Redis; linked whole-archive into spacemind).
add_library(sm_gateway STATIC src/gateway.cpp)
target_link_libraries(sm_gateway PUBLIC sm_core sm_redis sm_sim)
