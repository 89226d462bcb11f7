#pragma once
/// The JSON form of one sample, shared by `ingest` (JSON Lines) and `stream`
/// (events on stdin or a socket): {"time"|"t": seconds, "tactile": {sensor:
/// flat array | array of rows}, "joints": array | {joint: value}}
/// (docs/data-format.md, docs/stream.md).
#include <nlohmann/json.hpp>
#include <string>

#include "graspml/data/hand_spec.hpp"

namespace graspml::data {

/// Parse and validate `s` against `hand`; returns its time. `tactile` receives
/// every sensor's taxels row-major, concatenated in the hand's sensor order
/// (sum of taxel_count(), cells without an electrode 0); `joints` receives the
/// hand's joint values in order. Throws DataError naming `where` and what was
/// expected; the buffers are then partly written, so a caller that must not
/// change its state on error parses into scratch buffers (as stream does).
double parse_json_sample(const nlohmann::json& s, const HandSpec& hand, const std::string& where, float* tactile,
                         float* joints);

}  // namespace graspml::data
