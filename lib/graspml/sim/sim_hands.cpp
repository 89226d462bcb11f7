#include "graspml/sim/sim_hands.hpp"

#include <cmath>
#include <sstream>

#include "graspml/util/error.hpp"

namespace graspml::sim {
using nlohmann::json;

namespace {

std::string v3(double a, double b, double c) {
  std::ostringstream os;
  os.precision(9);
  os << a << " " << b << " " << c;
  return os.str();
}

/// Taxel spheres + sites of one rows×cols pad lying in the plane x = 0 of the
/// current body, facing `facing` (+1: +x). Row 0 is at +z (fingertip end),
/// column 0 at -y. Sphere fronts touch x = 0, centres at x = -facing*r.
void taxel_pad(std::ostringstream& body, std::ostringstream& sensors, const std::string& name, int rows, int cols,
               double pitch, double zc, double facing, int condim, double friction) {
  const double r = pitch / 2;
  for (int i = 0; i < rows; ++i)
    for (int j = 0; j < cols; ++j) {
      const double z = zc + ((rows - 1) / 2.0 - i) * pitch;
      const double y = (j - (cols - 1) / 2.0) * pitch;
      const std::string id = name + "_" + std::to_string(i) + "_" + std::to_string(j);
      body << "<geom name=\"g_" << id << "\" type=\"sphere\" size=\"" << r << "\" pos=\"" << v3(-facing * r, y, z)
           << "\" condim=\"" << condim << "\" friction=\"" << friction
           << " 0.005 0.0001\" mass=\"0\" rgba=\"0.2 0.6 0.9 1\"/>\n";
      // The site encloses the sphere with some room in front, so contact points
      // (midway in the penetration) always fall inside.
      body << "<site name=\"s_" << id << "\" type=\"box\" size=\"" << v3(r * 1.3, r, r) << "\" pos=\""
           << v3(-facing * r, y, z) << "\"/>\n";
      sensors << "<touch name=\"t_" << id << "\" site=\"s_" << id << "\"/>\n";
    }
}

}  // namespace

HandLayout build_pjg(const json& h, const std::string& strategy, int condim) {
  HandLayout L;
  const int rows = h.at("rows"), cols = h.at("cols");
  const double p = h.at("pitch"), open = h.at("open_width"), fm = h.at("finger_mass");
  const double kp = h.at("finger_kp"), damp = h.at("finger_damping"), mu = h.at("hand_friction");
  const double gap = h.at("palm_gap"), tip = h.at("tip_length");
  const double r = p / 2, half_len = rows * p / 2, half_w = cols * p / 2;
  std::ostringstream b, a, s;
  b.precision(9);
  a.precision(9);
  // Palm: behind the pads, spans the opening. Collides (an unsensed link).
  const double palm_z = -half_len - gap - 0.01;
  b << "<geom name=\"palm\" type=\"box\" size=\"" << v3(open / 2 + 0.01, half_w + 0.01, 0.01) << "\" pos=\""
    << v3(0, 0, palm_z) << "\" condim=\"" << condim << "\" friction=\"" << mu << " 0.005 0.0001\"/>\n";
  for (int side = 0; side < 2; ++side) {
    const std::string nm = side == 0 ? "left" : "right";
    const double facing = side == 0 ? 1.0 : -1.0;  // left finger at -x faces +x
    b << "<body name=\"finger_" << nm << "\" pos=\"" << v3(-facing * open / 2, 0, 0) << "\">\n";
    b << "<joint name=\"j_" << nm << "\" type=\"slide\" axis=\"" << v3(facing, 0, 0) << "\" range=\"0 "
      << open / 2 - 0.002 << "\" limited=\"true\" damping=\"" << damp << "\" armature=\"0.01\"/>\n";
    b << "<inertial pos=\"" << v3(-facing * 0.005, 0, 0) << "\" mass=\"" << fm << "\" diaginertia=\"2e-5 2e-5 2e-5\"/>\n";
    // Backing plate behind the taxels: does not collide (the taxels do).
    b << "<geom type=\"box\" size=\"" << v3(0.002, half_w, half_len) << "\" pos=\"" << v3(-facing * (2 * r + 0.002), 0, 0)
      << "\" contype=\"0\" conaffinity=\"0\" mass=\"0\" rgba=\"0.3 0.3 0.3 1\"/>\n";
    // Unsensed finger parts: a fingertip beyond row 0 and a base towards the
    // palm, recessed half a taxel radius behind the taxel fronts, so that a
    // grasp too shallow or too deep touches links without sensors.
    const double fx = -facing * (0.5 * r + (2 * r + 0.004 - 0.5 * r) / 2);
    const double fhx = (2 * r + 0.004 - 0.5 * r) / 2;
    b << "<geom name=\"tip_" << nm << "\" type=\"box\" size=\"" << v3(fhx, half_w, tip / 2) << "\" pos=\""
      << v3(fx, 0, half_len + tip / 2) << "\" condim=\"" << condim << "\" friction=\"" << mu
      << " 0.005 0.0001\" mass=\"0\"/>\n";
    b << "<geom name=\"base_" << nm << "\" type=\"box\" size=\"" << v3(fhx, half_w, gap / 2) << "\" pos=\""
      << v3(fx, 0, -half_len - gap / 2) << "\" condim=\"" << condim << "\" friction=\"" << mu
      << " 0.005 0.0001\" mass=\"0\"/>\n";
    taxel_pad(b, s, nm, rows, cols, p, 0.0, facing, condim, mu);
    b << "</body>\n";
    L.sensors.push_back({nm, rows, cols});
  }
  // One opening DOF, like the WRT-102: the right finger is coupled to the left
  // one. With independent force-limited fingers the pair (and the object)
  // would float sideways whenever gravity acts along the closing axis.
  // Coupled, the actuator's force splits over the two pads, so its limit is
  // twice the pad force F.
  a << "<position name=\"a_grip\" joint=\"j_left\" kp=\"" << 2 * kp
    << "\" forcelimited=\"true\" forcerange=\"-10 10\"/>\n";
  L.equality_xml = "<joint joint1=\"j_right\" joint2=\"j_left\" polycoef=\"0 1 0 0 0\"/>\n";
  L.closing.push_back({"a_grip", "j_left", 0.0, open / 2, 0.1, 2.0});
  L.body_xml = b.str();
  L.actuator_xml = a.str();
  L.sensor_xml = s.str();
  L.joints.push_back({open, {{"j_left", -1.0}, {"j_right", -1.0}}});
  L.reach = half_len + tip;
  (void)strategy;
  return L;
}

}  // namespace graspml::sim
namespace graspml::sim {
HandLayout build_3f(const nlohmann::json&, const std::string&, int) { throw UsageError("sim:3f: not available yet"); }
}
