#pragma once
/// Readers that turn recordings made elsewhere into grasp sequences
/// (`grasp-ml ingest`): long CSV (one row per sample), wide snapshot CSV (one
/// row per grasp holding one sample) and JSON Lines (one sample or one whole
/// sequence per line). Inputs stream: memory is bounded by one sequence.
/// The column mapping format is documented in docs/data-format.md; examples
/// are in configs/ingest/.
#include <functional>
#include <istream>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "graspml/data/grasp_sequence.hpp"
#include "graspml/data/hand_spec.hpp"
#include "graspml/data/rosbag.hpp"

namespace graspml::data {

enum class InputFormat { CsvLong, CsvWide, JsonLines, RosBag };

/// Which columns are which. Patterns substitute {sensor}, {index} (row-major
/// taxel or electrode index), {row}, {col} and {joint}.
struct IngestMapping {
  std::optional<InputFormat> format;   ///< unset: from the file extension
  std::optional<HandSpec> hand;        ///< "hand": a name in configs/hands or an inline spec
  char delimiter = ',';
  std::string sequence_column = "sequence";
  std::string time_column = "time";
  std::string label_column = "label";
  std::string object_column = "object";
  std::string object_class_column = "object_class";
  std::string strategy_column = "strategy";
  std::string session_column = "session";
  std::vector<std::string> pose_columns;  ///< 7 names (x y z qw qx qy qz) or empty
  std::string taxel_pattern = "{sensor}_{index}";
  std::map<std::string, std::string> sensor_patterns;  ///< per-sensor override of taxel_pattern
  std::string joint_pattern = "{joint}";
  std::map<std::string, std::string> joint_columns;    ///< per-joint override
  std::vector<std::string> extra_columns;              ///< copied into GraspSequence::extra (numbers or strings)
  std::optional<rosbag::RosbagMapping> rosbag;         ///< "rosbag": topics, boundaries, labels (docs/rosbag.md)

  /// Parse and check against nothing but itself; `where` names the file.
  static IngestMapping from_json(const nlohmann::json& j, const std::string& where);
  static IngestMapping load(const std::string& path);
};

/// "csv-long" (or "csv"), "csv-wide", "jsonl", "rosbag"; DataError(where) otherwise.
InputFormat parse_input_format(const std::string& name, const std::string& where);

/// Format from an explicit mapping value or the file name (.csv, .jsonl, .ndjson, .json, .bag).
/// ingest_file() also recognises a ROS bag by its "#ROSBAG V2.0" magic whatever its name.
InputFormat detect_format(const std::string& path, const IngestMapping& mapping);

/// Read one input, calling `sink` with each complete, validated sequence in
/// file order. `default_session` is used when the input has no session
/// column (one session per input file). Throws DataError naming file:line.
void ingest_file(const std::string& path, const HandSpec& hand, const IngestMapping& mapping,
                 const std::string& default_session, const std::function<void(GraspSequence&&)>& sink);

/// The same from an open stream; `name` is used in messages. The format must
/// be known (no file name to detect it from).
void ingest_stream(std::istream& in, const std::string& name, InputFormat format, const HandSpec& hand,
                   const IngestMapping& mapping, const std::string& default_session,
                   const std::function<void(GraspSequence&&)>& sink);

}  // namespace graspml::data
