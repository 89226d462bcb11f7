#pragma once
/// Small string helpers shared by commands and modules.
#include <map>
#include <string>
#include <vector>

namespace graspml::util {

/// "a, b,,c" -> {"a", "b", "c"}: comma-separated items, spaces and empty items dropped.
inline std::vector<std::string> split_list(const std::string& s) {
  std::vector<std::string> out;
  std::string item;
  for (std::size_t i = 0; i <= s.size(); ++i) {
    if (i == s.size() || s[i] == ',') {
      if (!item.empty()) out.push_back(item);
      item.clear();
    } else if (s[i] != ' ') {
      item += s[i];
    }
  }
  return out;
}

/// {"a", "b"} -> "a, b": the items joined by `sep` (for "expected one of ..." messages).
inline std::string join(const std::vector<std::string>& v, const std::string& sep = ", ") {
  std::string r;
  for (const auto& s : v) r += (r.empty() ? "" : sep) + s;
  return r;
}

/// "{sensor}_{index}" with {sensor: "left", index: "3"} -> "left_3": every
/// {key} of `pattern` replaced by its value (name patterns of ingest mappings).
inline std::string substitute(std::string pattern, const std::map<std::string, std::string>& vars) {
  for (const auto& [k, v] : vars) {
    const std::string key = "{" + k + "}";
    for (std::size_t p = pattern.find(key); p != std::string::npos; p = pattern.find(key, p + v.size()))
      pattern.replace(p, key.size(), v);
  }
  return pattern;
}

}  // namespace graspml::util
