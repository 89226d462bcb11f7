#pragma once
// Shared by the fuzz targets: the contract every reader must keep on any
// input is "return normally or throw graspml::Error" — never crash, hang,
// leak, hit undefined behaviour or throw anything else.
#include <cstdlib>
#include <exception>
#include <iostream>

#include "graspml/util/error.hpp"

#define GRASPML_FUZZ_GUARD(body)                                                        \
  try {                                                                                 \
    body;                                                                               \
  } catch (const graspml::Error&) {                                                     \
  } catch (const std::exception& e) {                                                   \
    std::cerr << "reader threw a non-grasp-ml exception: " << e.what() << std::endl;    \
    std::abort();                                                                       \
  }
