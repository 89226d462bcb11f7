#pragma once
// Which describer handles which file kind. Modules that define a file format
// provide a describe_* function; info picks it by the file's format name.
#include <nlohmann/json.hpp>
#include <string>

namespace graspml::app {
/// Detects the kind of file and returns its description ("kind" says which).
nlohmann::json describe_any_file(const std::string& path);
/// Human-readable text for a description from describe_any_file.
std::string format_any_description(const nlohmann::json& d);
}  // namespace graspml::app
