#pragma once
// Synthetic grasps for the drift tests: each sequence starts before contact
// (pre-contact frames = the session offset + small noise), then a load image
// steps in at sample `contact` and stays. A session's sensor model is x -> g x + o.
#include <cmath>
#include <string>
#include <vector>

#include "graspml/data/grasp_sequence.hpp"
#include "graspml/data/hand_spec.hpp"
#include "graspml/util/rng.hpp"

namespace graspml::drift::fixtures {

inline data::HandSpec hand() {
  data::HandSpec h;
  h.name = "drift-test";
  data::TactileSensorSpec a;
  a.name = "a";
  a.rows = 4;
  a.cols = 3;
  a.full_scale = 1000;
  data::TactileSensorSpec b;
  b.name = "b";
  b.rows = 3;
  b.cols = 3;
  b.full_scale = 1000;
  h.sensors = {a, b};
  h.joints = {{"j0", "rad", 0, 1}};
  return h;
}

/// One session of n grasps from `seed`; the raw "true" load is the same for
/// the same seed, the sensor maps it to g * load + o (every taxel, also unloaded).
/// With noise = false the pre-contact frames are exactly o.
inline std::vector<data::GraspSequence> session(const data::HandSpec& h, int n, std::uint64_t seed, double g, double o,
                                                const std::string& name, bool noise = false, int T = 20,
                                                int contact = 5) {
  std::vector<data::GraspSequence> out;
  util::Rng rng(seed);
  for (int i = 0; i < n; ++i) {
    auto q = data::GraspSequence::for_hand(h);
    q.id = name + "-" + std::to_string(i);
    q.session = name;
    const bool stable = rng.uniform() < 0.5;
    q.label = stable ? data::Label::Stable : data::Label::Unstable;
    // Per grasp a load level and a centre row: stable grasps press harder.
    const double level = (stable ? 300 : 150) + 100 * rng.uniform();
    const double centre = rng.uniform(0, 3);
    for (int t = 0; t < T; ++t) {
      std::vector<std::vector<float>> frames;
      for (const auto& s : h.sensors) {
        std::vector<float> f(static_cast<std::size_t>(s.taxel_count()));
        for (int r = 0; r < s.rows; ++r)
          for (int c = 0; c < s.cols; ++c) {
            double load = 0;
            if (t >= contact) load = level * std::exp(-0.5 * (r - centre) * (r - centre)) * (1 + 0.1 * c);
            double v = g * load + o;
            if (noise) v += rng.normal(0, 1.0);
            f[static_cast<std::size_t>(r * s.cols + c)] = static_cast<float>(v);
          }
        frames.push_back(f);
      }
      std::vector<std::span<const float>> spans(frames.begin(), frames.end());
      const float j = static_cast<float>(stable ? 0.8 : 0.5);
      q.push_sample(0.01 * t, spans, std::span<const float>(&j, 1));
    }
    out.push_back(std::move(q));
  }
  return out;
}

}  // namespace graspml::drift::fixtures
