// Fuzz the JSON Lines reader of `grasp-ml ingest` (sample and sequence lines).
#include <sstream>

#include "fuzz_common.hpp"
#include "graspml/data/ingest.hpp"

using namespace graspml::data;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const HandSpec hand = [] {
    HandSpec h;
    h.name = "fuzz";
    h.sensors = {{"left", 2, 2, 4095, "raw12", ""}, {"pad", 2, 3, 10, "N", ""}};
    h.sensors[1].layout = {{0, 0}, {1, 2}, {0, 2}};  // an electrode sensor too
    h.joints = {{"opening", "mm", 0, 110}, {"wrist", "rad", -1, 1}};
    return h;
  }();
  static const IngestMapping mapping;
  std::istringstream in(std::string(reinterpret_cast<const char*>(data), size));
  GRASPML_FUZZ_GUARD(ingest_stream(in, "fuzz.jsonl", InputFormat::JsonLines, hand, mapping, "s",
                                   [](GraspSequence&& g) { g.validate(hand, "fuzz"); }));
  return 0;
}
