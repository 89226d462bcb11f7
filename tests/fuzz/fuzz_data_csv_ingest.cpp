// Fuzz the long and wide CSV readers of `grasp-ml ingest` (hand: WRT-102 spec
// built in, so the target needs no files).
#include <sstream>

#include "fuzz_common.hpp"
#include "graspml/data/ingest.hpp"

using namespace graspml::data;

static HandSpec tiny_hand() {
  HandSpec h;
  h.name = "fuzz";
  h.sensors = {{"left", 2, 2, 4095, "raw12", ""}, {"right", 2, 2, 4095, "raw12", ""}};
  h.joints = {{"opening", "mm", 0, 110}};
  return h;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const HandSpec hand = tiny_hand();
  static const IngestMapping mapping;
  const std::string text(reinterpret_cast<const char*>(data), size);
  for (InputFormat fmt : {InputFormat::CsvLong, InputFormat::CsvWide}) {
    std::istringstream in(text);
    GRASPML_FUZZ_GUARD(ingest_stream(in, "fuzz.csv", fmt, hand, mapping, "s", [](GraspSequence&& g) {
      g.validate(hand, "fuzz");  // whatever the reader emits must be a valid sequence
    }));
  }
  return 0;
}
