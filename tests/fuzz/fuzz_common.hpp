#pragma once
// Shared by the fuzz targets: the contract every reader must keep on any
// input is "return normally or throw graspml::Error" — never crash, hang,
// leak, hit undefined behaviour or throw anything else.
#include <cstdlib>
#include <exception>
#include <iostream>

#include "graspml/util/error.hpp"

// Readers refuse allocations above GRASPML_MAX_LOAD_BYTES (util/memory.hpp);
// under the fuzzer that limit must sit below libFuzzer's own malloc limit
// (-rss_limit_mb=2048 in scripts/fuzz.sh) so a file declaring huge arrays is
// the reader's clear error, not a fuzzer out-of-memory report.
// The HDF5 preflight (data/hdf5_preflight.hpp) must give up on a looping
// libhdf5 well inside libFuzzer's -timeout=10 (scripts/fuzz.sh).
extern "C" int LLVMFuzzerInitialize(int*, char***) {
  setenv("GRASPML_MAX_LOAD_BYTES", "268435456", 0);
  setenv("GRASPML_HDF5_PREFLIGHT_TIMEOUT", "0.5", 0);
  return 0;
}

#define GRASPML_FUZZ_GUARD(body)                                                        \
  try {                                                                                 \
    body;                                                                               \
  } catch (const graspml::Error&) {                                                     \
  } catch (const std::exception& e) {                                                   \
    std::cerr << "reader threw a non-grasp-ml exception: " << e.what() << std::endl;    \
    std::abort();                                                                       \
  }
