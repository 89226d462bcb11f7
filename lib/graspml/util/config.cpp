#include "graspml/util/config.hpp"

#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>

#include "graspml/util/atomic_file.hpp"
#include "graspml/util/error.hpp"

#ifndef GRASPML_SOURCE_CONFIG_DIR
#define GRASPML_SOURCE_CONFIG_DIR ""
#endif

namespace graspml::util {
namespace fs = std::filesystem;

std::string config_dir() {
  if (const char* env = std::getenv("GRASPML_CONFIG_DIR"); env && *env) return env;
  char buf[4096];
  ssize_t n = ::readlink("/proc/self/exe", buf, sizeof(buf) - 1);
  if (n > 0) {
    buf[n] = 0;
    fs::path exe(buf);
    for (fs::path cand : {exe.parent_path().parent_path() / "share/grasp-ml/configs"}) {
      std::error_code ec;
      if (fs::is_directory(cand, ec)) return cand.string();
    }
  }
  return GRASPML_SOURCE_CONFIG_DIR;
}

std::string config_path(const std::string& relative) {
  return (fs::path(config_dir()) / relative).string();
}

nlohmann::json parse_json_text(const std::string& text, const std::string& where) {
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    // Turn the byte offset into a line number, which is what people look for.
    std::size_t line = 1 + std::count(text.begin(), text.begin() + std::min(e.byte, text.size()), '\n');
    std::string msg = e.what();
    auto pos = msg.find("parse error");
    throw DataError(where + ":" + std::to_string(line),
                    "invalid JSON (" + (pos == std::string::npos ? msg : msg.substr(pos)) + ")");
  } catch (const nlohmann::json::exception& e) {
    // The parser also throws out_of_range, e.g. for a number that overflows
    // a double (found by fuzz_gp_object_model).
    throw DataError(where, std::string("invalid JSON (") + e.what() + ")");
  }
}

nlohmann::json load_json_file(const std::string& path) { return parse_json_text(read_text(path), path); }

static std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> prev(b.size() + 1), cur(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) prev[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    cur[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j)
      cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (a[i - 1] != b[j - 1])});
    std::swap(prev, cur);
  }
  return prev[b.size()];
}

std::string did_you_mean(const std::string& name, const std::vector<std::string>& candidates) {
  std::string best;
  std::size_t best_d = std::max<std::size_t>(2, name.size() / 3) + 1;
  for (const auto& c : candidates) {
    std::size_t d = edit_distance(name, c);
    if (d < best_d) {
      best_d = d;
      best = c;
    }
  }
  return best;
}

void apply_overrides(nlohmann::json& config, const std::vector<std::string>& sets) {
  for (const auto& s : sets) {
    auto eq = s.find('=');
    if (eq == std::string::npos || eq == 0)
      throw UsageError("--set '" + s + "': expected key=value, e.g. svm.C=1");
    std::string key = s.substr(0, eq), value = s.substr(eq + 1);
    nlohmann::json* node = &config;
    std::string walked;
    std::size_t start = 0;
    while (true) {
      auto dot = key.find('.', start);
      std::string part = key.substr(start, dot == std::string::npos ? std::string::npos : dot - start);
      if (!node->is_object() || !node->contains(part)) {
        std::vector<std::string> names;
        if (node->is_object())
          for (auto it = node->begin(); it != node->end(); ++it) names.push_back(it.key());
        std::string hint = did_you_mean(part, names);
        throw UsageError("--set '" + s + "': unknown key '" + (walked.empty() ? part : walked + "." + part) +
                         "'" + (hint.empty() ? "" : " (did you mean '" + (walked.empty() ? hint : walked + "." + hint) + "'?)"));
      }
      node = &(*node)[part];
      walked += (walked.empty() ? "" : ".") + part;
      if (dot == std::string::npos) break;
      start = dot + 1;
    }
    nlohmann::json parsed = nlohmann::json::parse(value, nullptr, false);
    if (parsed.is_discarded()) parsed = value;
    if (node->is_number() && !parsed.is_number())
      throw UsageError("--set '" + s + "': '" + key + "' takes a number");
    if (node->is_boolean() && !parsed.is_boolean())
      throw UsageError("--set '" + s + "': '" + key + "' takes true or false");
    *node = parsed;
  }
}

}  // namespace graspml::util
