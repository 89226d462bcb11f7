#include "graspml/sim/objects.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "graspml/util/config.hpp"
#include "graspml/util/error.hpp"

namespace graspml::sim {
using nlohmann::json;

static json objects_config() { return util::load_json_file(util::config_path("sim/objects.json")); }

std::vector<std::string> ObjectSpec::known() {
  std::vector<std::string> r;
  // Keep the config alive: a range-for over a member of a temporary dangles
  // (found by AddressSanitizer).
  const json config = objects_config();
  for (auto& [k, v] : config.items())
    if (!k.starts_with("_")) r.push_back(k);
  return r;
}

ObjectSpec ObjectSpec::load(const std::string& name, double scale) {
  const std::string where = util::config_path("sim/objects.json");
  json all = objects_config();
  if (!all.contains(name) || name.starts_with("_")) {
    auto known_names = known();
    std::string hint = util::did_you_mean(name, known_names);
    std::string list;
    for (auto& k : known_names) list += (list.empty() ? "" : ", ") + k;
    throw UsageError("unknown object '" + name + "'" + (hint.empty() ? "" : " (did you mean '" + hint + "'?)") +
                     "; known objects: " + list);
  }
  if (!(scale > 0) || !std::isfinite(scale) || scale > 10)
    throw UsageError("object scale must be in (0, 10], got " + std::to_string(scale));
  const json& o = all[name];
  ObjectSpec s;
  s.name = name;
  s.scale = scale;
  try {
    s.object_class = o.value("class", name);
    s.mass = o.value("mass", 0.3);
    s.friction = o.value("friction", 0.8);
    for (const auto& g : o.at("geoms")) {
      ObjectGeom og;
      og.type = g.at("type").get<std::string>();
      for (double v : g.at("size").get<std::vector<double>>()) og.size.push_back(v * scale);
      auto p = g.value("pos", std::vector<double>{0, 0, 0});
      if (p.size() != 3) throw DataError(where, "object '" + name + "': pos must have 3 values");
      for (int k = 0; k < 3; ++k) og.pos[k] = p[k] * scale;
      std::size_t need = og.type == "box" ? 3 : og.type == "sphere" ? 1 : 2;
      if (og.type != "box" && og.type != "sphere" && og.type != "cylinder" && og.type != "capsule")
        throw DataError(where, "object '" + name + "': geom type '" + og.type + "' is not box/cylinder/sphere/capsule");
      if (og.size.size() != need)
        throw DataError(where, "object '" + name + "': a " + og.type + " needs " + std::to_string(need) + " sizes");
      s.geoms.push_back(og);
    }
    s.grasp_height = o.value("grasp_height", -1.0);
  } catch (const json::exception& e) {
    throw DataError(where, "object '" + name + "': " + e.what());
  }
  if (s.geoms.empty()) throw DataError(where, "object '" + name + "' has no geoms");
  for (const auto& g : s.geoms) {
    double top = 0, r = 0;
    if (g.type == "box") {
      top = g.pos[2] + g.size[2];
      r = std::hypot(std::abs(g.pos[0]) + g.size[0], std::abs(g.pos[1]) + g.size[1]);
    } else if (g.type == "sphere") {
      top = g.pos[2] + g.size[0];
      r = std::hypot(g.pos[0], g.pos[1]) + g.size[0];
    } else if (g.type == "cylinder") {
      top = g.pos[2] + g.size[1];
      r = std::hypot(g.pos[0], g.pos[1]) + g.size[0];
    } else {  // capsule along z
      top = g.pos[2] + g.size[1] + g.size[0];
      r = std::hypot(g.pos[0], g.pos[1]) + g.size[0];
    }
    s.height = std::max(s.height, top);
    s.half_width = std::max(s.half_width, r);
  }
  s.grasp_height = s.grasp_height > 0 ? s.grasp_height * scale : 0.5 * s.height;
  return s;
}

std::string ObjectSpec::mjcf_geoms(int condim) const {
  std::ostringstream os;
  os.precision(9);
  for (std::size_t i = 0; i < geoms.size(); ++i) {
    const auto& g = geoms[i];
    os << "<geom name=\"obj" << i << "\" type=\"" << g.type << "\" size=\"";
    for (std::size_t k = 0; k < g.size.size(); ++k) os << (k ? " " : "") << g.size[k];
    os << "\" pos=\"" << g.pos[0] << " " << g.pos[1] << " " << g.pos[2] << "\" friction=\"" << friction
       << " 0.005 0.0001\" condim=\"" << condim << "\" rgba=\"0.8 0.5 0.2 1\"/>\n";
  }
  return os.str();
}

}  // namespace graspml::sim
