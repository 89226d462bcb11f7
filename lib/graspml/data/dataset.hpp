#pragma once
/// A data set D = hand spec + observation sequences + provenance (thesis 4.2).
#include <string>
#include <vector>

#include "graspml/data/grasp_sequence.hpp"
#include "graspml/data/hand_spec.hpp"

namespace graspml::data {

struct Provenance {
  std::string source;        ///< e.g. "ingest: a.csv b.jsonl" or "record: sim:pjg seed 7"
  std::string tool_version;  ///< grasp-ml version that wrote the file
  std::string created;       ///< ISO 8601 UTC creation time
  nlohmann::json extra = nlohmann::json::object();
  nlohmann::json to_json() const;
  static Provenance from_json(const nlohmann::json& j);
  /// Provenance stamped with this tool's version and the current time.
  static Provenance now(const std::string& source);
  bool operator==(const Provenance&) const = default;
};

struct Dataset {
  HandSpec hand;
  std::vector<GraspSequence> sequences;
  Provenance provenance;

  std::size_t sample_count() const;
};

/// Current UTC time as ISO 8601 ("2026-12-12T08:15:00Z").
std::string iso8601_now();

}  // namespace graspml::data
