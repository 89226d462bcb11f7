#include "graspml/data/json_sample.hpp"

#include <algorithm>
#include <cmath>

#include "graspml/util/error.hpp"
#include "graspml/util/strings.hpp"

namespace graspml::data {
using nlohmann::json;
using util::join;

namespace {

void parse_sensor(const json& v, const TactileSensorSpec& spec, const std::string& where, float* dst) {
  if (!v.is_array()) throw DataError(where, "sensor '" + spec.name + "': expected an array of numbers");
  std::fill_n(dst, spec.taxel_count(), 0.0f);
  auto put = [&](std::size_t k, const json& x) {
    if (!x.is_number()) throw DataError(where, "sensor '" + spec.name + "': taxel " + std::to_string(k) + " is not a number");
    const double d = x.get<double>();
    if (!std::isfinite(d)) throw DataError(where, "sensor '" + spec.name + "' taxel " + std::to_string(k) + " is not finite");
    const std::size_t cell =
        spec.layout.empty() ? k : static_cast<std::size_t>(spec.layout[k].first * spec.cols + spec.layout[k].second);
    dst[cell] = static_cast<float>(d);
  };
  if (!v.empty() && v[0].is_array()) {
    if (!spec.layout.empty()) throw DataError(where, "sensor '" + spec.name + "' has an electrode layout: give a flat array");
    if (v.size() != static_cast<std::size_t>(spec.rows))
      throw DataError(where, "sensor '" + spec.name + "': " + std::to_string(v.size()) + " rows, expected " +
                                 std::to_string(spec.rows));
    std::size_t k = 0;
    for (const auto& row : v) {
      if (!row.is_array() || row.size() != static_cast<std::size_t>(spec.cols))
        throw DataError(where, "sensor '" + spec.name + "': each row must have " + std::to_string(spec.cols) + " values");
      for (const auto& x : row) put(k++, x);
    }
    return;
  }
  if (v.size() != static_cast<std::size_t>(spec.reading_count()))
    throw DataError(where, "sensor '" + spec.name + "': " + std::to_string(v.size()) + " taxel values, expected " +
                               std::to_string(spec.reading_count()) +
                               (spec.layout.empty() ? " (" + std::to_string(spec.rows) + "x" + std::to_string(spec.cols) + ")"
                                                    : " electrodes"));
  for (std::size_t k = 0; k < v.size(); ++k) put(k, v[k]);
}

void parse_joints(const json& s, const HandSpec& hand, const std::string& where, float* out) {
  const std::size_t J = hand.joints.size();
  if (!s.contains("joints")) {
    if (J > 0) throw DataError(where, "sample has no 'joints'");
    return;
  }
  const json& jv = s["joints"];
  auto value = [&](const json& x, const std::string& name) {
    if (!x.is_number() || !std::isfinite(x.get<double>()))
      throw DataError(where, "joint '" + name + "' is not a finite number");
    return x.get<float>();
  };
  if (jv.is_array()) {
    if (jv.size() != J)
      throw DataError(where, std::to_string(jv.size()) + " joint values, expected " + std::to_string(J) + " (" +
                                 join(hand.joint_names()) + ")");
    for (std::size_t q = 0; q < J; ++q) out[q] = value(jv[q], hand.joints[q].name);
  } else if (jv.is_object()) {
    for (auto it = jv.begin(); it != jv.end(); ++it)
      if (!hand.joint_index(it.key()))
        throw DataError(where, "unknown joint '" + it.key() + "' (hand '" + hand.name + "' has: " +
                                   join(hand.joint_names()) + ")");
    for (std::size_t q = 0; q < J; ++q) {
      const auto& n = hand.joints[q].name;
      if (!jv.contains(n)) throw DataError(where, "no value for joint '" + n + "'");
      out[q] = value(jv[n], n);
    }
  } else {
    throw DataError(where, "'joints' must be an array or an object {joint: value}");
  }
}

}  // namespace

double parse_json_sample(const json& s, const HandSpec& hand, const std::string& where, float* tactile, float* joints) {
  if (!s.is_object()) throw DataError(where, "a sample must be a JSON object");
  const json* tj = s.contains("time") ? &s["time"] : s.contains("t") ? &s["t"] : nullptr;
  if (!tj) throw DataError(where, "sample has no 'time'");
  if (!tj->is_number()) throw DataError(where, "'time' must be a number");
  const double t = tj->get<double>();
  if (!std::isfinite(t)) throw DataError(where, "'time' is not finite");
  if (!s.contains("tactile") || !s["tactile"].is_object())
    throw DataError(where, "sample has no 'tactile' object {sensor: values}");
  const json& tac = s["tactile"];
  for (auto it = tac.begin(); it != tac.end(); ++it)
    if (!hand.sensor_index(it.key()))
      throw DataError(where, "unknown sensor '" + it.key() + "' (hand '" + hand.name + "' has: " +
                                 join(hand.sensor_names()) + ")");
  std::size_t base = 0;
  for (const auto& spec : hand.sensors) {
    const auto it = tac.find(spec.name);
    if (it == tac.end()) throw DataError(where, "sample has no reading for sensor '" + spec.name + "'");
    parse_sensor(*it, spec, where, tactile + base);
    base += static_cast<std::size_t>(spec.taxel_count());
  }
  parse_joints(s, hand, where, joints);
  return t;
}

}  // namespace graspml::data
