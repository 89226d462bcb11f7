#pragma once
/// Small string helpers shared by commands and modules.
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

}  // namespace graspml::util
