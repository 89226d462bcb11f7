# libFuzzer targets, one per reader (issue 13). Built only with
# -DGRASPML_FUZZ=ON and clang. fuzz_<module>_<reader>.cpp links graspml::<module>;
# a target whose module is not in the build is skipped. Seed corpora live in
# corpus/<target>/ and are run by scripts/fuzz.sh.
file(GLOB _fuzz_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_*.cpp)
foreach(src IN LISTS _fuzz_sources)
  get_filename_component(name ${src} NAME_WE)
  string(REGEX REPLACE "^fuzz_([a-z]+)_.*$" "\\1" module ${name})
  if(NOT module IN_LIST GRASPML_PRESENT_MODULES)
    continue()
  endif()
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE graspml::${module})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  target_compile_definitions(${name} PRIVATE GRASPML_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endforeach()
