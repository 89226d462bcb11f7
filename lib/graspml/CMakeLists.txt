configure_file(${CMAKE_CURRENT_SOURCE_DIR}/version.hpp.in ${PROJECT_BINARY_DIR}/generated/graspml/version.hpp @ONLY)

# Modules in dependency order (ARCHITECTURE.md): a module only links modules above it.
# Each folder has its own CMakeLists.txt calling graspml_module(); folders not yet
# written are skipped.
set(GRASPML_MODULES util data features learn eval drift temporal gp plan hw sim action)
# GRASPML_ONLY_MODULES="util;data" builds a subset (for working on one module
# while others are broken or slow to build).
set(GRASPML_ONLY_MODULES "" CACHE STRING "build only these modules (empty: all)")
set(GRASPML_PRESENT_MODULES "")
foreach(m IN LISTS GRASPML_MODULES)
  if(GRASPML_ONLY_MODULES AND NOT m IN_LIST GRASPML_ONLY_MODULES)
    continue()
  endif()
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${m}/CMakeLists.txt)
    add_subdirectory(${m})
    list(APPEND GRASPML_PRESENT_MODULES ${m})
  endif()
endforeach()
set(GRASPML_PRESENT_MODULES ${GRASPML_PRESENT_MODULES} PARENT_SCOPE)

# libgraspml: everything, for other C++ programs and for the grasp-ml executable.
add_library(graspml INTERFACE)
foreach(m IN LISTS GRASPML_PRESENT_MODULES)
  target_link_libraries(graspml INTERFACE graspml::${m})
endforeach()
add_library(graspml::graspml ALIAS graspml)
