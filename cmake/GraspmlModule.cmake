# graspml_module(NAME <module> [DEPS <targets...>])
# One static library per lib/graspml/<module>, so that a change in one module
# rebuilds only that module and the things that depend on it, and a test of one
# module links only what it needs (module dependencies: ARCHITECTURE.md).
function(graspml_module name)
  cmake_parse_arguments(M "" "" "DEPS" ${ARGN})
  file(GLOB _srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
  if(_srcs)
    add_library(graspml_${name} STATIC ${_srcs})
    set(_scope PUBLIC)
    set_target_properties(graspml_${name} PROPERTIES POSITION_INDEPENDENT_CODE ON)
  else()
    # A module with headers only (or one still being written).
    add_library(graspml_${name} INTERFACE)
    set(_scope INTERFACE)
  endif()
  target_include_directories(graspml_${name} ${_scope} ${PROJECT_SOURCE_DIR}/lib ${PROJECT_BINARY_DIR}/generated)
  target_link_libraries(graspml_${name} ${_scope} ${M_DEPS})
  add_library(graspml::${name} ALIAS graspml_${name})
endfunction()

# graspml_unit_test(<module> [DEPS <targets...>]): tests/unit/<module>/*.cpp -> unit_<module>
function(graspml_unit_test name)
  cmake_parse_arguments(T "" "" "DEPS" ${ARGN})
  file(GLOB _srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${name}/*.cpp)
  if(NOT _srcs)
    return()
  endif()
  add_executable(unit_${name} ${_srcs})
  target_link_libraries(unit_${name} PRIVATE graspml::${name} ${T_DEPS} GTest::gtest GTest::gtest_main)
  target_compile_definitions(unit_${name} PRIVATE
    GRASPML_SOURCE_DIR="${PROJECT_SOURCE_DIR}" GRASPML_FIXTURES="${PROJECT_SOURCE_DIR}/tests/fixtures")
  gtest_discover_tests(unit_${name} TEST_PREFIX "unit.${name}." DISCOVERY_TIMEOUT 60
    PROPERTIES LABELS "unit;${name}")
endfunction()
