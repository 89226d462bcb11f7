cmake_minimum_required(VERSION 3.22)
project(grasp-ml VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "" FORCE)
endif()

option(GRASPML_SANITIZE "Build with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
option(GRASPML_FUZZ "Build libFuzzer targets (needs clang)" OFF)
option(GRASPML_BUILD_TESTS "Build unit tests" ON)
option(GRASPML_BUILD_BENCH "Build benchmarks" ON)

if(GRASPML_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
if(GRASPML_FUZZ)
  # Instrument everything for coverage so libFuzzer can guide mutations; the
  # unit and CLI tests of the same build run under the sanitizers too (one
  # build serves both passes of scripts/test.sh).
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "GRASPML_FUZZ needs clang (CC=clang CXX=clang++)")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link)
  if(NOT GRASPML_SANITIZE)
    add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
    add_link_options(-fsanitize=address,undefined)
  endif()
endif()

add_compile_options(-Wall -Wextra -Wno-unused-parameter)

find_package(Threads REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(HDF5 REQUIRED COMPONENTS C)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs ml)
find_library(LIBSVM_LIBRARY NAMES svm REQUIRED)
find_path(LIBSVM_INCLUDE_DIR NAMES libsvm/svm.h REQUIRED)

include(GNUInstallDirs)
include(cmake/GraspmlModule.cmake)

add_subdirectory(lib/graspml)
add_subdirectory(apps/grasp-ml)
add_subdirectory(tools)

if(GRASPML_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(GRASPML_BUILD_BENCH AND NOT GRASPML_FUZZ)
  add_subdirectory(bench)
endif()
