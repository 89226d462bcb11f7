#pragma once
/// The description of a robot hand's sensors and joints (thesis 4.5.1).
/// Stored in configs/hands/*.json and inside every grasps.h5 and model bundle.
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace graspml::data {

/// One tactile sensor: a rows×cols matrix of taxels. Electrode-based sensors
/// that are not matrices give a `layout` mapping electrode index → (row, col)
/// cell, so that they can still be treated as images (unmapped cells read 0).
struct TactileSensorSpec {
  std::string name;      ///< unique within the hand, e.g. "distal_thumb"
  int rows = 0;
  int cols = 0;
  double full_scale = 0;  ///< saturation value in `unit`; 0 = unknown
  std::string unit;       ///< e.g. "raw12" (12-bit counts), "N", "kPa"
  std::string location;   ///< where it sits on the hand, e.g. "thumb/distal"
  /// Optional drawing position on the hand for viewers (Fig. 4.8): grid cell.
  int view_row = -1, view_col = -1;
  std::vector<std::pair<int, int>> layout;  ///< electrode → (row, col); empty = plain matrix

  int taxel_count() const { return rows * cols; }
  /// Number of values a reading of this sensor has on the wire (electrodes or taxels).
  int reading_count() const { return layout.empty() ? rows * cols : static_cast<int>(layout.size()); }
};

struct JointSpec {
  std::string name;  ///< unique within the hand, e.g. "j0" or "opening"
  std::string unit;  ///< "rad", "deg", "m", "mm"
  double lower = 0;  ///< limits; lower == upper means unknown
  double upper = 0;
};

struct HandSpec {
  std::string name;  ///< e.g. "sdh"
  std::string description;
  std::vector<TactileSensorSpec> sensors;
  std::vector<JointSpec> joints;

  int taxel_count() const;
  std::optional<std::size_t> sensor_index(const std::string& name) const;
  std::optional<std::size_t> joint_index(const std::string& name) const;
  std::vector<std::string> sensor_names() const;
  std::vector<std::string> joint_names() const;

  /// Throws DataError(where, ...) if names repeat, sizes are not positive,
  /// a layout cell lies outside its matrix or repeats, or limits are reversed.
  void validate(const std::string& where) const;

  nlohmann::json to_json() const;
  /// Parse and validate; `where` names the origin (file or HDF5 path) for messages.
  static HandSpec from_json(const nlohmann::json& j, const std::string& where);
  /// Load configs/hands/<name>.json (name without .json) or a path to a JSON file.
  static HandSpec load(const std::string& name_or_path);
  /// Names of the hand specs in configs/hands/.
  static std::vector<std::string> known_hands();

  /// Equal sensors (name, size) and joints (name); full-scale and units too
  /// when `strict`. `diff` gets a human-readable description of the first difference.
  bool compatible_with(const HandSpec& other, std::string* diff = nullptr, bool strict = false) const;
};

}  // namespace graspml::data
