#pragma once
/// Reading classifier parameters from their config section with one checked
/// accessor each (UsageError naming the classifier and key: a bad `--set` value
/// is a usage error, exit 2).
#include <nlohmann/json.hpp>
#include <string>

#include "graspml/util/error.hpp"

namespace graspml::learn::detail {

inline const nlohmann::json& param(const nlohmann::json& p, const std::string& type, const std::string& key) {
  if (!p.is_object() || !p.contains(key)) throw UsageError(type + " parameter '" + key + "' is missing");
  return p[key];
}
inline double param_number(const nlohmann::json& p, const std::string& type, const std::string& key, double lo,
                           double hi, bool lo_open = false) {
  const auto& v = param(p, type, key);
  if (!v.is_number()) throw UsageError(type + "." + key + " must be a number, got " + v.dump());
  const double x = v.get<double>();
  if (!(lo_open ? x > lo : x >= lo) || !(x <= hi))
    throw UsageError(type + "." + key + " = " + v.dump() + " is outside " + (lo_open ? "(" : "[") + std::to_string(lo) +
                     ", " + std::to_string(hi) + "]");
  return x;
}
inline int param_int(const nlohmann::json& p, const std::string& type, const std::string& key, int lo, int hi) {
  const auto& v = param(p, type, key);
  if (!v.is_number_integer()) throw UsageError(type + "." + key + " must be an integer, got " + v.dump());
  const long long x = v.get<long long>();
  if (x < lo || x > hi)
    throw UsageError(type + "." + key + " = " + v.dump() + " is outside [" + std::to_string(lo) + ", " +
                     std::to_string(hi) + "]");
  return static_cast<int>(x);
}
inline std::string param_choice(const nlohmann::json& p, const std::string& type, const std::string& key,
                                std::initializer_list<const char*> choices) {
  const auto& v = param(p, type, key);
  std::string all;
  for (const char* c : choices) {
    if (v.is_string() && v.get<std::string>() == c) return c;
    all += std::string(all.empty() ? "" : ", ") + c;
  }
  throw UsageError(type + "." + key + " = " + v.dump() + " is not one of " + all);
}
inline bool param_bool(const nlohmann::json& p, const std::string& type, const std::string& key) {
  const auto& v = param(p, type, key);
  if (!v.is_boolean()) throw UsageError(type + "." + key + " must be true or false, got " + v.dump());
  return v.get<bool>();
}

}  // namespace graspml::learn::detail
