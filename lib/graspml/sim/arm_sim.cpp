// A simulated hand on a Cartesian arm (thesis 3.4 platforms on MuJoCo).
#include "graspml/sim/arm_sim.hpp"

#include <mujoco/mujoco.h>

#include <cmath>
#include <cstring>
#include <sstream>

#include "graspml/sim/mjcf_compile.hpp"
#include "graspml/util/config.hpp"
#include "graspml/util/error.hpp"

namespace graspml::sim {
using nlohmann::json;

struct ArmSim::Impl {
  ArmSimOptions opt;
  json cfg;
  ObjectSpec obj;
  HandLayout layout;
  data::HandSpec spec;
  mjModel* m = nullptr;
  mjData* d = nullptr;
  int a_arm[4] = {-1, -1, -1, -1};
  int q_arm[4] = {-1, -1, -1, -1};
  int dof_z = -1;
  int b_obj = -1, b_hand = -1, b_arm_z = -1;
  int s_wrist = -1;
  std::vector<int> a_close, q_close;
  std::vector<std::vector<int>> taxel_adr;
  std::vector<char> hand_geom, env_geom;
  std::vector<std::vector<std::pair<int, double>>> joint_terms;
  std::vector<double> joint_offset;
  int faults = 0;

  ~Impl() {
    if (d) mj_deleteData(d);
    if (m) mj_deleteModel(m);
  }
  int id(mjtObj t, const std::string& n) const {
    const int i = mj_name2id(m, t, n.c_str());
    if (i < 0) throw DataError("arm sim model", "missing " + n);
    return i;
  }
};

namespace {

std::string build_xml(const ArmSimOptions& o, const json& cfg, const ObjectSpec& obj, const HandLayout& L) {
  const json& s = cfg.at("sim");
  const int condim = s.at("condim").get<int>();
  std::ostringstream x;
  x.precision(9);
  x << "<mujoco model=\"graspml_arm\">\n<compiler angle=\"radian\" inertiafromgeom=\"auto\"/>\n"
    << "<option timestep=\"" << o.timestep << "\" cone=\"elliptic\" impratio=\"" << s.at("impratio").get<double>()
    << "\" noslip_iterations=\"" << s.value("noslip_iterations", 0) << "\"/>\n"
    << "<size nconmax=\"" << s.at("nconmax").get<int>() << "\" njmax=\"" << s.at("njmax").get<int>() << "\"/>\n"
    << "<worldbody>\n<geom name=\"floor\" type=\"plane\" size=\"3 3 0.01\" friction=\"" << o.table_friction
    << " 0.005 0.0001\" condim=\"" << condim << "\"/>\n";
  for (std::size_t i = 0; i < o.tables.size(); ++i) {
    const auto& t = o.tables[i];
    x << "<geom name=\"table" << i << "\" type=\"box\" size=\"" << t.hx << " " << t.hy << " " << t.top / 2
      << "\" pos=\"" << t.x << " " << t.y << " " << t.top / 2 << "\" friction=\"" << o.table_friction
      << " 0.005 0.0001\" condim=\"" << condim << "\" rgba=\"0.6 0.6 0.6 1\"/>\n";
  }
  x << "<body name=\"object\" pos=\"" << o.object_pos[0] << " " << o.object_pos[1] << " " << o.object_pos[2]
    << "\" euler=\"0 0 " << o.object_yaw << "\">\n<freejoint name=\"object\"/>\n"
    << obj.mjcf_geoms(condim) << "</body>\n";
  // Cartesian arm: three slides and a yaw hinge whose origin is the grasp centre.
  const char* axes[3] = {"1 0 0", "0 1 0", "0 0 1"};
  const char* names[3] = {"arm_x", "arm_y", "arm_z"};
  for (int k = 0; k < 3; ++k)
    x << "<body name=\"" << names[k] << "\">\n<joint name=\"" << names[k] << "\" type=\"slide\" axis=\"" << axes[k]
      << "\" damping=\"" << o.arm_damping << "\" armature=\"1\"/>\n<inertial pos=\"0 0 0\" mass=\""
      << o.arm_link_mass << "\" diaginertia=\"0.01 0.01 0.01\"/>\n";
  x << "<body name=\"wrist\">\n<joint name=\"arm_yaw\" type=\"hinge\" axis=\"0 0 1\" damping=\"" << o.yaw_damping
    << "\" armature=\"" << o.yaw_armature << "\"/>\n"
    << "<inertial pos=\"0 0 0\" mass=\"0.2\" diaginertia=\"0.001 0.001 0.001\"/>\n"
    // G: x = closing (world y at yaw 0), y = up, z = approach (world x at yaw 0).
    << "<body name=\"hand\" pos=\"" << -o.grasp_depth << " 0 0\" xyaxes=\"0 1 0 0 0 1\">\n<site name=\"wrist_ft\" size=\"0.005\"/>\n"
    << "<inertial pos=\"0 0 -0.05\" mass=\"" << cfg.at("hand").value("hand_mass", 0.3)
    << "\" diaginertia=\"0.001 0.001 0.001\"/>\n"
    << L.body_xml << "</body>\n</body>\n</body>\n</body>\n</body>\n</worldbody>\n<actuator>\n";
  for (int k = 0; k < 3; ++k)
    x << "<position name=\"" << names[k] << "\" joint=\"" << names[k] << "\" kp=\"" << o.arm_kp << "\"/>\n";
  x << "<position name=\"arm_yaw\" joint=\"arm_yaw\" kp=\"" << o.yaw_kp << "\"/>\n"
    << L.actuator_xml << "</actuator>\n<equality>\n" << L.equality_xml << "</equality>\n<sensor>\n"
    << L.sensor_xml << "<force name=\"wrist_force\" site=\"wrist_ft\"/>\n</sensor>\n</mujoco>\n";
  return x.str();
}

}  // namespace

ArmSim::ArmSim(const ArmSimOptions& opt) : impl_(std::make_unique<Impl>()) {
  Impl& I = *impl_;
  I.opt = opt;
  if (opt.hand != "pjg" && opt.hand != "3f") throw UsageError("unknown simulated hand '" + opt.hand + "'; expected pjg or 3f");
  if (!(opt.timestep > 0 && opt.timestep <= 0.01)) throw UsageError("sim timestep must be in (0, 0.01] s");
  const std::string where = util::config_path("sim/" + opt.hand + ".json");
  I.cfg = util::load_json_file(where);
  util::apply_overrides(I.cfg, opt.hand_sets);
  I.obj = ObjectSpec::load(opt.object, opt.scale);
  if (opt.mass) {
    if (!(*opt.mass > 0)) throw UsageError("object mass must be positive");
    I.obj.mass = *opt.mass;
  }
  if (opt.friction) I.obj.friction = *opt.friction;
  try {
    const int condim = I.cfg.at("sim").at("condim").get<int>();
    const bool proximal = I.cfg.at("hand").value("proximal_sensors", false);
    I.spec = data::HandSpec::load(I.cfg.at(proximal ? "hand_spec_proximal" : "hand_spec").get<std::string>());
    // "side": the 3f's two fingers parallel, facing the thumb (j0 = 0).
    I.layout = opt.hand == "pjg" ? build_pjg(I.cfg.at("hand"), "side", condim) : build_3f(I.cfg.at("hand"), "side", condim);
    const std::string xml = build_xml(opt, I.cfg, I.obj, I.layout);
    I.m = compile_mjcf(xml);
  } catch (const json::exception& e) {
    throw DataError(where, std::string("arm simulation: ") + e.what());
  }
  I.d = mj_makeData(I.m);
  mjModel* m = I.m;
  mjData* d = I.d;
  const char* names[4] = {"arm_x", "arm_y", "arm_z", "arm_yaw"};
  for (int k = 0; k < 4; ++k) {
    I.a_arm[k] = I.id(mjOBJ_ACTUATOR, names[k]);
    I.q_arm[k] = m->jnt_qposadr[I.id(mjOBJ_JOINT, names[k])];
  }
  I.dof_z = m->jnt_dofadr[I.id(mjOBJ_JOINT, "arm_z")];
  I.b_obj = I.id(mjOBJ_BODY, "object");
  I.b_hand = I.id(mjOBJ_BODY, "hand");
  I.b_arm_z = I.id(mjOBJ_BODY, "arm_z");
  I.s_wrist = m->sensor_adr[I.id(mjOBJ_SENSOR, "wrist_force")];
  for (const auto& c : I.layout.closing) {
    I.a_close.push_back(I.id(mjOBJ_ACTUATOR, c.actuator));
    I.q_close.push_back(m->jnt_qposadr[I.id(mjOBJ_JOINT, c.joint)]);
  }
  if (I.spec.sensors.size() != I.layout.sensors.size())
    throw DataError(where, "hand spec '" + I.spec.name + "' does not match the simulated hand's sensors");
  for (std::size_t s = 0; s < I.layout.sensors.size(); ++s) {
    const auto& t = I.layout.sensors[s];
    if (I.spec.sensors[s].name != t.name || I.spec.sensors[s].rows != t.rows || I.spec.sensors[s].cols != t.cols)
      throw DataError(where, "hand spec '" + I.spec.name + "' sensor " + std::to_string(s) + " differs from '" + t.name + "'");
    std::vector<int> adr;
    for (int r = 0; r < t.rows; ++r)
      for (int c = 0; c < t.cols; ++c)
        adr.push_back(m->sensor_adr[I.id(mjOBJ_SENSOR, "t_" + t.name + "_" + std::to_string(r) + "_" + std::to_string(c))]);
    I.taxel_adr.push_back(adr);
  }
  I.hand_geom.assign(m->ngeom, 0);
  I.env_geom.assign(m->ngeom, 0);
  for (int g = 0; g < m->ngeom; ++g) {
    int b = m->geom_bodyid[g];
    if (b == 0) I.env_geom[g] = 1;
    while (b > 0 && b != I.b_hand) b = m->body_parentid[b];
    if (b == I.b_hand) I.hand_geom[g] = 1;
  }
  for (const auto& jr : I.layout.joints) {
    I.joint_offset.push_back(jr.offset);
    std::vector<std::pair<int, double>> terms;
    for (const auto& [n, c] : jr.terms) terms.emplace_back(m->jnt_qposadr[I.id(mjOBJ_JOINT, n)], c);
    I.joint_terms.push_back(terms);
  }
  // The MJCF gives the object its geoms' density; the mass is set here, with
  // the inertia scaled alike (as SimDriver does per trial).
  const double m0 = m->body_mass[I.b_obj];
  m->body_mass[I.b_obj] = I.obj.mass;
  for (int k = 0; k < 3; ++k) m->body_inertia[3 * I.b_obj + k] *= I.obj.mass / m0;
  mj_setConst(m, d);
  mj_resetData(m, d);
  for (int k = 0; k < 4; ++k) d->qpos[I.q_arm[k]] = d->ctrl[I.a_arm[k]] = opt.arm_start[k];
  for (std::size_t k = 0; k < I.a_close.size(); ++k) {
    d->qpos[I.q_close[k]] = d->ctrl[I.a_close[k]] = I.layout.closing[k].open;
    const double lim = I.layout.closing[k].force_per_newton * 20;  // free motion until a controller sets a limit
    m->actuator_forcerange[2 * I.a_close[k]] = -lim;
    m->actuator_forcerange[2 * I.a_close[k] + 1] = lim;
  }
  for (const auto& p : I.layout.preset) {
    const int a = I.id(mjOBJ_ACTUATOR, p.actuator);
    d->ctrl[a] = p.target;
    d->qpos[m->jnt_qposadr[m->actuator_trnid[2 * a]]] = p.target;
  }
  for (int e = 0; e < m->neq; ++e)  // coupled joints start consistent
    if (m->eq_type[e] == mjEQ_JOINT && m->eq_obj2id[e] >= 0)
      d->qpos[m->jnt_qposadr[m->eq_obj1id[e]]] = d->qpos[m->jnt_qposadr[m->eq_obj2id[e]]];
  // Weight compensation of everything the vertical slide carries (the arm's
  // own controller would do this); a held object's weight is not compensated.
  d->qfrc_applied[I.dof_z] = -m->opt.gravity[2] * m->body_subtreemass[I.b_arm_z];
  std::memset(d->warning, 0, sizeof(d->warning));
  mj_forward(m, d);
}

ArmSim::~ArmSim() = default;

const data::HandSpec& ArmSim::hand_spec() const { return impl_->spec; }
const HandLayout& ArmSim::layout() const { return impl_->layout; }
const ObjectSpec& ArmSim::object() const { return impl_->obj; }
const json& ArmSim::hand_config() const { return impl_->cfg; }
double ArmSim::timestep() const { return impl_->m->opt.timestep; }
double ArmSim::time() const { return impl_->d->time; }

void ArmSim::set_arm(const std::array<double, 4>& sp) {
  for (int k = 0; k < 4; ++k) impl_->d->ctrl[impl_->a_arm[k]] = sp[k];
}

void ArmSim::set_closing(std::size_t k, double target, double force) {
  Impl& I = *impl_;
  const auto& c = I.layout.closing.at(k);
  const double lo = std::min(c.open, c.closed), hi = std::max(c.open, c.closed);
  I.d->ctrl[I.a_close[k]] = std::clamp(target, lo, hi);
  const double lim = std::max(0.0, force) * c.force_per_newton;
  I.m->actuator_forcerange[2 * I.a_close[k]] = -lim;
  I.m->actuator_forcerange[2 * I.a_close[k] + 1] = lim;
}

void ArmSim::step() {
  Impl& I = *impl_;
  mj_step(I.m, I.d);
  const auto& w = I.d->warning;
  if (w[mjWARN_CONTACTFULL].number || w[mjWARN_CNSTRFULL].number || w[mjWARN_BADQACC].number ||
      w[mjWARN_BADQPOS].number || w[mjWARN_BADQVEL].number) {
    ++I.faults;
    std::memset(I.d->warning, 0, sizeof(I.d->warning));
  }
}

std::array<double, 4> ArmSim::arm_q() const {
  std::array<double, 4> r{};
  for (int k = 0; k < 4; ++k) r[k] = impl_->d->qpos[impl_->q_arm[k]];
  return r;
}

std::vector<double> ArmSim::closing_q() const {
  std::vector<double> r;
  for (int q : impl_->q_close) r.push_back(impl_->d->qpos[q]);
  return r;
}

std::vector<double> ArmSim::closing_force() const {
  std::vector<double> r;
  for (int a : impl_->a_close) r.push_back(impl_->d->actuator_force[a]);
  return r;
}

std::vector<std::vector<double>> ArmSim::taxel_forces() const {
  std::vector<std::vector<double>> r;
  for (const auto& adr : impl_->taxel_adr) {
    std::vector<double> v;
    v.reserve(adr.size());
    for (int a : adr) v.push_back(impl_->d->sensordata[a]);
    r.push_back(std::move(v));
  }
  return r;
}

std::vector<double> ArmSim::hand_joints() const {
  const Impl& I = *impl_;
  std::vector<double> r;
  for (std::size_t j = 0; j < I.joint_terms.size(); ++j) {
    double v = I.joint_offset[j];
    for (const auto& t : I.joint_terms[j]) v += t.second * I.d->qpos[t.first];
    r.push_back(v);
  }
  return r;
}

double ArmSim::wrist_force() const {
  const double* f = impl_->d->sensordata + impl_->s_wrist;
  return std::sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2]);
}

double ArmSim::hand_environment_force() const {
  const Impl& I = *impl_;
  double sum = 0;
  for (int c = 0; c < I.d->ncon; ++c) {
    const int g1 = I.d->contact[c].geom1, g2 = I.d->contact[c].geom2;
    if (!((I.hand_geom[g1] && I.env_geom[g2]) || (I.hand_geom[g2] && I.env_geom[g1]))) continue;
    mjtNum f[6];
    mj_contactForce(I.m, I.d, c, f);
    sum += std::abs(f[0]);
  }
  return sum;
}

std::array<double, 3> ArmSim::object_position() const {
  const double* p = impl_->d->xpos + 3 * impl_->b_obj;
  return {p[0], p[1], p[2]};
}

bool ArmSim::object_touches_hand() const {
  const Impl& I = *impl_;
  for (int c = 0; c < I.d->ncon; ++c) {
    const int b1 = I.m->geom_bodyid[I.d->contact[c].geom1], b2 = I.m->geom_bodyid[I.d->contact[c].geom2];
    const int g = b1 == I.b_obj ? I.d->contact[c].geom2 : b2 == I.b_obj ? I.d->contact[c].geom1 : -1;
    if (g >= 0 && I.hand_geom[g]) return true;
  }
  return false;
}

int ArmSim::fault_count() const { return impl_->faults; }

}  // namespace graspml::sim
