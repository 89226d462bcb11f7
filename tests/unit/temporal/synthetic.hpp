#pragma once
// Small synthetic grasps for the temporal tests: a 2x2 pad and one joint.
// Every grasp starts without contact (zero taxels); pressure then ramps to a
// plateau that is high for stable grasps and low for unstable ones, so a
// classifier trained per thesis 4.3 (first sample unstable, last by outcome)
// separates them and its per-sample output switches on during the ramp.
#include <algorithm>
#include <span>
#include <string>
#include <vector>

#include "graspml/data/grasp_sequence.hpp"
#include "graspml/data/hand_spec.hpp"
#include "graspml/util/rng.hpp"

namespace graspml::test {

inline data::HandSpec tiny_hand() {
  return data::HandSpec::from_json(
      {{"name", "tiny"},
       {"sensors", {{{"name", "pad"}, {"rows", 2}, {"cols", 2}, {"full_scale", 100}, {"unit", "raw"}}}},
       {"joints", {{{"name", "opening"}, {"unit", "mm"}, {"lower", 0}, {"upper", 100}}}}},
      "tiny");
}

inline data::GraspSequence synthetic_grasp(const data::HandSpec& hand, int i, bool stable, int T, util::Rng& rng) {
  data::GraspSequence g = data::GraspSequence::for_hand(hand);
  g.id = "g" + std::to_string(i);
  g.label = stable ? data::Label::Stable : data::Label::Unstable;
  g.session = i % 2 ? "s1" : "s2";
  const int contact = T / 4, plateau = T / 2;
  const double top = stable ? 80.0 : 15.0;
  for (int t = 0; t < T; ++t) {
    double p = 0;
    if (t >= plateau)
      p = top;
    else if (t >= contact)
      p = top * double(t - contact + 1) / double(plateau - contact + 1);
    std::vector<float> f(4);
    for (auto& v : f) v = p > 0 ? static_cast<float>(p + rng.normal() * 2.0) : 0.0f;
    const float opening = static_cast<float>(60.0 - 30.0 * std::min(1.0, double(t) / plateau));
    g.push_sample(0.01 * t, {std::span<const float>(f)}, std::span<const float>(&opening, 1));
  }
  return g;
}

inline std::vector<data::GraspSequence> synthetic_grasps(const data::HandSpec& hand, int n, std::uint64_t seed) {
  util::Rng rng(seed);
  std::vector<data::GraspSequence> v;
  for (int i = 0; i < n; ++i) v.push_back(synthetic_grasp(hand, i, i % 2 == 0, 40 + (i % 5) * 4, rng));
  return v;
}

}  // namespace graspml::test
