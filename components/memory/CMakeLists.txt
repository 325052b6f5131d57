# Episode memory: plain logic (sm_memory_logic) and the component (sm_memory, WHOLE_ARCHIVE).
add_library(sm_memory_logic STATIC src/memory.cpp)
target_include_directories(sm_memory_logic PUBLIC src)
target_link_libraries(sm_memory_logic PUBLIC nlohmann_json::nlohmann_json)
add_library(sm_memory STATIC memory_component.cpp)
target_link_libraries(sm_memory PUBLIC sm_core sm_memory_logic sm_vlm_client PRIVATE sm_paths sm_record)
