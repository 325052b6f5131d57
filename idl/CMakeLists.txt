# IDL -> generated types, at build time.
#   flight: fastddsgen (C++) into gen/fast/smtypes/      -> target sm_types_fast
#   ground: idlc (C99) into gen/cyclone/smtypes_c/        -> target sm_types_cyclone
# Both generators write <Name>.h, so their outputs live in separate folders.
# fastddsgen runs without -typeobject: type objects break Cyclone discovery silently.
# Ros2: ROS 2 message types under their own module-qualified names (gateway_ros2).
set(SM_IDL_FILES Common Sensors Commands Agent Housekeeping Ros2)

find_program(FASTDDSGEN fastddsgen REQUIRED)
find_program(IDLC idlc REQUIRED)
find_program(JAVA java)
if(NOT JAVA)
  message(FATAL_ERROR "fastddsgen needs a Java runtime: apt-get install default-jre-headless (scripts/install-deps.sh)")
endif()

set(FAST_OUT ${CMAKE_CURRENT_BINARY_DIR}/gen/fast/smtypes)
set(CYC_OUT ${CMAKE_CURRENT_BINARY_DIR}/gen/cyclone/smtypes_c)
set(ALL_IDL "")
foreach(n ${SM_IDL_FILES})
  list(APPEND ALL_IDL ${CMAKE_CURRENT_SOURCE_DIR}/${n}.idl)
endforeach()

set(FAST_SRCS "")
set(FAST_OUTPUTS "")
set(CYC_SRCS "")
foreach(n ${SM_IDL_FILES})
  list(APPEND FAST_OUTPUTS ${FAST_OUT}/${n}.cxx ${FAST_OUT}/${n}.h ${FAST_OUT}/${n}PubSubTypes.cxx ${FAST_OUT}/${n}PubSubTypes.h)
endforeach()
# One fastddsgen run for all files: one JVM start, and no concurrent runs (parallel runs that
# include Common.idl were seen to read it as empty).
add_custom_command(
  OUTPUT ${FAST_OUTPUTS}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${FAST_OUT}
  COMMAND ${FASTDDSGEN} -replace -d ${FAST_OUT} -I ${CMAKE_CURRENT_SOURCE_DIR} ${ALL_IDL}
  DEPENDS ${ALL_IDL}
  COMMENT "fastddsgen (all IDL files)"
  VERBATIM)
foreach(n ${SM_IDL_FILES})
  set(idl ${CMAKE_CURRENT_SOURCE_DIR}/${n}.idl)
  add_custom_command(
    OUTPUT ${CYC_OUT}/${n}.c ${CYC_OUT}/${n}.h
    COMMAND ${CMAKE_COMMAND} -E make_directory ${CYC_OUT}
    COMMAND ${IDLC} -I ${CMAKE_CURRENT_SOURCE_DIR} -o ${CYC_OUT} ${idl}
    DEPENDS ${ALL_IDL}
    COMMENT "idlc ${n}.idl"
    VERBATIM)
  list(APPEND FAST_SRCS ${FAST_OUT}/${n}.cxx ${FAST_OUT}/${n}PubSubTypes.cxx)
  list(APPEND CYC_SRCS ${CYC_OUT}/${n}.c)
endforeach()

add_library(sm_types_fast STATIC ${FAST_SRCS})
target_include_directories(sm_types_fast PUBLIC ${CMAKE_CURRENT_BINARY_DIR}/gen/fast)
target_link_libraries(sm_types_fast PUBLIC fastcdr fastrtps)
target_compile_options(sm_types_fast PRIVATE -w)
set_target_properties(sm_types_fast PROPERTIES POSITION_INDEPENDENT_CODE ON)

add_library(sm_types_cyclone STATIC ${CYC_SRCS})
target_include_directories(sm_types_cyclone PUBLIC ${CMAKE_CURRENT_BINARY_DIR}/gen/cyclone)
target_link_libraries(sm_types_cyclone PUBLIC CycloneDDS::ddsc)
target_compile_options(sm_types_cyclone PRIVATE -w)
