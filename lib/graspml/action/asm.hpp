#pragma once
/// The abstract state machine (ASM) of thesis 3.2.1: an action written once,
/// independent of the robot, as XML exactly in the form of Fig. 3.5 — an
/// `<object>`, `<state name type>` elements with the properties of Table 3.1
/// and `<transition origin destination>` elements whose children are the
/// conditions of Table 3.2 (all of which must hold for the transition to fire).
#include <array>
#include <optional>
#include <string>
#include <vector>

namespace graspml::action {

/// A homogeneous transform written as 16 numbers, row major (Fig. 3.5).
struct Pose {
  std::array<double, 16> m{};
  int line = 0;  ///< line of its <pose> element (0 if built in code)
  double x() const { return m[3]; }
  double y() const { return m[7]; }
  double z() const { return m[11]; }
};

/// The object definition of the ASM; the translator uses it (3.2.2: grasp
/// force from the declared weight).
struct ObjectDef {
  std::optional<Pose> pose;
  std::optional<double> weight;  ///< declared mass in kg (the thesis' "weight", 0.5 kg in 3.4.1)
  std::string shape;             ///< geometric model file, informative only
  std::string object_class;      ///< e.g. "cylinder"
  int line = 0;
};

/// State attributes of 3.2.1.
enum class StateType { Success, Failure, Move, Transport, Grasp, Release };
/// Transition properties of Table 3.2.
enum class ConditionKind {
  Success,
  GraspStable,
  GraspLost,
  FingerContact,
  FingerContactLost,
  Timeout,
  Collision,
  HardwareFailure
};

const char* to_string(StateType t);
const char* to_string(ConditionKind c);
std::optional<StateType> state_type_from_string(const std::string& s);
std::optional<ConditionKind> condition_from_string(const std::string& s);
/// All names, in the order of the thesis' lists (for messages).
std::vector<std::string> state_type_names();
std::vector<std::string> condition_names();
inline bool is_end(StateType t) { return t == StateType::Success || t == StateType::Failure; }

/// One state with the properties of Table 3.1 (each optional).
struct AsmState {
  std::string name;
  StateType type = StateType::Move;
  std::string movement;    ///< "free" or "guarded" in Fig. 3.5
  std::string hand_shape;  ///< "open", "pinch_grasp_preshape", "pinch_grasp", "cylindrical_grasp", ...
  std::vector<Pose> path;  ///< end-effector waypoints
  int line = 0;
};

struct AsmCondition {
  ConditionKind kind = ConditionKind::Success;
  /// Only for timeout: `<timeout seconds="5"/>` (or `<timeout>5</timeout>`);
  /// absent means the runtime's default.
  std::optional<double> seconds;
  int line = 0;
};

struct AsmTransition {
  std::string origin, destination;
  std::vector<AsmCondition> conditions;  ///< conjunction (3.3 TRANSITION)
  int line = 0;
};

/// The whole ASM. The start state is the `start` attribute of
/// `<statemachine>` if given, else the first `<state>` in the file (Fig. 3.5
/// begins with "approach").
struct AbstractStateMachine {
  std::string file;  ///< for messages
  ObjectDef object;
  std::vector<AsmState> states;
  std::vector<AsmTransition> transitions;
  std::string start;
  int start_line = 0;

  /// Index of the state called `name`, or -1.
  int find(const std::string& name) const;
};

/// One problem in an ASM file, located at `file:line`.
struct AsmIssue {
  std::string file;
  int line = 0;
  std::string message;
  std::string where() const { return file + ":" + std::to_string(line); }
};

/// Parses XML text (`file` names it in messages). Structural problems (unknown
/// element, state type or condition, missing attribute, pose that is not 16
/// numbers) are appended to `issues` and parsing continues, so that one run
/// of `validate` lists them all. Malformed XML throws DataError("file:line").
AbstractStateMachine parse_asm(const std::string& text, const std::string& file, std::vector<AsmIssue>& issues);

/// Semantic checks (3.2.1): transitions name existing states, every pose is a
/// rigid transform, a success state is reachable from the start, end states
/// have no outgoing transitions, every other state has one, and no transport
/// state is reachable along a path on which the object was not grasped since
/// the last release. Appends to `issues`.
void validate_asm(const AbstractStateMachine& asm_, std::vector<AsmIssue>& issues);

/// parse_asm + validate_asm; throws DataError (where = first issue's
/// file:line) listing every issue, one per line.
AbstractStateMachine load_asm_text(const std::string& text, const std::string& file);
/// Reads `path` (IoError if unreadable) and calls load_asm_text.
AbstractStateMachine load_asm_file(const std::string& path);

/// Why a 4x4 matrix is not a rigid transform (empty if it is): rotation part
/// orthonormal with determinant +1 within `tol`, last row 0 0 0 1.
std::string rigid_transform_problem(const Pose& p, double tol = 1e-4);

}  // namespace graspml::action
