# How a component is declared in the build: its plain logic, its DDS wiring, and the tests that
# look inside it. One function per job, so that no list of components is kept by hand.
#
#   sm_component(NAME <folder>                      components/<folder>, or the current folder
#                [LOGIC <sources>...]               the plain logic (no DDS): LOGIC_TARGET, default
#                [LOGIC_TARGET <name>]                sm_<NAME>_logic. Its headers in src/ are private
#                [LOGIC_LINKS <PUBLIC|PRIVATE libs>...] to the folder (and its white-box tests); the
#                                                   ones others may use are in include/spacemind/...
#                COMPONENT <sources>...             the component(s), registered by name: TARGET,
#                [TARGET <name>]                      default sm_<NAME>, linked WHOLE_ARCHIVE by the
#                [LINKS <PUBLIC|PRIVATE libs>...])     programs that host components
#   sm_register_components(<target>)               a library that registers component types and is
#                                                   declared by hand (the core's health and demo types)
#   sm_link_components(<target>)                   link every registered component library, whole
#   sm_white_box(<test target> <folder>...)        a test of a component's private logic headers
set_property(GLOBAL PROPERTY SM_COMPONENT_LIBS "")

function(sm_register_components target)
  set_property(GLOBAL APPEND PROPERTY SM_COMPONENT_LIBS ${target})
endfunction()

function(sm_component)
  cmake_parse_arguments(C "" "NAME;LOGIC_TARGET;TARGET" "LOGIC;LOGIC_LINKS;COMPONENT;LINKS" ${ARGN})
  if(NOT C_NAME OR NOT C_COMPONENT)
    message(FATAL_ERROR "sm_component needs NAME and COMPONENT")
  endif()
  set(dir ${CMAKE_CURRENT_SOURCE_DIR})
  set(logic ${C_LOGIC_TARGET})
  if(NOT logic)
    set(logic sm_${C_NAME}_logic)
  endif()
  set(target ${C_TARGET})
  if(NOT target)
    set(target sm_${C_NAME})
  endif()
  if(C_LOGIC)
    add_library(${logic} STATIC ${C_LOGIC})
    target_include_directories(${logic} PRIVATE ${dir}/src)
    if(EXISTS ${dir}/include)
      target_include_directories(${logic} PUBLIC ${dir}/include)
    endif()
    if(C_LOGIC_LINKS)
      target_link_libraries(${logic} ${C_LOGIC_LINKS})
    endif()
  endif()
  add_library(${target} STATIC ${C_COMPONENT})
  target_include_directories(${target} PRIVATE ${dir}/src)
  if(C_LOGIC)
    target_link_libraries(${target} PUBLIC ${logic})
  endif()
  if(C_LINKS)
    target_link_libraries(${target} ${C_LINKS})
  endif()
  sm_register_components(${target})
endfunction()

function(sm_link_components target)
  get_property(libs GLOBAL PROPERTY SM_COMPONENT_LIBS)
  list(JOIN libs "," joined)
  target_link_libraries(${target} PRIVATE "$<LINK_LIBRARY:WHOLE_ARCHIVE,${joined}>")
endfunction()

function(sm_white_box target)
  foreach(folder ${ARGN})
    target_include_directories(${target} PRIVATE ${PROJECT_SOURCE_DIR}/components/${folder}/src)
  endforeach()
endfunction()

# sm_test_suite(<target> LABEL unit|component|system|fault TIMEOUT <s> [SERIAL]
#               SOURCES <files>... [LINKS <libs>...] [DEPENDS <programs>...] [WHITE_BOX <components>...]
#               [DEFINES <definitions>...])
# One gtest executable: it links the helper set (tests/support) and gtest, waits for the programs it
# starts (DEPENDS), may read components' private headers (WHITE_BOX), and every test in it gets the
# label and timeout (SERIAL: never two at once: /dev/shm comparisons, timing, tmpfs mounts).
function(sm_test_suite target)
  cmake_parse_arguments(T "SERIAL" "LABEL;TIMEOUT" "SOURCES;LINKS;DEPENDS;WHITE_BOX;DEFINES" ${ARGN})
  if(NOT T_LABEL OR NOT T_TIMEOUT OR NOT T_SOURCES)
    message(FATAL_ERROR "sm_test_suite(${target}) needs LABEL, TIMEOUT and SOURCES")
  endif()
  if(NOT SPACEMIND_BUILD_SYSTEM_TESTS AND T_LABEL MATCHES "^(system|fault)$")
    return()
  endif()
  add_executable(${target} ${T_SOURCES})
  target_include_directories(${target} PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)
  target_link_libraries(${target} PRIVATE sm_test_support ${T_LINKS} GTest::gtest_main)
  if(T_DEPENDS)
    add_dependencies(${target} ${T_DEPENDS})
  endif()
  if(T_WHITE_BOX)
    sm_white_box(${target} ${T_WHITE_BOX})
  endif()
  if(T_DEFINES)
    target_compile_definitions(${target} PRIVATE ${T_DEFINES})
  endif()
  set(props LABELS ${T_LABEL} TIMEOUT ${T_TIMEOUT})
  if(T_SERIAL)
    list(APPEND props RUN_SERIAL TRUE)
  endif()
  gtest_discover_tests(${target} DISCOVERY_TIMEOUT 30 PROPERTIES ${props})
endfunction()
