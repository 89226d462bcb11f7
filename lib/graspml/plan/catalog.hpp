#pragma once
/// Object models by name: an entry of configs/plan.json "objects" (the
/// analytic 2-D model of 5.3.1 with its dimensions), or a GP object model file
/// (.gpm, 5.3.2) through the GP adapter once lib/graspml/gp provides it.
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "graspml/plan/object_model.hpp"

namespace graspml::plan {

/// `object` names an entry of `config["objects"]` (type "analytic2d"), or is a
/// path ending in ".gpm". UsageError for an unknown name (with a suggestion)
/// or an object kind this build cannot load; `where` names the config file.
std::shared_ptr<const ObjectModel> make_object_model(const std::string& object, const nlohmann::json& config,
                                                     const std::string& where);

}  // namespace graspml::plan
