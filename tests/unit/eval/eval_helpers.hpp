#pragma once
// Synthetic features.h5 files for the eval tests: two weakly separable classes
// (unbalanced on purpose), group columns object / strategy / session.
#include <cstdlib>
#include <filesystem>
#include <string>

#include "graspml/data/hand_spec.hpp"
#include "graspml/features/feature_table.hpp"
#include "graspml/util/rng.hpp"

namespace graspml::eval::testing {

inline void use_source_configs() { setenv("GRASPML_CONFIG_DIR", GRASPML_SOURCE_DIR "/configs", 1); }

inline data::HandSpec tiny_hand(const std::string& name = "tiny") {
  data::HandSpec h;
  h.name = name;
  data::TactileSensorSpec a;
  a.name = name == "tiny" ? "pad" : "pad_" + name;  // another hand has another sensor
  a.rows = 3;
  a.cols = 3;
  a.full_scale = 100;
  h.sensors = {a};
  h.joints = {{"j0", "rad", 0, 1}};
  return h;
}

/// n rows, P(stable) = stable_fraction; columns moments/pad/{m0,m1,m2},
/// histogram/pad/{b0,b1}, joints/j0. `separation` scales the class signal.
inline features::FeatureTable synthetic_table(std::size_t n, std::uint64_t seed, double stable_fraction = 0.6,
                                              double separation = 1.0, const std::string& hand = "tiny") {
  features::FeatureTable t;
  t.hand = tiny_hand(hand);
  t.spec = {{"version", 1},
            {"representations", {"moments", "histogram"}},
            {"joints", true},
            {"normalise", {{"raw", "minmax"}, {"default", "standardize"}}},
            {"pca", {{"components", 2}, {"variance", 0}}}};
  t.feature_names = {"moments/pad/m0", "moments/pad/m1", "moments/pad/m2", "histogram/pad/b0", "histogram/pad/b1",
                     "joints/j0"};
  t.X.resize(static_cast<Eigen::Index>(n), 6);
  util::Rng rng(seed);
  static const char* objects[] = {"box", "cylinder", "cone", "bottle"};
  for (std::size_t i = 0; i < n; ++i) {
    const int y = rng.uniform() < stable_fraction ? 1 : 0;
    const double s = separation * (y ? 1.0 : -1.0);
    // Scales differ a lot between columns so that normalisation matters.
    t.X(i, 0) = static_cast<float>(100.0 * (s + rng.normal()));
    t.X(i, 1) = static_cast<float>(0.01 * (0.5 * s + rng.normal()));
    t.X(i, 2) = static_cast<float>(rng.normal(5.0, 2.0));
    t.X(i, 3) = static_cast<float>(10.0 + 3.0 * (0.7 * s + rng.normal()));
    t.X(i, 4) = static_cast<float>(rng.uniform());
    t.X(i, 5) = static_cast<float>(0.3 * s + rng.normal());
    t.label.push_back(static_cast<std::int8_t>(y));
    t.sequence.push_back(static_cast<std::int64_t>(i));
    t.sequence_id.push_back("s" + std::to_string(i));
    t.time_index.push_back(0);
    t.groups["object"].push_back(objects[i % 4]);
    t.groups["strategy"].push_back(i % 3 == 0 ? "top" : "side");
    t.groups["session"].push_back(i < n / 2 ? "day1" : "day2");
  }
  return t;
}

inline std::string write_synthetic(const std::string& path, std::size_t n, std::uint64_t seed, double frac = 0.6,
                                   double sep = 1.0, const std::string& hand = "tiny") {
  features::write_feature_table(path, synthetic_table(n, seed, frac, sep, hand));
  return path;
}

/// A fresh temporary folder, removed at scope end.
struct TempDir {
  std::filesystem::path path;
  TempDir() {
    path = std::filesystem::temp_directory_path() /
           ("graspml-eval-test-" + std::to_string(::getpid()) + "-" + std::to_string(counter()++));
    std::filesystem::remove_all(path);
    std::filesystem::create_directories(path);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path, ec);
  }
  std::string operator/(const std::string& name) const { return (path / name).string(); }
  static int& counter() {
    static int c = 0;
    return c;
  }
};

}  // namespace graspml::eval::testing
