#pragma once
// Small in-memory hands and sequences for the features tests.
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "graspml/data/grasp_sequence.hpp"
#include "graspml/data/hand_spec.hpp"
#include "graspml/util/rng.hpp"

namespace graspml::features::fixtures {

inline data::HandSpec small_hand() {
  data::HandSpec h;
  h.name = "test2";
  data::TactileSensorSpec a;
  a.name = "a";
  a.rows = 3;
  a.cols = 4;
  a.full_scale = 10;
  data::TactileSensorSpec b;
  b.name = "b";
  b.rows = 5;
  b.cols = 3;
  b.full_scale = 100;
  h.sensors = {a, b};
  h.joints = {{"j0", "rad", 0, 1}, {"j1", "rad", 0, 1}};
  return h;
}

/// Sequence with T samples; taxel values from a seeded generator in [0, full_scale].
inline data::GraspSequence random_sequence(const data::HandSpec& h, const std::string& id, int T, std::uint64_t seed,
                                           data::Label label) {
  util::Rng rng(seed);
  auto q = data::GraspSequence::for_hand(h);
  q.id = id;
  q.object = "obj" + std::to_string(seed % 3);
  q.object_class = "cls";
  q.strategy = seed % 2 ? "top" : "side";
  q.session = "s1";
  q.label = label;
  for (int t = 0; t < T; ++t) {
    std::vector<std::vector<float>> frames;
    for (const auto& s : h.sensors) {
      std::vector<float> f(static_cast<std::size_t>(s.taxel_count()));
      for (auto& v : f) v = static_cast<float>(std::floor(rng.uniform(0, s.full_scale)));
      frames.push_back(f);
    }
    std::vector<std::span<const float>> spans(frames.begin(), frames.end());
    std::vector<float> j(h.joints.size());
    for (auto& v : j) v = static_cast<float>(rng.uniform());
    q.push_sample(0.01 * t, spans, j);
  }
  return q;
}

inline nlohmann::json load_fixture(const std::string& name) {
  std::ifstream f(std::string(GRASPML_FIXTURES) + "/features/" + name);
  return nlohmann::json::parse(f);
}

}  // namespace graspml::features::fixtures
