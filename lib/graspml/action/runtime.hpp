#pragma once
/// The high-level controller of thesis 3.3: runs a CSM on a platform's world
/// until an end state, synchronising controllers, arbitrator, actuators and
/// transitions, and reports the traversed states with times (and, for
/// failure analysis as in 3.4.2, sensor traces).
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "graspml/action/csm.hpp"

namespace graspml::action {

/// The on-line interface of a platform (Fig. 3.7): its sensors and actuators,
/// and time. A simulated world advances by step(); a real one would wait.
class World {
 public:
  virtual ~World() = default;
  /// Writes every sensor (the runtime adds "clock" and "state_time").
  virtual void sense(SensorBus& bus) = 0;
  virtual ArmActuator& arm() = 0;
  virtual HandActuator& hand() = 0;
  virtual void step(double dt) = 0;
  /// Facts about the world for the run log (e.g. the actual object mass).
  virtual nlohmann::json info() const { return nlohmann::json::object(); }
};

struct RunOptions {
  double dt = 0.01;        ///< control period [s]
  double max_time = 120;   ///< give up (outcome "time_limit") after this
  std::size_t trace_every = 1;  ///< record the sensor trace every n-th step
};

struct StateVisit {
  std::string state;
  double enter = 0, leave = 0;  ///< [s]; leave == enter for the end state
  int transition_line = 0;      ///< ASM line of the transition that left it (0: none)
  std::vector<std::string> fired;  ///< its conditions
};

struct RunReport {
  std::string outcome;  ///< "success", "failure" or "time_limit"
  std::string end_state;
  double duration = 0;
  std::vector<StateVisit> visits;
  /// Sampled sensors: time, state index, and every sensor's data.
  std::vector<double> trace_time;
  std::vector<int> trace_state;
  std::vector<std::string> trace_names;             ///< sensor types
  std::vector<std::vector<std::vector<double>>> trace_values;  ///< [sample][sensor][..]
  nlohmann::json to_json(const ConcreteStateMachine& csm) const;
};

/// Runs `csm` from its start state. Per step: sense; if the state is an end
/// state stop; else the first transition whose conditions ALL hold fires
/// (entering the destination resets its time and calls enter() on its
/// controllers); else every controller's output is arbitrated per actuator
/// and sent, and the world steps by dt.
RunReport run_csm(ConcreteStateMachine& csm, World& world, const RunOptions& opt = {});

}  // namespace graspml::action
