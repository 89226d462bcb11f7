// Translator, arbitrator and runtime semantics (thesis 3.2.2, 3.3).
#include <gtest/gtest.h>

#include <map>

#include "graspml/action/asm.hpp"
#include "graspml/action/csm.hpp"
#include "graspml/action/runtime.hpp"
#include "graspml/util/error.hpp"

using namespace graspml;
using namespace graspml::action;

namespace {

/// A scripted world: sensor "<name>" becomes 1 at the given time; counts steps.
class ScriptWorld : public World, ArmActuator, HandActuator {
 public:
  std::map<std::string, double> at;  // condition name -> time it starts to hold
  int steps = 0;
  double t = 0;
  int arm_commands = 0;
  void sense(SensorBus& bus) override {
    for (const auto& [k, v] : at) bus.set(k, "script", {t >= v - 1e-9 ? 1.0 : 0.0});
  }
  ArmActuator& arm() override { return *this; }
  HandActuator& hand() override { return *this; }
  void step(double dt) override { ++steps, t += dt; }
  void command(const ActuatorCommand&) override { ++arm_commands; }
  std::size_t dofs() const override { return 1; }
};

/// A controller that never reaches its target (so `success` never holds).
class NeverDone : public PrimitiveController {
 public:
  ControlOutput control(const SensorBus&) override { return {ControlType::ArmCartesian, 1, 0x1, {0, 0, 0, 0}}; }
  bool success(const SensorBus& b) const override { return b.find("controllers_done") && b.scalar("controllers_done") > 0; }
  nlohmann::json describe() const override { return {{"controller", "never_done"}}; }
};

class FlagCondition : public TransitionCondition {
 public:
  explicit FlagCondition(std::string s) : s_(std::move(s)) {}
  bool holds(const ConditionContext& c) const override { return c.sensors.find(s_) && c.sensors.scalar(s_) > 0; }
  nlohmann::json describe() const override { return {{"condition", s_}}; }

 private:
  std::string s_;
};

/// A platform whose conditions read the scripted sensor of their own name.
class ScriptFactory : public PlatformFactory {
 public:
  std::string name() const override { return "script"; }
  double friction() const override { return 0.5; }
  double grip_safety() const override { return 1.5; }
  std::unique_ptr<PrimitiveController> arm_controller(const ArmRequest&, TranslationReport&) override {
    return std::make_unique<NeverDone>();
  }
  std::unique_ptr<PrimitiveController> hand_controller(const HandRequest& r, TranslationReport&) override {
    last_force = r.grip_force;
    return std::make_unique<NeverDone>();
  }
  std::unique_ptr<TransitionCondition> condition(const ConditionRequest& r, TranslationReport&) override {
    return std::make_unique<FlagCondition>(to_string(r.kind));
  }
  double last_force = 0;
};

const char* kHead = R"(<statemachine>
  <object><pose>1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1</pose><weight>0.3</weight></object>
)";

AbstractStateMachine machine(const std::string& body) { return load_asm_text(std::string(kHead) + body + "</statemachine>", "t.xml"); }

}  // namespace

TEST(Arbitrator, PassThroughAndPriority) {
  ControlOutput a{ControlType::Hand, 1, 0b011, {1, 2, 3}};
  auto c = arbitrate({a}, ControlType::Hand, 3);
  EXPECT_EQ(c.mask, 0b011u);
  EXPECT_EQ(c.values, (std::vector<double>{1, 2, 0}));
  // A higher-priority output takes the DOFs it masks; the rest stay with a.
  ControlOutput b{ControlType::Hand, 5, 0b110, {9, 8, 7}};
  c = arbitrate({a, b}, ControlType::Hand, 3);
  EXPECT_EQ(c.mask, 0b111u);
  EXPECT_EQ(c.values, (std::vector<double>{1, 8, 7}));
  // Order does not matter for different priorities; ties keep the first.
  EXPECT_EQ(arbitrate({b, a}, ControlType::Hand, 3).values, (std::vector<double>{1, 8, 7}));
  ControlOutput a2{ControlType::Hand, 1, 0b011, {4, 5, 6}};
  EXPECT_EQ(arbitrate({a, a2}, ControlType::Hand, 3).values, (std::vector<double>{1, 2, 0}));
  EXPECT_EQ(arbitrate({a2, a}, ControlType::Hand, 3).values, (std::vector<double>{4, 5, 0}));
  // Outputs of another type are not this actuator's.
  EXPECT_EQ(arbitrate({a}, ControlType::ArmCartesian, 4).mask, 0u);
}

TEST(Runtime, TransitionFiresOnlyWhenAllConditionsHold) {
  auto m = machine(R"(<state name="s" type="move"/><state name="ok" type="success"/><state name="bad" type="failure"/>
  <transition origin="s" destination="bad"><finger_contact/><collision/></transition>
  <transition origin="s" destination="ok"><finger_contact/><grasp_stable/></transition>
)");
  ScriptFactory f;
  auto csm = translate(m, f);
  ScriptWorld w;
  w.at = {{"finger_contact", 1.0}, {"grasp_stable", 2.0}, {"collision", 1e9}};
  RunOptions o;
  o.dt = 0.1;
  const auto r = run_csm(csm, w, o);
  EXPECT_EQ(r.outcome, "success");
  ASSERT_EQ(r.visits.size(), 2u);
  EXPECT_NEAR(r.visits[0].leave, 2.0, 1e-9);  // not at 1.0 when only finger_contact held
  EXPECT_EQ(r.visits[0].fired, (std::vector<std::string>{"finger_contact", "grasp_stable"}));
  EXPECT_EQ(r.visits[1].state, "ok");
  EXPECT_EQ(w.steps, 20);  // the end state stops the machine: no step after entering it
  EXPECT_EQ(r.visits[0].transition_line, 5);
}

TEST(Runtime, TimeoutFailurePathAndOrder) {
  auto m = machine(R"(<state name="a" type="move"/><state name="b" type="grasp"/>
  <state name="ok" type="success"/><state name="fail" type="failure"/>
  <transition origin="a" destination="b"><timeout seconds="0.5"/></transition>
  <transition origin="b" destination="fail"><grasp_lost/></transition>
  <transition origin="b" destination="ok"><grasp_stable/></transition>
  <transition origin="b" destination="ok"><timeout seconds="5"/></transition>
)");
  ScriptFactory f;
  auto csm = translate(m, f);
  EXPECT_NEAR(f.last_force, 1.5 * 0.3 * 9.81 / 0.5, 1e-12);  // grip force from the declared weight
  ScriptWorld w;
  w.at = {{"grasp_lost", 1.2}, {"grasp_stable", 1.2}};  // both at once: the first in ASM order wins
  RunOptions o;
  o.dt = 0.01;
  const auto r = run_csm(csm, w, o);
  ASSERT_EQ(r.visits.size(), 3u);
  EXPECT_NEAR(r.visits[0].leave, 0.5, 1e-9);
  EXPECT_EQ(r.visits[1].state, "b");
  EXPECT_NEAR(r.visits[1].leave, 1.2, 1e-9);
  EXPECT_EQ(r.outcome, "failure");
  EXPECT_EQ(r.end_state, "fail");
  EXPECT_NEAR(r.duration, 1.2, 1e-9);
  // The trace has one sample per step up to and including the end state.
  EXPECT_EQ(r.trace_time.size(), 121u);
  EXPECT_EQ(r.trace_state.back(), 3);
}

TEST(Runtime, TimeLimitAndDefaultTimeout) {
  auto m = machine(R"(<state name="a" type="move"/><state name="ok" type="success"/>
  <transition origin="a" destination="ok"><success/></transition>
)");
  ScriptFactory f;
  auto csm = translate(m, f);
  ScriptWorld w;
  RunOptions o;
  o.dt = 0.1;
  o.max_time = 1.0;
  auto r = run_csm(csm, w, o);
  EXPECT_EQ(r.outcome, "time_limit");
  EXPECT_EQ(r.end_state, "a");
  // success holds once every controller of the state succeeded.
  w = ScriptWorld{};
  w.at = {{"controllers_done", 0.3}};
  auto csm2 = translate(m, f);
  r = run_csm(csm2, w, o);
  EXPECT_EQ(r.outcome, "success");
  EXPECT_NEAR(r.visits[0].leave, 0.3, 1e-9);

  auto m2 = machine(R"(<state name="a" type="move"/><state name="ok" type="success"/>
  <transition origin="a" destination="ok"><timeout/></transition>
)");
  TranslateOptions to;
  to.default_timeout = 0.7;
  auto csm3 = translate(m2, f, to);
  w = ScriptWorld{};
  r = run_csm(csm3, w, o);
  EXPECT_NEAR(r.visits[0].leave, 0.7, 1e-9);
}

TEST(Runtime, RunLogJson) {
  auto m = machine(R"(<state name="a" type="move"/><state name="ok" type="success"/>
  <transition origin="a" destination="ok"><timeout seconds="0.2"/></transition>
)");
  ScriptFactory f;
  auto csm = translate(m, f);
  ScriptWorld w;
  w.at = {{"finger_force_sum", 0.1}};
  RunOptions o;
  o.dt = 0.1;
  const auto j = run_csm(csm, w, o).to_json(csm);
  EXPECT_EQ(j["outcome"], "success");
  ASSERT_EQ(j["states"].size(), 2u);
  EXPECT_EQ(j["states"][0]["conditions"][0], "timeout");
  EXPECT_EQ(j["trace"]["time"].size(), 3u);
  EXPECT_EQ(j["trace"]["state"][2], "ok");
  EXPECT_EQ(j["trace"]["sensors"]["finger_force_sum"][2], 1.0);
  EXPECT_EQ(j["trace"]["sensors"]["finger_force_sum"][0], 0.0);
}

TEST(Runtime, CycleOfTrueConditionsAdvancesTime) {
  auto m = machine(R"(<state name="a" type="move"/><state name="b" type="move"/><state name="ok" type="success"/>
  <transition origin="a" destination="b"><finger_contact/></transition>
  <transition origin="b" destination="a"><finger_contact/></transition>
  <transition origin="b" destination="ok"><grasp_stable/></transition>
)");
  ScriptFactory f;
  auto csm = translate(m, f);
  ScriptWorld w;
  w.at = {{"finger_contact", 0.0}, {"grasp_stable", 1e9}};
  RunOptions o;
  o.dt = 0.1;
  o.max_time = 0.5;
  const auto r = run_csm(csm, w, o);
  EXPECT_EQ(r.outcome, "time_limit");
  ASSERT_EQ(r.visits.size(), 7u);  // one transition per step: t = 0, 0.1, ..., 0.5 and the last visit
  EXPECT_EQ(r.visits[1].state, "b");
  EXPECT_NEAR(r.visits[1].enter, 0.0, 1e-12);
  EXPECT_NEAR(r.visits[2].enter, 0.1, 1e-12);
}
