#pragma once
/// Configuration files (configs/*.json) and `--set key=value` overrides.
/// Parameters live in configs/, not as literals in code; a command-line value
/// overrides the file, and an unknown key is an error with a suggestion.
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace graspml::util {

/// The configs/ folder: $GRASPML_CONFIG_DIR, else <exe>/../share/grasp-ml/configs,
/// else the source tree's configs/ (compiled in).
std::string config_dir();
/// Path of a file inside config_dir(), e.g. config_path("hands/sdh.json").
std::string config_path(const std::string& relative);

/// Parse a JSON file; DataError naming the file, line and column on bad syntax.
nlohmann::json load_json_file(const std::string& path);
/// Parse JSON text; `where` names its origin for messages.
nlohmann::json parse_json_text(const std::string& text, const std::string& where);

/// Apply "a.b.c=value" overrides. The value is parsed as JSON when it is valid
/// JSON (numbers, true/false, arrays), else taken as a string. Keys must exist
/// in `config` (UsageError with a did-you-mean otherwise).
void apply_overrides(nlohmann::json& config, const std::vector<std::string>& sets);

/// The closest of `candidates` to `name` by edit distance, or "" if none is close.
std::string did_you_mean(const std::string& name, const std::vector<std::string>& candidates);

}  // namespace graspml::util
