// Fuzz the ROS bag reader of `grasp-ml ingest` (records, bz2/lz4 chunks,
// message deserialisers, grasp boundaries, labels, alignment) with two
// mappings: TactileState topics with event and label topics, and a
// schunk_sdh/TactileSensor topic with the gap rule. Seeds: bags written by
// python3-rosbag (tests/fuzz/make_rosbag_seeds.py).
#include <sstream>

#include "fuzz_common.hpp"
#include "graspml/data/rosbag.hpp"

using namespace graspml::data;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const HandSpec hand = [] {
    HandSpec h;
    h.name = "fuzz";
    h.sensors = {{"left", 2, 2, 4095, "raw12", ""}, {"right", 2, 2, 4095, "raw12", ""}};
    h.joints = {{"opening", "mm", 0, 110}};
    return h;
  }();
  static const rosbag::RosbagMapping by_events = rosbag::RosbagMapping::from_json(
      nlohmann::json::parse(R"({
        "tactile": [{"topic": "/tac", "sensors": {"left": "l"}}, {"topic": "/tac_r", "sensors": {"right": "r"}}],
        "joints": {"topic": "/js", "names": {"opening": "w"}, "scale": {"opening": 1000}},
        "align": {"method": "nearest", "max_skew": 0.05},
        "grasps": {"topic": "/ev"}, "labels": {"topic": "/lab"}})"),
      "fuzz mapping A");
  static const rosbag::RosbagMapping by_gap = rosbag::RosbagMapping::from_json(
      nlohmann::json::parse(R"({
        "tactile": [{"topic": "/dsa", "sensors": {"left": 1, "right": 0}}],
        "joints": {"topic": "/js", "names": {"opening": "w"}},
        "time": "bag", "align": {"on_missing": "drop"},
        "grasps": {"gap": 0.2, "min_frames": 2}, "check_md5": false})"),
      "fuzz mapping B");
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  for (const auto* m : {&by_events, &by_gap}) {
    std::istringstream in(bytes);
    GRASPML_FUZZ_GUARD(rosbag::ingest_rosbag(in, "fuzz.bag", hand, *m, "s", [](GraspSequence&& g) {
      g.validate(hand, "fuzz");  // whatever the reader emits must be a valid sequence
    }));
  }
  return 0;
}
