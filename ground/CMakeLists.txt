# Ground segment: Cyclone DDS (C API) programs and libraries using the idlc-generated types.
# What every ground program shares: readers and writers with explicit QoS, the IDL enums' names.
add_library(sm_ground_dds STATIC src/dds_entities.cpp src/enum_names.cpp)
target_include_directories(sm_ground_dds PUBLIC src)
target_link_libraries(sm_ground_dds PUBLIC sm_bus_names PRIVATE sm_types_cyclone)
# Cyclone's DDS Security plugins (Debian ships them outside the library path)
find_path(SM_CYCLONE_SECURITY_PLUGINS libdds_security_auth.so
          PATHS /usr/lib/${CMAKE_LIBRARY_ARCHITECTURE}/libddsc0debian /usr/lib/${CMAKE_LIBRARY_ARCHITECTURE} /usr/local/lib NO_DEFAULT_PATH)
if(NOT SM_CYCLONE_SECURITY_PLUGINS)
  set(SM_CYCLONE_SECURITY_PLUGINS /usr/lib/${CMAKE_LIBRARY_ARCHITECTURE}/libddsc0debian)
endif()
target_compile_definitions(sm_ground_dds PRIVATE SM_CYCLONE_SECURITY_PLUGINS="${SM_CYCLONE_SECURITY_PLUGINS}")

add_executable(sm-ground-listen src/listener.cpp)
target_link_libraries(sm-ground-listen PRIVATE sm_ground_dds sm_types_cyclone sm_cli)
set_target_properties(sm-ground-listen PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

# The episode follower of `spacemind run`: a ground observer of one episode.
add_library(sm_ground_follow STATIC src/episode_follower.cpp)
target_include_directories(sm_ground_follow PUBLIC include PRIVATE src)
target_link_libraries(sm_ground_follow PRIVATE sm_ground_dds sm_bus_names sm_types_cyclone)

# The IDL texts a recording embeds as its schemas (regenerated when an IDL file changes).
foreach(n Common Sensors Commands Agent Housekeeping)
  file(READ ${CMAKE_SOURCE_DIR}/idl/${n}.idl SM_IDL_${n})
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/idl/${n}.idl)
endforeach()
configure_file(src/idl_schema.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/idl_schema.cpp @ONLY)

# sm-ground: the console (web, commanding), the flight recorder (MCAP) and replay, on Cyclone DDS.
add_library(sm_ground STATIC src/topic_table.cpp src/capture.cpp src/recorder.cpp src/console_state.cpp src/console_views.cpp src/commander.cpp
  src/web_server.cpp src/replay.cpp ${CMAKE_CURRENT_BINARY_DIR}/idl_schema.cpp)
target_include_directories(sm_ground PUBLIC src)
target_link_libraries(sm_ground PUBLIC sm_mcap sm_bus_names nlohmann_json::nlohmann_json PRIVATE sm_ground_dds sm_types_cyclone sm_ground_web sm_codec sm_campaign sm_record
  PkgConfig::HTTPLIB Threads::Threads)
add_executable(sm-ground src/main.cpp)
target_link_libraries(sm-ground PRIVATE sm_ground sm_cli)
set_target_properties(sm-ground PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

# The web console of sm-ground (ground/web/): its page, script, styles and the uPlot charting library
# (npm package, pinned by ground/web/package-lock.json), embedded as byte arrays at build time so the
# program serves them without files or network (src/web_assets.hpp).
set(SM_WEB_DIR ${CMAKE_CURRENT_SOURCE_DIR}/web)
set(SM_UPLOT_DIST ${SM_WEB_DIR}/node_modules/uplot/dist)
if(NOT EXISTS ${SM_UPLOT_DIST}/uPlot.iife.min.js OR NOT EXISTS ${SM_UPLOT_DIST}/uPlot.min.css)
  message(FATAL_ERROR "The web console needs uPlot from npm (${SM_UPLOT_DIST} is missing): "
                      "run `npm ci --prefix ground/web` (scripts/build.sh does it).")
endif()
# url=file=media type (embed.cmake adds the charset to text types).
set(SM_WEB_ASSETS
  /index.html=${SM_WEB_DIR}/index.html=text/html
  /assets/console.js=${SM_WEB_DIR}/console.js=text/javascript
  /assets/console.css=${SM_WEB_DIR}/console.css=text/css
  /assets/uPlot.iife.min.js=${SM_UPLOT_DIST}/uPlot.iife.min.js=text/javascript
  /assets/uPlot.min.css=${SM_UPLOT_DIST}/uPlot.min.css=text/css)
set(SM_WEB_ASSET_FILES ${SM_WEB_ASSETS})
list(TRANSFORM SM_WEB_ASSET_FILES REPLACE "^[^=]+=(.+)=[^=]+$" "\\1")
add_custom_command(
  OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/web_assets.cpp
  COMMAND ${CMAKE_COMMAND} -DOUT=${CMAKE_CURRENT_BINARY_DIR}/web_assets.cpp "-DFILES=${SM_WEB_ASSETS}"
          -P ${SM_WEB_DIR}/embed.cmake
  DEPENDS ${SM_WEB_ASSET_FILES} ${SM_WEB_DIR}/embed.cmake
  COMMENT "Embedding the web console (ground/web) into web_assets.cpp"
  VERBATIM)
add_library(sm_ground_web STATIC ${CMAKE_CURRENT_BINARY_DIR}/web_assets.cpp)
target_include_directories(sm_ground_web PUBLIC src)
