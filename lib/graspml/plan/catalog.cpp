#include "graspml/plan/catalog.hpp"

#include <algorithm>

#include "graspml/plan/analytic2d.hpp"
#include "graspml/plan/gp_adapter.hpp"
#include "graspml/util/config.hpp"
#include "graspml/util/error.hpp"

namespace graspml::plan {

std::shared_ptr<const ObjectModel> make_object_model(const std::string& object, const nlohmann::json& config,
                                                     const std::string& where) {
  if (object.size() > 4 && object.substr(object.size() - 4) == ".gpm") {
#if GRASPML_PLAN_HAS_GP
    return GpObjectModel::load(object);
#else
    throw UsageError("object model '" + object +
                     "': GP object models (lib/graspml/gp) are not part of this build; use an analytic object "
                     "from " + where + " \"objects\"");
#endif
  }
  if (!config.contains("objects") || !config["objects"].is_object())
    throw UsageError(where + ": missing the \"objects\" table");
  const auto& objects = config["objects"];
  if (!objects.contains(object)) {
    std::vector<std::string> names;
    for (auto it = objects.begin(); it != objects.end(); ++it) names.push_back(it.key());
    const std::string hint = util::did_you_mean(object, names);
    std::string all;
    for (const auto& n : names) all += (all.empty() ? "" : ", ") + n;
    throw UsageError("unknown object '" + object + "'" + (hint.empty() ? "" : " (did you mean '" + hint + "'?)") +
                     "; objects in " + where + ": " + all + ", or a .gpm file");
  }
  const auto& entry = objects[object];
  const std::string type = entry.is_object() && entry.contains("type") && entry["type"].is_string()
                               ? entry["type"].get<std::string>()
                               : "";
  if (type != "analytic2d")
    throw UsageError(where + ": objects." + object + ".type must be \"analytic2d\"");
  nlohmann::json params = entry;
  params.erase("type");
  params.erase("description");
  for (auto it = params.begin(); it != params.end(); ++it) {
    static const std::vector<std::string> keys = {"length", "width", "finger_width", "measurement_sigma",
                                                  "stability_sigma"};
    if (std::find(keys.begin(), keys.end(), it.key()) == keys.end())
      throw UsageError(where + ": objects." + object + "." + it.key() + ": unknown key");
  }
  return std::make_shared<Analytic2dModel>(Analytic2dParams::from_json(object, params, where));
}

}  // namespace graspml::plan
