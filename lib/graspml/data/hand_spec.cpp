#include "graspml/data/hand_spec.hpp"

#include <filesystem>
#include <set>

#include "graspml/util/config.hpp"
#include "graspml/util/error.hpp"

namespace graspml::data {
namespace fs = std::filesystem;
using nlohmann::json;

int HandSpec::taxel_count() const {
  int n = 0;
  for (const auto& s : sensors) n += s.taxel_count();
  return n;
}

std::optional<std::size_t> HandSpec::sensor_index(const std::string& n) const {
  for (std::size_t i = 0; i < sensors.size(); ++i)
    if (sensors[i].name == n) return i;
  return std::nullopt;
}

std::optional<std::size_t> HandSpec::joint_index(const std::string& n) const {
  for (std::size_t i = 0; i < joints.size(); ++i)
    if (joints[i].name == n) return i;
  return std::nullopt;
}

std::vector<std::string> HandSpec::sensor_names() const {
  std::vector<std::string> r;
  for (const auto& s : sensors) r.push_back(s.name);
  return r;
}

std::vector<std::string> HandSpec::joint_names() const {
  std::vector<std::string> r;
  for (const auto& j : joints) r.push_back(j.name);
  return r;
}

static bool valid_name(const std::string& n) {
  if (n.empty() || n.size() > 64) return false;
  for (char c : n)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-')) return false;
  return true;
}

void HandSpec::validate(const std::string& where) const {
  if (name.empty()) throw DataError(where, "hand spec has no name");
  if (sensors.empty() && joints.empty()) throw DataError(where, "hand spec '" + name + "' has neither sensors nor joints");
  std::set<std::string> seen;
  for (const auto& s : sensors) {
    if (!valid_name(s.name))
      throw DataError(where, "sensor name '" + s.name + "' must be 1-64 letters, digits, '_' or '-'");
    if (!seen.insert(s.name).second) throw DataError(where, "sensor name '" + s.name + "' appears twice");
    if (s.rows <= 0 || s.cols <= 0 || s.rows > 4096 || s.cols > 4096)
      throw DataError(where, "sensor '" + s.name + "': rows and cols must be in 1..4096, got " +
                                 std::to_string(s.rows) + "x" + std::to_string(s.cols));
    if (!(s.full_scale >= 0)) throw DataError(where, "sensor '" + s.name + "': full_scale must be >= 0");
    std::set<std::pair<int, int>> cells;
    for (std::size_t e = 0; e < s.layout.size(); ++e) {
      auto [r, c] = s.layout[e];
      if (r < 0 || r >= s.rows || c < 0 || c >= s.cols)
        throw DataError(where, "sensor '" + s.name + "': layout electrode " + std::to_string(e) + " maps to (" +
                                   std::to_string(r) + ", " + std::to_string(c) + "), outside its " +
                                   std::to_string(s.rows) + "x" + std::to_string(s.cols) + " matrix");
      if (!cells.insert({r, c}).second)
        throw DataError(where, "sensor '" + s.name + "': layout maps two electrodes to cell (" + std::to_string(r) +
                                   ", " + std::to_string(c) + ")");
    }
  }
  seen.clear();
  for (const auto& j : joints) {
    if (!valid_name(j.name))
      throw DataError(where, "joint name '" + j.name + "' must be 1-64 letters, digits, '_' or '-'");
    if (!seen.insert(j.name).second) throw DataError(where, "joint name '" + j.name + "' appears twice");
    if (j.lower > j.upper) throw DataError(where, "joint '" + j.name + "': lower limit above upper limit");
  }
}

json HandSpec::to_json() const {
  json j;
  j["name"] = name;
  j["description"] = description;
  j["sensors"] = json::array();
  for (const auto& s : sensors) {
    json js = {{"name", s.name}, {"rows", s.rows}, {"cols", s.cols}, {"full_scale", s.full_scale},
               {"unit", s.unit}, {"location", s.location}};
    if (s.view_row >= 0) js["view"] = {s.view_row, s.view_col};
    if (!s.layout.empty()) {
      js["layout"] = json::array();
      for (auto [r, c] : s.layout) js["layout"].push_back({r, c});
    }
    j["sensors"].push_back(js);
  }
  j["joints"] = json::array();
  for (const auto& jt : joints)
    j["joints"].push_back({{"name", jt.name}, {"unit", jt.unit}, {"lower", jt.lower}, {"upper", jt.upper}});
  return j;
}

namespace {
template <class T>
T field(const json& j, const char* key, const std::string& where, const std::string& ctx, bool required,
        T fallback = T{}) {
  if (!j.contains(key)) {
    if (required) throw DataError(where, ctx + ": missing field '" + key + "'");
    return fallback;
  }
  try {
    return j.at(key).get<T>();
  } catch (const json::exception&) {
    throw DataError(where, ctx + ": field '" + key + "' has the wrong type (" + j.at(key).type_name() + ")");
  }
}
}  // namespace

HandSpec HandSpec::from_json(const json& j, const std::string& where) {
  if (!j.is_object()) throw DataError(where, "hand spec must be a JSON object");
  HandSpec h;
  h.name = field<std::string>(j, "name", where, "hand spec", true);
  h.description = field<std::string>(j, "description", where, "hand spec", false);
  if (j.contains("sensors")) {
    if (!j["sensors"].is_array()) throw DataError(where, "hand spec: 'sensors' must be an array");
    for (std::size_t i = 0; i < j["sensors"].size(); ++i) {
      const json& js = j["sensors"][i];
      std::string ctx = "sensors[" + std::to_string(i) + "]";
      if (!js.is_object()) throw DataError(where, ctx + " must be an object");
      TactileSensorSpec s;
      s.name = field<std::string>(js, "name", where, ctx, true);
      ctx += " ('" + s.name + "')";
      s.rows = field<int>(js, "rows", where, ctx, true);
      s.cols = field<int>(js, "cols", where, ctx, true);
      s.full_scale = field<double>(js, "full_scale", where, ctx, false, 0.0);
      s.unit = field<std::string>(js, "unit", where, ctx, false);
      s.location = field<std::string>(js, "location", where, ctx, false);
      if (js.contains("view")) {
        auto v = field<std::vector<int>>(js, "view", where, ctx, true);
        if (v.size() != 2) throw DataError(where, ctx + ": 'view' must be [row, col]");
        s.view_row = v[0];
        s.view_col = v[1];
      }
      if (js.contains("layout")) {
        auto lay = field<std::vector<std::vector<int>>>(js, "layout", where, ctx, true);
        for (auto& cell : lay) {
          if (cell.size() != 2) throw DataError(where, ctx + ": each layout entry must be [row, col]");
          s.layout.emplace_back(cell[0], cell[1]);
        }
      }
      h.sensors.push_back(std::move(s));
    }
  }
  if (j.contains("joints")) {
    if (!j["joints"].is_array()) throw DataError(where, "hand spec: 'joints' must be an array");
    for (std::size_t i = 0; i < j["joints"].size(); ++i) {
      const json& jj = j["joints"][i];
      std::string ctx = "joints[" + std::to_string(i) + "]";
      if (!jj.is_object()) throw DataError(where, ctx + " must be an object");
      JointSpec js;
      js.name = field<std::string>(jj, "name", where, ctx, true);
      js.unit = field<std::string>(jj, "unit", where, ctx, false);
      js.lower = field<double>(jj, "lower", where, ctx, false, 0.0);
      js.upper = field<double>(jj, "upper", where, ctx, false, 0.0);
      h.joints.push_back(std::move(js));
    }
  }
  h.validate(where);
  return h;
}

HandSpec HandSpec::load(const std::string& name_or_path) {
  std::string path = name_or_path;
  std::error_code ec;
  if (!(name_or_path.find('/') != std::string::npos || name_or_path.ends_with(".json")) ||
      !fs::exists(name_or_path, ec)) {
    std::string cand = util::config_path("hands/" + name_or_path + ".json");
    if (fs::exists(cand, ec)) {
      path = cand;
    } else if (!fs::exists(name_or_path, ec)) {
      auto known = known_hands();
      std::string hint = util::did_you_mean(name_or_path, known);
      std::string list;
      for (auto& k : known) list += (list.empty() ? "" : ", ") + k;
      throw UsageError("unknown hand '" + name_or_path + "'" + (hint.empty() ? "" : " (did you mean '" + hint + "'?)") +
                       "; known hands: " + list);
    }
  }
  return from_json(util::load_json_file(path), path);
}

std::vector<std::string> HandSpec::known_hands() {
  std::vector<std::string> r;
  std::error_code ec;
  for (auto& e : fs::directory_iterator(util::config_path("hands"), ec))
    if (e.path().extension() == ".json") r.push_back(e.path().stem().string());
  std::sort(r.begin(), r.end());
  return r;
}

bool HandSpec::compatible_with(const HandSpec& o, std::string* diff, bool strict) const {
  auto fail = [&](const std::string& d) {
    if (diff) *diff = d;
    return false;
  };
  if (sensors.size() != o.sensors.size())
    return fail("sensor count " + std::to_string(sensors.size()) + " vs " + std::to_string(o.sensors.size()));
  for (std::size_t i = 0; i < sensors.size(); ++i) {
    const auto &a = sensors[i], &b = o.sensors[i];
    if (a.name != b.name) return fail("sensor " + std::to_string(i) + " is '" + a.name + "' vs '" + b.name + "'");
    if (a.rows != b.rows || a.cols != b.cols)
      return fail("sensor '" + a.name + "' is " + std::to_string(a.rows) + "x" + std::to_string(a.cols) + " vs " +
                  std::to_string(b.rows) + "x" + std::to_string(b.cols));
    if (strict && (a.full_scale != b.full_scale || a.unit != b.unit))
      return fail("sensor '" + a.name + "' full scale/unit differ");
  }
  if (joints.size() != o.joints.size())
    return fail("joint count " + std::to_string(joints.size()) + " vs " + std::to_string(o.joints.size()));
  for (std::size_t i = 0; i < joints.size(); ++i)
    if (joints[i].name != o.joints[i].name)
      return fail("joint " + std::to_string(i) + " is '" + joints[i].name + "' vs '" + o.joints[i].name + "'");
  return true;
}

}  // namespace graspml::data
