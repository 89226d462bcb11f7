#pragma once
/// One grasp: an observation sequence o_i = [x_1 .. x_T] of samples
/// x_t = [f_t j_t] (tactile readings and joint configuration) with a label
/// (thesis 4.2 notation), plus what is known about how it was recorded.
#include <Eigen/Core>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "graspml/data/hand_spec.hpp"

namespace graspml::data {

enum class Label : std::int8_t { Unstable = 0, Stable = 1, Unlabelled = -1 };

/// "stable", "unstable", "unlabelled".
std::string label_name(Label l);
/// Parses stable/unstable/unlabelled, 1/0/-1, true/false, s/u (case-insensitive).
std::optional<Label> parse_label(const std::string& text);

/// Relative hand–object pose: position (m) and orientation quaternion (w, x, y, z).
struct Pose {
  double x = 0, y = 0, z = 0;
  double qw = 1, qx = 0, qy = 0, qz = 0;
  bool operator==(const Pose&) const = default;
};

using TactileFrame = Eigen::Map<const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>;

struct GraspSequence {
  std::string id;            ///< unique within a dataset
  std::string object;        ///< object name, e.g. "bottle"
  std::string object_class;  ///< shape class, e.g. "cylinder"
  std::string strategy;      ///< grasp strategy, e.g. "side", "top", "spherical"
  std::string session;       ///< recording session (drift between sessions, Table 4.16)
  Label label = Label::Unlabelled;
  std::optional<Pose> pose;  ///< relative hand–object pose, if known
  nlohmann::json extra = nlohmann::json::object();  ///< other metadata (physics, quality, outcome)

  std::vector<double> time;                  ///< [T] seconds, non-decreasing
  std::vector<std::vector<float>> tactile;   ///< [sensor][t*rows*cols + r*cols + c]
  std::vector<float> joints;                 ///< [t*J + j]

  /// Empty sequence with storage for the hand's sensors.
  static GraspSequence for_hand(const HandSpec& hand);

  std::size_t length() const { return time.size(); }
  /// The rows×cols reading of sensor s at sample t.
  TactileFrame frame(const HandSpec& hand, std::size_t s, std::size_t t) const;
  std::span<const float> joint_vector(std::size_t joint_count, std::size_t t) const;

  /// Append a sample; `frames[s]` holds rows*cols values of sensor s.
  void push_sample(double t, const std::vector<std::span<const float>>& frames, std::span<const float> joint_values);

  /// Check sizes against the hand, finite values, non-decreasing time, at least
  /// one sample. `where` names the origin for the DataError.
  void validate(const HandSpec& hand, const std::string& where) const;

  bool operator==(const GraspSequence&) const = default;
};

}  // namespace graspml::data
