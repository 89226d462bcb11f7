#pragma once
/// Transition conditions that every platform builds the same way from its
/// tactile sums (thesis 3.3: each platform decides a condition from its own
/// sensors; these are the rules for tactile arrays). Platforms with other
/// sensors (a classifier, a wrist sensor) build those conditions themselves.
#include <functional>
#include <memory>
#include <string>

#include "graspml/action/asm.hpp"
#include "graspml/action/csm.hpp"

namespace graspml::action {

/// A condition given by a rule over the sensor bus; describe() returns `desc`.
class RuleCondition : public TransitionCondition {
 public:
  RuleCondition(nlohmann::json desc, std::function<bool(const SensorBus&)> rule)
      : desc_(std::move(desc)), rule_(std::move(rule)) {}
  bool holds(const ConditionContext& ctx) const override { return rule_(ctx.sensors); }
  nlohmann::json describe() const override { return desc_; }

 private:
  nlohmann::json desc_;
  std::function<bool(const SensorBus&)> rule_;
};

/// The tactile rules over the bus's "finger_force" (one force per finger's
/// tactile array) and "tactile_total_force":
///   grasp_stable        total >= `threshold` and every finger >= `contact`;
///   grasp_lost          total < `threshold`;
///   finger_contact      some finger >= `contact`;
///   finger_contact_lost every finger < `contact`.
/// `sensors` names the arrays for the translation report. Other kinds throw.
std::unique_ptr<TransitionCondition> tactile_condition(ConditionKind kind, double threshold, double contact,
                                                       const std::string& sensors);

}  // namespace graspml::action
