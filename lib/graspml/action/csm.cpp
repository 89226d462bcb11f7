// CSM building blocks and the translator (thesis 3.2.2, 3.3).
#include "graspml/action/csm.hpp"

#include <sstream>

#include "graspml/util/error.hpp"

namespace graspml::action {

void SensorBus::set(const std::string& type, const std::string& name, std::vector<double> data) {
  for (auto& s : sensors_)
    if (s.type == type) {
      s.name = name;
      s.data = std::move(data);
      return;
    }
  sensors_.push_back({type, name, std::move(data)});
}

const Sensor* SensorBus::find(const std::string& type) const {
  for (const auto& s : sensors_)
    if (s.type == type) return &s;
  return nullptr;
}

const Sensor& SensorBus::get(const std::string& type) const {
  if (const auto* s = find(type)) return *s;
  throw DataError("", "the platform has no sensor of type '" + type + "'");
}

const char* to_string(ControlType t) { return t == ControlType::ArmCartesian ? "arm_cartesian" : "hand"; }
const char* to_string(HandMode m) {
  switch (m) {
    case HandMode::Open: return "open";
    case HandMode::Preshape: return "preshape";
    case HandMode::Grasp: return "grasp";
    case HandMode::Hold: return "hold";
    case HandMode::Release: return "release";
  }
  return "?";
}

ActuatorCommand arbitrate(const std::vector<ControlOutput>& outputs, ControlType type, std::size_t dofs) {
  ActuatorCommand cmd;
  cmd.values.assign(dofs, 0.0);
  std::vector<int> best(dofs, 0);
  for (const auto& o : outputs) {
    if (o.type != type) continue;
    for (std::size_t d = 0; d < dofs && d < o.values.size() && d < 32; ++d) {
      if (!(o.dof_mask >> d & 1u)) continue;
      // Strictly higher priority replaces; equal keeps the first (state order).
      if (!(cmd.mask >> d & 1u) || o.priority > best[d]) {
        cmd.values[d] = o.values[d];
        best[d] = o.priority;
        cmd.mask |= 1u << d;
      }
    }
  }
  return cmd;
}

namespace {

/// success (Table 3.2): every controller of the state reached its target.
class SuccessCondition : public TransitionCondition {
 public:
  bool holds(const ConditionContext& ctx) const override {
    for (const auto& c : ctx.controllers)
      if (!c->success(ctx.sensors)) return false;
    return true;
  }
  nlohmann::json describe() const override { return {{"condition", "success"}, {"rule", "all controllers succeeded"}}; }
};

/// timeout (Table 3.2): preset time passed in the state; reads the typed
/// "state_time" sensor so that a real-time and a simulated clock both work.
class TimeoutCondition : public TransitionCondition {
 public:
  explicit TimeoutCondition(double s) : seconds_(s) {}
  bool holds(const ConditionContext& ctx) const override { return ctx.time_in_state >= seconds_ - 1e-9; }
  nlohmann::json describe() const override { return {{"condition", "timeout"}, {"seconds", seconds_}}; }

 private:
  double seconds_;
};

bool precedes_grasp(const AbstractStateMachine& m, const std::string& name) {
  for (const auto& t : m.transitions) {
    if (t.origin != name) continue;
    const int d = m.find(t.destination);
    if (d >= 0 && m.states[d].type == StateType::Grasp) return true;
  }
  return false;
}

HandMode hand_mode(const AsmState& s) {
  switch (s.type) {
    case StateType::Grasp: return HandMode::Grasp;
    case StateType::Transport: return HandMode::Hold;
    case StateType::Release: return HandMode::Release;
    default: break;
  }
  if (s.hand_shape.empty() || s.hand_shape == "open") return HandMode::Open;
  return HandMode::Preshape;
}

}  // namespace

ConcreteStateMachine translate(const AbstractStateMachine& m, PlatformFactory& platform, const TranslateOptions& opt) {
  ConcreteStateMachine csm;
  auto& rep = csm.report;
  rep.platform = platform.name();
  if (!m.object.weight || !m.object.pose) throw DataError(m.file, "the ASM has no object weight/pose; validate it first");
  // Friction must carry the weight: mu * sum(F_normal) >= m g, times a margin (3.2.2).
  rep.grip_force = platform.grip_safety() * *m.object.weight * opt.gravity / platform.friction();

  for (const auto& s : m.states) {
    CsmState cs;
    cs.name = s.name;
    cs.type = s.type;
    if (!is_end(s.type)) {
      ArmRequest ar;
      ar.state = s.name;
      ar.movement = s.movement.empty() ? "free" : s.movement;
      ar.object_pose = *m.object.pose;
      if (s.type == StateType::Move || s.type == StateType::Transport) ar.path = s.path;
      ar.approach_object = ar.path.empty() && s.type == StateType::Move && ar.movement == "guarded" &&
                           precedes_grasp(m, s.name);
      cs.controllers.push_back(platform.arm_controller(ar, rep));
      HandRequest hr;
      hr.state = s.name;
      hr.mode = hand_mode(s);
      hr.hand_shape = s.hand_shape;
      hr.grip_force = rep.grip_force;
      cs.controllers.push_back(platform.hand_controller(hr, rep));
    }
    nlohmann::json js = {{"name", s.name}, {"type", to_string(s.type)}, {"controllers", nlohmann::json::array()}};
    for (const auto& c : cs.controllers) js["controllers"].push_back(c->describe());
    rep.states.push_back(js);
    csm.states.push_back(std::move(cs));
  }
  for (const auto& t : m.transitions) {
    const int o = m.find(t.origin), d = m.find(t.destination);
    if (o < 0 || d < 0) throw DataError(m.file + ":" + std::to_string(t.line), "unknown state; validate the ASM first");
    CsmTransition ct;
    ct.destination = d;
    ct.asm_line = t.line;
    const std::string label = t.origin + " -> " + t.destination;
    nlohmann::json jt = {{"origin", t.origin}, {"destination", t.destination}, {"conditions", nlohmann::json::array()}};
    for (const auto& c : t.conditions) {
      std::unique_ptr<TransitionCondition> cond;
      if (c.kind == ConditionKind::Success) {
        cond = std::make_unique<SuccessCondition>();
      } else if (c.kind == ConditionKind::Timeout) {
        cond = std::make_unique<TimeoutCondition>(c.seconds.value_or(opt.default_timeout));
      } else {
        cond = platform.condition({label, c.kind, rep.grip_force}, rep);
      }
      jt["conditions"].push_back(cond->describe());
      ct.conditions.push_back(std::move(cond));
    }
    rep.transitions.push_back(jt);
    csm.states[o].transitions.push_back(std::move(ct));
  }
  csm.start = m.find(m.start);
  return csm;
}

std::string format_report(const TranslationReport& r) {
  std::ostringstream out;
  out << "platform " << r.platform << "\n";
  out << "grip force from the declared weight: " << r.grip_force << " N (total normal force)\n";
  out << "states:\n";
  for (const auto& s : r.states) {
    out << "  " << s["name"].get<std::string>() << " [" << s["type"].get<std::string>() << "]\n";
    for (const auto& c : s["controllers"]) out << "    " << c.dump() << "\n";
  }
  out << "transitions:\n";
  for (const auto& t : r.transitions) {
    out << "  " << t["origin"].get<std::string>() << " -> " << t["destination"].get<std::string>() << " when all of:\n";
    for (const auto& c : t["conditions"]) out << "    " << c.dump() << "\n";
  }
  out << "fall-backs (" << r.fallbacks.size() << "):\n";
  for (const auto& f : r.fallbacks) out << "  " << f << "\n";
  return out.str();
}

}  // namespace graspml::action
