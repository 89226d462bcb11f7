// High-level controller (thesis 3.3): runs the CSM to an end state.
#include "graspml/action/runtime.hpp"

#include <cmath>

namespace graspml::action {

// x y z, speed, and yaw (used by the sim arm; the kinematic arm ignores it).
constexpr std::size_t kArmDofs = 5;

RunReport run_csm(ConcreteStateMachine& csm, World& world, const RunOptions& opt) {
  RunReport rep;
  SensorBus bus;
  int cur = csm.start;
  double t = 0, entered = 0;
  std::size_t step = 0;
  bool fired_this_step = false;
  const std::vector<CsmTransition> no_transitions;
  auto enter = [&](int s) {
    cur = s;
    entered = t;
    bus.set("state_time", "state clock", {0.0});
    for (auto& c : csm.states[s].controllers) c->enter(bus);
    rep.visits.push_back({csm.states[s].name, t, t, 0, {}});
  };
  auto record = [&] {
    if (is_end(csm.states[cur].type) || step % std::max<std::size_t>(1, opt.trace_every) == 0) {
      if (rep.trace_names.empty())
        for (const auto& s : bus.all()) rep.trace_names.push_back(s.type);
      rep.trace_time.push_back(t);
      rep.trace_state.push_back(cur);
      std::vector<std::vector<double>> row;
      for (const auto& n : rep.trace_names) {
        const auto* s = bus.find(n);
        row.push_back(s ? s->data : std::vector<double>{});
      }
      rep.trace_values.push_back(std::move(row));
    }
  };
  world.sense(bus);
  bus.set("clock", "simulation clock", {t});
  enter(cur);
  while (true) {
    world.sense(bus);
    bus.set("clock", "simulation clock", {t});
    bus.set("state_time", "state clock", {t - entered});
    auto& st = csm.states[cur];
    if (is_end(st.type)) {
      record();
      rep.outcome = st.type == StateType::Success ? "success" : "failure";
      rep.end_state = st.name;
      break;
    }
    if (t > opt.max_time + 1e-9) {
      rep.outcome = "time_limit";
      rep.end_state = st.name;
      rep.visits.back().leave = t;
      break;
    }
    ConditionContext ctx{bus, st.controllers, t - entered};
    int next = -1;
    // At most one transition per control step: a cycle of conditions that all
    // hold at once (a -> b -> a) then advances time instead of spinning.
    for (const auto& tr : fired_this_step ? no_transitions : st.transitions) {
      bool all = !tr.conditions.empty();
      for (const auto& c : tr.conditions) all = all && c->holds(ctx);  // every condition must hold (3.3)
      if (all) {
        next = tr.destination;
        rep.visits.back().leave = t;
        rep.visits.back().transition_line = tr.asm_line;
        for (const auto& c : tr.conditions) rep.visits.back().fired.push_back(c->describe().value("condition", "?"));
        break;
      }
    }
    if (next >= 0) {
      enter(next);
      fired_this_step = true;
      continue;  // the new state's controllers act from this same instant
    }
    fired_this_step = false;
    record();  // one sample per step, in the state that acts during it
    std::vector<ControlOutput> outs;
    for (auto& c : st.controllers) outs.push_back(c->control(bus));
    world.arm().command(arbitrate(outs, ControlType::ArmCartesian, kArmDofs));
    world.hand().command(arbitrate(outs, ControlType::Hand, world.hand().dofs()));
    world.step(opt.dt);
    ++step;
    t = static_cast<double>(step) * opt.dt;  // no drift from repeated addition
  }
  rep.duration = t;
  return rep;
}

nlohmann::json RunReport::to_json(const ConcreteStateMachine& csm) const {
  nlohmann::json j;
  j["outcome"] = outcome;
  j["end_state"] = end_state;
  j["duration"] = duration;
  j["platform"] = csm.report.platform;
  j["grip_force"] = csm.report.grip_force;
  j["fallbacks"] = csm.report.fallbacks;
  auto& v = j["states"] = nlohmann::json::array();
  for (const auto& s : visits)
    v.push_back({{"state", s.state}, {"enter", s.enter}, {"leave", s.leave},
                 {"transition_line", s.transition_line}, {"conditions", s.fired}});
  auto& tr = j["trace"];
  tr["time"] = trace_time;
  std::vector<std::string> names;
  for (int s : trace_state) names.push_back(csm.states[s].name);
  tr["state"] = names;
  for (std::size_t k = 0; k < trace_names.size(); ++k) {
    nlohmann::json col = nlohmann::json::array();
    for (const auto& row : trace_values) {
      const auto& d = row[k];
      if (d.size() == 1) col.push_back(d[0]);
      else col.push_back(d);
    }
    tr["sensors"][trace_names[k]] = col;
  }
  return j;
}

}  // namespace graspml::action
