// ASM parser and validator (thesis 3.2.1, Fig. 3.5, Tables 3.1-3.2).
#include "graspml/action/asm.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <deque>
#include <map>
#include <pugixml.hpp>
#include <sstream>

#include "graspml/util/atomic_file.hpp"
#include "graspml/util/config.hpp"
#include "graspml/util/error.hpp"

namespace graspml::action {
namespace {

constexpr const char* kStateNames[] = {"success", "failure", "move", "transport", "grasp", "release"};
constexpr const char* kConditionNames[] = {"success",          "grasp_stable", "grasp_lost",
                                           "finger_contact",   "finger_contact_lost", "timeout",
                                           "collision",        "hardware_failure"};
constexpr const char* kStateProperties[] = {"movement", "hand_shape", "path"};  // Table 3.1
constexpr const char* kObjectFields[] = {"pose", "weight", "shape", "class"};

/// Byte offset -> 1-based line number (pugixml reports offsets).
class LineMap {
 public:
  explicit LineMap(const std::string& text) {
    for (std::size_t i = 0; i < text.size(); ++i)
      if (text[i] == '\n') newlines_.push_back(static_cast<std::ptrdiff_t>(i));
  }
  int line(std::ptrdiff_t offset) const {
    if (offset < 0) return 0;
    return 1 + static_cast<int>(std::lower_bound(newlines_.begin(), newlines_.end(), offset) - newlines_.begin());
  }

 private:
  std::vector<std::ptrdiff_t> newlines_;
};

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r\n");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t\r\n");
  return s.substr(b, e - b + 1);
}

std::vector<std::string> names_of(const char* const* b, const char* const* e) { return {b, e}; }

bool parse_number(const std::string& tok, double& out) {
  if (tok.empty()) return false;
  char* end = nullptr;
  errno = 0;
  out = std::strtod(tok.c_str(), &end);
  return end == tok.c_str() + tok.size() && std::isfinite(out) && errno != ERANGE;
}

struct Parser {
  const std::string& file;
  LineMap lines;
  std::vector<AsmIssue>& issues;

  int line_of(const pugi::xml_node& n) const { return lines.line(n.offset_debug()); }
  void issue(const pugi::xml_node& n, const std::string& msg) { issues.push_back({file, line_of(n), msg}); }

  std::optional<Pose> pose(const pugi::xml_node& n) {
    std::istringstream in(n.child_value());
    std::vector<std::string> toks;
    for (std::string t; in >> t;) toks.push_back(t);
    if (toks.size() != 16) {
      issue(n, "<pose> has " + std::to_string(toks.size()) +
                   " numbers, expected 16 (a 4x4 homogeneous transform, row major)");
      return std::nullopt;
    }
    Pose p;
    p.line = line_of(n);
    for (int i = 0; i < 16; ++i) {
      if (!parse_number(toks[i], p.m[i])) {
        issue(n, "<pose> number " + std::to_string(i + 1) + " is '" + toks[i] + "', expected a finite number");
        return std::nullopt;
      }
    }
    return p;
  }

  void unknown_element(const pugi::xml_node& c, const std::string& context, const std::vector<std::string>& allowed) {
    std::string msg = "unknown " + context + " <" + std::string(c.name()) + ">";
    if (auto s = util::did_you_mean(c.name(), allowed); !s.empty()) msg += " (did you mean '" + s + "'?)";
    std::string list;
    for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
    issues.push_back({file, line_of(c), msg + "; expected one of: " + list});
  }

  void object(const pugi::xml_node& n, ObjectDef& o) {
    o.line = line_of(n);
    const auto allowed = names_of(std::begin(kObjectFields), std::end(kObjectFields));
    for (auto c : n.children()) {
      if (c.type() != pugi::node_element) continue;
      const std::string name = c.name();
      if (name == "pose") {
        if (o.pose) issue(c, "<object> has more than one <pose>");
        o.pose = pose(c);
      } else if (name == "weight") {
        double w = 0;
        const std::string v = trim(c.child_value());
        if (!parse_number(v, w) || w <= 0)
          issue(c, "<weight> is '" + v + "', expected a positive mass in kg");
        else
          o.weight = w;
      } else if (name == "shape") {
        o.shape = trim(c.child_value());
      } else if (name == "class") {
        o.object_class = trim(c.child_value());
      } else {
        unknown_element(c, "object field", allowed);
      }
    }
    if (!o.pose) issue(n, "<object> needs a <pose> (16 numbers, row major)");
    if (!o.weight) issue(n, "<object> needs a <weight> (kg; the translator derives the grasp force from it, 3.2.2)");
  }

  void state(const pugi::xml_node& n, AbstractStateMachine& m) {
    AsmState s;
    s.line = line_of(n);
    s.name = n.attribute("name").value();
    if (s.name.empty()) issue(n, "<state> needs a name attribute");
    const std::string type = n.attribute("type").value();
    if (auto t = state_type_from_string(type)) {
      s.type = *t;
    } else {
      std::string msg = "state '" + s.name + "': unknown type '" + type + "'";
      if (auto sug = util::did_you_mean(type, state_type_names()); !sug.empty()) msg += " (did you mean '" + sug + "'?)";
      issue(n, msg + "; expected success, failure, move, transport, grasp or release");
    }
    if (!s.name.empty() && m.find(s.name) >= 0)
      issue(n, "state '" + s.name + "' is defined twice (first at line " +
                   std::to_string(m.states[m.find(s.name)].line) + ")");
    const auto allowed = names_of(std::begin(kStateProperties), std::end(kStateProperties));
    for (auto c : n.children()) {
      if (c.type() != pugi::node_element) continue;
      const std::string name = c.name();
      if (name == "movement") {
        s.movement = trim(c.child_value());
      } else if (name == "hand_shape") {
        s.hand_shape = trim(c.child_value());
      } else if (name == "path") {
        for (auto pc : c.children()) {
          if (pc.type() != pugi::node_element) continue;
          if (std::string(pc.name()) != "pose") {
            unknown_element(pc, "path element", {"pose"});
            continue;
          }
          if (auto p = pose(pc)) s.path.push_back(*p);
        }
      } else {
        unknown_element(c, "state property", allowed);
      }
    }
    m.states.push_back(std::move(s));
  }

  void transition(const pugi::xml_node& n, AbstractStateMachine& m) {
    AsmTransition t;
    t.line = line_of(n);
    t.origin = n.attribute("origin").value();
    t.destination = n.attribute("destination").value();
    if (t.origin.empty()) issue(n, "<transition> needs an origin attribute");
    if (t.destination.empty()) issue(n, "<transition> needs a destination attribute");
    bool unknown = false;
    for (auto c : n.children()) {
      if (c.type() != pugi::node_element) continue;
      auto k = condition_from_string(c.name());
      if (!k) {
        unknown_element(c, "condition", condition_names());
        unknown = true;
        continue;
      }
      AsmCondition cond;
      cond.kind = *k;
      cond.line = line_of(c);
      std::string sec = c.attribute("seconds").value();
      if (sec.empty()) sec = trim(c.child_value());
      if (!sec.empty()) {
        double v = 0;
        if (*k != ConditionKind::Timeout)
          issue(c, std::string("<") + c.name() + "> takes no value");
        else if (!parse_number(sec, v) || v <= 0)
          issue(c, "<timeout> is '" + sec + "', expected a positive number of seconds");
        else
          cond.seconds = v;
      }
      t.conditions.push_back(cond);
    }
    if (t.conditions.empty() && !unknown)  // an unknown condition was reported already
      issue(n, "transition " + t.origin + " -> " + t.destination +
                   " has no condition (Table 3.2: success, grasp_stable, grasp_lost, ...)");
    m.transitions.push_back(std::move(t));
  }
};

}  // namespace

const char* to_string(StateType t) { return kStateNames[static_cast<int>(t)]; }
const char* to_string(ConditionKind c) { return kConditionNames[static_cast<int>(c)]; }

std::optional<StateType> state_type_from_string(const std::string& s) {
  for (int i = 0; i < 6; ++i)
    if (s == kStateNames[i]) return static_cast<StateType>(i);
  return std::nullopt;
}
std::optional<ConditionKind> condition_from_string(const std::string& s) {
  for (int i = 0; i < 8; ++i)
    if (s == kConditionNames[i]) return static_cast<ConditionKind>(i);
  return std::nullopt;
}
std::vector<std::string> state_type_names() { return names_of(std::begin(kStateNames), std::end(kStateNames)); }
std::vector<std::string> condition_names() { return names_of(std::begin(kConditionNames), std::end(kConditionNames)); }

int AbstractStateMachine::find(const std::string& name) const {
  for (std::size_t i = 0; i < states.size(); ++i)
    if (states[i].name == name) return static_cast<int>(i);
  return -1;
}

AbstractStateMachine parse_asm(const std::string& text, const std::string& file, std::vector<AsmIssue>& issues) {
  pugi::xml_document doc;
  const auto res = doc.load_buffer(text.data(), text.size(), pugi::parse_default, pugi::encoding_utf8);
  Parser p{file, LineMap(text), issues};
  if (!res) {
    throw DataError(file + ":" + std::to_string(p.lines.line(res.offset)),
                    std::string("malformed XML: ") + res.description());
  }
  AbstractStateMachine m;
  m.file = file;
  const auto root = doc.document_element();
  if (std::string(root.name()) != "statemachine")
    throw DataError(file + ":" + std::to_string(p.line_of(root)),
                    "root element is <" + std::string(root.name()) + ">, expected <statemachine> (Fig. 3.5)");
  bool have_object = false;
  for (auto c : root.children()) {
    if (c.type() != pugi::node_element) continue;
    const std::string name = c.name();
    if (name == "object") {
      if (have_object) p.issue(c, "more than one <object>");
      have_object = true;
      p.object(c, m.object);
    } else if (name == "state") {
      p.state(c, m);
    } else if (name == "transition") {
      p.transition(c, m);
    } else if (name == "environment") {
      // 3.2.1: the ASM may describe the environment; not used (as in the thesis' experiments).
    } else {
      p.unknown_element(c, "element", {"object", "state", "transition", "environment"});
    }
  }
  if (!have_object) p.issue(root, "no <object> definition (pose, weight, shape, class)");
  if (m.states.empty()) {
    p.issue(root, "no <state>");
  } else if (auto a = root.attribute("start"); a) {
    m.start = a.value();
    m.start_line = p.line_of(root);
    if (m.find(m.start) < 0) p.issue(root, "unknown start state '" + m.start + "'");
  } else {
    m.start = m.states.front().name;
    m.start_line = m.states.front().line;
  }
  return m;
}

std::string rigid_transform_problem(const Pose& p, double tol) {
  const auto& a = p.m;
  if (std::abs(a[12]) > tol || std::abs(a[13]) > tol || std::abs(a[14]) > tol || std::abs(a[15] - 1) > tol)
    return "last row is not 0 0 0 1";
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      double d = 0;  // (R^T R)_ij
      for (int k = 0; k < 3; ++k) d += a[4 * k + i] * a[4 * k + j];
      if (std::abs(d - (i == j ? 1.0 : 0.0)) > tol) return "rotation part is not orthonormal (R^T R != I)";
    }
  const double det = a[0] * (a[5] * a[10] - a[6] * a[9]) - a[1] * (a[4] * a[10] - a[6] * a[8]) +
                     a[2] * (a[4] * a[9] - a[5] * a[8]);
  if (det < 0) return "rotation part has determinant -1 (a reflection)";
  return "";
}

void validate_asm(const AbstractStateMachine& m, std::vector<AsmIssue>& issues) {
  auto add = [&](int line, const std::string& msg) { issues.push_back({m.file, line, msg}); };
  auto check_pose = [&](const Pose& p, const std::string& what) {
    if (auto why = rigid_transform_problem(p); !why.empty()) add(p.line, what + " is not a rigid transform: " + why);
  };
  if (m.object.pose) check_pose(*m.object.pose, "object pose");
  for (const auto& s : m.states)
    for (const auto& p : s.path) check_pose(p, "path pose of state '" + s.name + "'");

  const int n = static_cast<int>(m.states.size());
  std::vector<std::vector<int>> out(n);
  for (const auto& t : m.transitions) {
    const int o = m.find(t.origin), d = m.find(t.destination);
    if (!t.origin.empty() && o < 0) {
      std::string msg = "transition from unknown state '" + t.origin + "'";
      std::vector<std::string> names;
      for (const auto& s : m.states) names.push_back(s.name);
      if (auto sug = util::did_you_mean(t.origin, names); !sug.empty()) msg += " (did you mean '" + sug + "'?)";
      add(t.line, msg);
    }
    if (!t.destination.empty() && d < 0) {
      std::string msg = "transition to unknown state '" + t.destination + "'";
      std::vector<std::string> names;
      for (const auto& s : m.states) names.push_back(s.name);
      if (auto sug = util::did_you_mean(t.destination, names); !sug.empty()) msg += " (did you mean '" + sug + "'?)";
      add(t.line, msg);
    }
    if (o >= 0 && is_end(m.states[o].type))
      add(t.line, "transition out of end state '" + t.origin + "' (end states stop the machine)");
    if (o >= 0 && d >= 0) out[o].push_back(d);
  }
  for (int i = 0; i < n; ++i)
    if (!is_end(m.states[i].type) && out[i].empty())
      add(m.states[i].line, "state '" + m.states[i].name + "' has no outgoing transition and is not an end state");

  const int start = m.find(m.start);
  if (start < 0) return;

  // Reachability of a success state from the start.
  std::vector<char> seen(n, 0);
  std::deque<int> q{start};
  seen[start] = 1;
  bool success = false;
  while (!q.empty()) {
    const int s = q.front();
    q.pop_front();
    if (m.states[s].type == StateType::Success) success = true;
    for (int d : out[s])
      if (!seen[d]) seen[d] = 1, q.push_back(d);
  }
  if (!success) add(m.start_line, "no path from the start state '" + m.start + "' to a success state");

  // Transport without a grasp: search over (state, holding). Leaving a grasp
  // state means the object is held; leaving a release state means it is not.
  std::vector<int> parent(2 * n, -1);
  std::vector<char> vis(2 * n, 0);
  std::deque<int> bq{2 * start};
  vis[2 * start] = 1;
  std::vector<char> reported(n, 0);
  while (!bq.empty()) {
    const int code = bq.front();
    bq.pop_front();
    const int s = code / 2;
    const bool holding = code % 2;
    if (!holding && m.states[s].type == StateType::Transport && !reported[s]) {
      reported[s] = 1;
      std::vector<std::string> path;
      for (int c = code; c >= 0; c = parent[c]) path.push_back(m.states[c / 2].name);
      std::string p;
      for (auto it = path.rbegin(); it != path.rend(); ++it) p += (p.empty() ? "" : " -> ") + *it;
      add(m.states[s].line, "transport state '" + m.states[s].name +
                                "' is reachable without a grasp (" + p + ")");
      continue;
    }
    const auto type = m.states[s].type;
    const bool next_holding = type == StateType::Grasp ? true : type == StateType::Release ? false : holding;
    for (int d : out[s]) {
      const int nc = 2 * d + (next_holding ? 1 : 0);
      if (!vis[nc]) vis[nc] = 1, parent[nc] = code, bq.push_back(nc);
    }
  }
}

AbstractStateMachine load_asm_text(const std::string& text, const std::string& file) {
  std::vector<AsmIssue> issues;
  auto m = parse_asm(text, file, issues);
  validate_asm(m, issues);
  if (!issues.empty()) {
    std::string msg = issues.front().message;
    for (std::size_t i = 1; i < issues.size(); ++i) msg += "\n" + issues[i].where() + ": " + issues[i].message;
    throw DataError(issues.front().where(), msg);
  }
  return m;
}

AbstractStateMachine load_asm_file(const std::string& path) {
  return load_asm_text(util::read_text(path), path);
}

}  // namespace graspml::action
