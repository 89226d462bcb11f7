#include "graspml/action/conditions.hpp"

#include "graspml/util/error.hpp"

namespace graspml::action {

std::unique_ptr<TransitionCondition> tactile_condition(ConditionKind kind, double threshold, double contact,
                                                       const std::string& sensors) {
  auto every_finger_touches = [contact](const SensorBus& b) {
    for (double f : b.get("finger_force").data)
      if (f < contact) return false;
    return true;
  };
  auto some_finger_touches = [contact](const SensorBus& b) {
    for (double f : b.get("finger_force").data)
      if (f >= contact) return true;
    return false;
  };
  switch (kind) {
    case ConditionKind::GraspStable:
      return std::make_unique<RuleCondition>(
          nlohmann::json{{"condition", "grasp_stable"}, {"rule", "tactile total force >= threshold, every finger in contact"},
                         {"sensors", sensors}, {"threshold", threshold}},
          [threshold, every_finger_touches](const SensorBus& b) {
            return every_finger_touches(b) && b.scalar("tactile_total_force") >= threshold;
          });
    case ConditionKind::GraspLost:
      return std::make_unique<RuleCondition>(
          nlohmann::json{{"condition", "grasp_lost"}, {"rule", "tactile total force < threshold"}, {"sensors", sensors},
                         {"threshold", threshold}},
          [threshold](const SensorBus& b) { return b.scalar("tactile_total_force") < threshold; });
    case ConditionKind::FingerContact:
      return std::make_unique<RuleCondition>(
          nlohmann::json{{"condition", "finger_contact"}, {"rule", "some finger's tactile force >= threshold"},
                         {"sensors", sensors}, {"threshold", contact}},
          some_finger_touches);
    case ConditionKind::FingerContactLost:
      return std::make_unique<RuleCondition>(
          nlohmann::json{{"condition", "finger_contact_lost"}, {"rule", "every finger's tactile force < threshold"},
                         {"sensors", sensors}, {"threshold", contact}},
          [some_finger_touches](const SensorBus& b) { return !some_finger_touches(b); });
    default:
      break;
  }
  throw Error(std::string("tactile_condition: '") + to_string(kind) + "' is not a tactile rule");
}

}  // namespace graspml::action
