# The gateway component (registered as gateway.Redis; linked whole-archive into spacemind).
add_library(sm_gateway STATIC src/gateway.cpp)
target_link_libraries(sm_gateway PUBLIC sm_core sm_redis sm_redis_contract)
sm_register_components(sm_gateway)
