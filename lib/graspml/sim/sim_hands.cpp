#include "graspml/sim/sim_hands.hpp"

#include <algorithm>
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
  // The joint range stops each pad 2 mm short of the centre, so the two
  // fingers can never touch; yet their bounding spheres overlap in most
  // grasps, and MuJoCo then tested all 87 x 87 geom pairs between them on
  // every step (two thirds of a box grasp's collision time). Excluding the pair
  // changes no contact (test SimPjg.FasterCollisionKeepsTheSameBits).
  if (h.value("exclude_finger_pair", true))
    L.contact_xml = "<exclude body1=\"finger_left\" body2=\"finger_right\"/>\n";
  L.closing.push_back({"a_grip", "j_left", 0.0, open / 2, 0.1, 2.0});
  L.body_xml = b.str();
  L.actuator_xml = a.str();
  L.sensor_xml = s.str();
  L.joints.push_back({open, {{"j_left", -1.0}, {"j_right", -1.0}}});
  L.reach = half_len + tip;
  (void)strategy;
  return L;
}

HandLayout build_3f(const json& h, const std::string& strategy, int condim) {
  // An SDH-like hand (thesis 4.5.1): thumb opposite two fingers whose bases
  // turn together by j0 (0 = parallel to each other, facing the thumb; 60 deg
  // = tripod); each finger a proximal and a distal hinge; 13x6 taxels on each
  // distal link and, optionally, 14x6 on each proximal link. Finger axes and
  // taxel rows point along +z (towards the object); row 0 is at the tip.
  HandLayout L;
  const double p = h.at("pitch"), r = p / 2;
  const int drows = h.at("distal_rows"), prows = h.at("proximal_rows"), cols = h.at("cols");
  const bool prox = h.value("proximal_sensors", false);
  const double Lp = h.at("proximal_length"), Ld = h.at("distal_length"), base = h.at("base_offset");
  const double fm = h.at("finger_mass"), mu = h.at("hand_friction");
  const double kp_p = h.at("proximal_kp"), kp_d = h.at("distal_kp"), damp = h.at("joint_damping");
  const double half_w = cols * p / 2, t = 0.006;
  const json& pre = h.at("preshape_j0_deg");
  // Per-strategy finger preshape (hand.finger_preshape.<strategy>): any of
  // proximal/distal_open/closed/speed and thumb_force_factor, else the hand's
  // defaults. The SDH's own top ("spherical") grasp spreads the proximal links
  // and holds the distal links bent so that the fingertips close horizontally
  // below the palm; only the proximal joints close.
  const json* fp = nullptr;
  if (h.contains("finger_preshape") && h["finger_preshape"].contains(strategy)) fp = &h["finger_preshape"][strategy];
  auto hv = [&](const char* key, double def) {
    if (fp && fp->contains(key)) return fp->at(key).get<double>();
    return h.value(key, def);
  };
  // G (the grasp centre, the hand frame's origin) lies palm_distance in front
  // of the palm: where the pads close in this preshape.
  const double palm = hv("palm_distance", h.at("palm_distance").get<double>());
  // The thumb opposes two fingers: with equal torque limits it would be pushed back.
  const double thumb_factor = hv("thumb_force_factor", 2.0);
  const double j0 = pre.value(strategy, 0.0) * 3.14159265358979323846 / 180.0;
  std::ostringstream b, a, s, e, c;
  b.precision(9);
  a.precision(9);
  b << "<geom name=\"palm\" type=\"box\" size=\"" << v3(base + 0.02, base + 0.02, 0.01) << "\" pos=\""
    << v3(0, 0, -palm - 0.01) << "\" condim=\"" << condim << "\" friction=\"" << mu << " 0.005 0.0001\"/>\n";
  struct Finger {
    std::string name;
    double x, y;
    double turn;  // sign of the base rotation by j0; 0 = fixed (thumb)
  };
  const Finger fingers[3] = {{"f1", -base, base * 0.8, -1}, {"thumb", base, 0, 0}, {"f3", -base, -base * 0.8, +1}};
  auto link = [&](const std::string& nm, double len, int rows, bool sensed) {
    // Link along +z from the joint; inner face (towards the object) at +x.
    b << "<geom name=\"link_" << nm << "\" type=\"box\" size=\"" << v3(t / 2, half_w + 0.002, len / 2) << "\" pos=\""
      << v3(-2 * r - t / 2, 0, len / 2) << "\" condim=\"" << condim << "\" friction=\"" << mu
      << " 0.005 0.0001\" mass=\"0\"/>\n";
    if (sensed) {
      taxel_pad(b, s, nm, rows, cols, p, len / 2, 1.0, condim, mu);
      L.sensors.push_back({nm, rows, cols});
    }
  };
  for (const auto& f : fingers) {
    // Base frame: x = inward (towards the hand axis), z = approach.
    b << "<body name=\"base_" << f.name << "\" pos=\"" << v3(f.x, f.y, -palm) << "\" euler=\"0 0 "
      << (f.x > 0 ? 3.14159265358979323846 : 0.0) << "\">\n";
    if (f.turn != 0) {
      const std::string jn = f.name == "f1" ? "j0_rotation" : "j0_f3";
      b << "<joint name=\"" << jn << "\" type=\"hinge\" axis=\"0 0 " << f.turn << "\" range=\"0 1.5708\" limited=\"true\" "
        << "damping=\"0.5\" armature=\"0.01\"/>\n";
      b << "<inertial pos=\"0 0 0\" mass=\"0.02\" diaginertia=\"1e-5 1e-5 1e-5\"/>\n";
    }
    b << "<body name=\"prox_" << f.name << "\">\n"
      << "<joint name=\"jp_" << f.name << "\" type=\"hinge\" axis=\"0 1 0\" range=\"-0.6 1.6\" limited=\"true\" damping=\""
      << damp << "\" armature=\"0.001\"/>\n"
      << "<inertial pos=\"" << v3(-0.005, 0, Lp / 2) << "\" mass=\"" << fm << "\" diaginertia=\"4e-5 4e-5 1e-5\"/>\n";
    link(f.name + "_proximal", Lp, prows, prox);
    b << "<body name=\"dist_" << f.name << "\" pos=\"" << v3(0, 0, Lp) << "\">\n"
      << "<joint name=\"jd_" << f.name << "\" type=\"hinge\" axis=\"0 1 0\" range=\"-0.3 1.6\" limited=\"true\" damping=\""
      << damp << "\" armature=\"0.001\"/>\n"
      << "<inertial pos=\"" << v3(-0.005, 0, Ld / 2) << "\" mass=\"" << fm * 0.7 << "\" diaginertia=\"2e-5 2e-5 5e-6\"/>\n";
    link(f.name + "_distal", Ld, drows, true);
    b << "</body>\n</body>\n</body>\n";
    // The palm does not collide with the proximal links: on the SDH the
    // proximal joint sits in a housing above the palm, so a spread finger
    // (negative proximal angle) swings clear of it. Without this the palm box
    // pushed spread fingers inwards before any contact.
    if (h.value("palm_excludes_proximal", false))
      c << "<exclude body1=\"hand\" body2=\"prox_" << f.name << "\"/>\n";
    for (const char* part : {"p", "d"}) {
      const std::string j = std::string("j") + part + "_" + f.name;
      a << "<position name=\"a_" << j << "\" joint=\"" << j << "\" kp=\"" << (part[0] == 'p' ? kp_p : kp_d)
        << "\" forcelimited=\"true\" forcerange=\"-1 1\"/>\n";
      const bool is_p = part[0] == 'p';
      L.closing.push_back({"a_" + j, j, is_p ? hv("proximal_open", -0.3) : hv("distal_open", 0.0),
                           is_p ? hv("proximal_closed", 1.4) : hv("distal_closed", 1.4),
                           is_p ? hv("proximal_speed", 1.2) : hv("distal_speed", 1.2),
                           (is_p ? Lp + Ld / 2 : Ld / 2) * (f.turn == 0 ? thumb_factor : 1.0)});
    }
  }
  // The two fingers turn together (one j0 motor, like the SDH).
  a << "<position name=\"a_j0\" joint=\"j0_rotation\" kp=\"20\"/>\n";
  e << "<joint joint1=\"j0_f3\" joint2=\"j0_rotation\" polycoef=\"0 1 0 0 0\"/>\n";
  L.preset.push_back({"a_j0", j0});
  L.body_xml = b.str();
  L.actuator_xml = a.str();
  L.sensor_xml = s.str();
  L.equality_xml = e.str();
  L.contact_xml = c.str();
  // Hand-spec order of sdh.json: with proximal sensors f1_proximal, f1_distal,
  // thumb_proximal, ...; the joints j0, then proximal/distal per f1, thumb, f3.
  L.joints.push_back({0, {{"j0_rotation", 1.0}}});
  for (const char* f : {"f1", "thumb", "f3"}) {
    L.joints.push_back({0, {{std::string("jp_") + f, 1.0}}});
    L.joints.push_back({0, {{std::string("jd_") + f, 1.0}}});
  }
  L.reach = Lp + Ld - palm;
  // Fingertip positions in G along the closing path (the joint targets ramp
  // from open towards closed at their speeds), for the table clearance of
  // approaches from above (SimDriver::sample).
  {
    const double po = hv("proximal_open", -0.3), pc = hv("proximal_closed", 1.4), ps = hv("proximal_speed", 1.2);
    const double dop = hv("distal_open", 0.0), dc = hv("distal_closed", 1.4), ds = hv("distal_speed", 1.2);
    const double T = std::max(std::abs(pc - po) / std::max(ps, 1e-9), std::abs(dc - dop) / std::max(ds, 1e-9));
    for (const auto& f : fingers) {
      const double psi = (f.x > 0 ? 3.14159265358979323846 : 0.0) + f.turn * j0;
      for (int k = 0; k <= 40; ++k) {
        const double tk = T * k / 40.0;
        const double a = po + std::copysign(std::min(ps * tk, std::abs(pc - po)), pc - po);
        const double dd = dop + std::copysign(std::min(ds * tk, std::abs(dc - dop)), dc - dop);
        const double in = Lp * std::sin(a) + Ld * std::sin(a + dd), along = Lp * std::cos(a) + Ld * std::cos(a + dd);
        L.tips.push_back({f.x + in * std::cos(psi), f.y + in * std::sin(psi), -palm + along});
      }
    }
  }
  return L;
}

}  // namespace graspml::sim
