find_package(GTest REQUIRED)
include(GoogleTest)

# Unit tests: tests/unit/<module>/*.cpp -> unit_<module>, one executable per
# module so that each module's tests build and run on their own.
add_subdirectory(unit)

# CLI tests: every tests/cli/test_*.py runs the real binary (unittest, Debian's
# /usr/bin/python3 so that h5py and numpy are found).
file(GLOB GRASPML_CLI_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_*.py)
foreach(t IN LISTS GRASPML_CLI_TESTS)
  get_filename_component(n ${t} NAME_WE)
  string(REPLACE "test_" "" n ${n})
  add_test(NAME cli.${n} COMMAND /usr/bin/python3 ${t} -v)
  set_tests_properties(cli.${n} PROPERTIES LABELS "cli" TIMEOUT 600
    ENVIRONMENT "GRASPML_BIN=$<TARGET_FILE:grasp-ml>;GRASPML_SOURCE_DIR=${PROJECT_SOURCE_DIR};GRASPML_CONFIG_DIR=${PROJECT_SOURCE_DIR}/configs")
endforeach()

if(GRASPML_FUZZ)
  add_subdirectory(fuzz)
endif()
