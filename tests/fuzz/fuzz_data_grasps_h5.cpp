// Fuzz the grasps.h5 reader on mutated small HDF5 files (in memory, core
// driver): open, describe, read every sequence.
#include <vector>

#include "fuzz_common.hpp"
#include "graspml/data/grasp_store.hpp"

using namespace graspml::data;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::vector<char> image(reinterpret_cast<const char*>(data), reinterpret_cast<const char*>(data) + size);
  GRASPML_FUZZ_GUARD({
    GraspFileReader r = GraspFileReader::from_memory(std::move(image), "fuzz.h5");
    if (r.sequence_count() > 0) {
      auto all = r.read_sequences(0, r.sequence_count());
      for (const auto& g : all) g.validate(r.hand(), "fuzz");
    }
  });
  return 0;
}
