#include "graspml/sim/sim_driver.hpp"

#include <mujoco/mujoco.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <span>
#include <mutex>
#include <sstream>

#include "graspml/sim/collision_prefilter.hpp"
#include "graspml/sim/sim_hands.hpp"
#include "graspml/util/config.hpp"
#include "graspml/util/error.hpp"
#include "graspml/util/rng.hpp"

namespace graspml::sim {
using nlohmann::json;

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

// MuJoCo writes warnings to MUJOCO_LOG.TXT in the working folder unless a
// handler is installed. Warnings are still counted in d->warning[], which the
// driver checks after every grasp (contact buffer overflow = a failed grasp).
void quiet_warning(const char*) {}
[[noreturn]] void throwing_error(const char* msg) { throw IoError(std::string("MuJoCo: ") + msg); }

void install_mujoco_handlers() {
  static std::once_flag once;
  std::call_once(once, [] {
    mju_user_warning = quiet_warning;
    mju_user_error = throwing_error;
    set_collision_prefilter(true);
  });
}

struct ModelDeleter {
  void operator()(mjModel* m) const { mj_deleteModel(m); }
};
struct DataDeleter {
  void operator()(mjData* d) const { mj_deleteData(d); }
};
using ModelPtr = std::unique_ptr<mjModel, ModelDeleter>;
using DataPtr = std::unique_ptr<mjData, DataDeleter>;

/// MuJoCo 2.2 has no load-from-string: the MJCF goes through a virtual file system.
mjModel* load_mjcf(const std::string& xml) {
  auto vfs = std::make_unique<mjVFS>();
  mj_defaultVFS(vfs.get());
  if (mj_makeEmptyFileVFS(vfs.get(), "model.xml", static_cast<int>(xml.size() + 1)) != 0)
    throw IoError("MuJoCo: cannot create the in-memory model file");
  int k = mj_findFileVFS(vfs.get(), "model.xml");
  std::memcpy(vfs->filedata[k], xml.c_str(), xml.size() + 1);
  char err[1000] = "";
  mjModel* m = mj_loadXML("model.xml", vfs.get(), err, sizeof(err));
  mj_deleteVFS(vfs.get());
  if (!m) throw DataError("sim model", std::string("MuJoCo rejected the generated model: ") + err);
  return m;
}

double get_num(const json& j, const std::string& path, const std::string& where) {
  const json* p = &j;
  std::size_t start = 0;
  while (true) {
    std::size_t dot = path.find('.', start);
    std::string key = path.substr(start, dot - start);
    if (!p->is_object() || !p->contains(key)) throw DataError(where, "missing parameter '" + path + "'");
    p = &(*p)[key];
    if (dot == std::string::npos) break;
    start = dot + 1;
  }
  if (!p->is_number()) throw DataError(where, "parameter '" + path + "' must be a number");
  return p->get<double>();
}

std::array<double, 2> get_range(const json& j, const std::string& key, const std::string& where) {
  if (!j.contains(key) || !j[key].is_array() || j[key].size() != 2 || !j[key][0].is_number() || !j[key][1].is_number())
    throw DataError(where, "parameter '" + key + "' must be [low, high]");
  return {j[key][0].get<double>(), j[key][1].get<double>()};
}

using Mat3 = std::array<double, 9>;  // row-major
using Vec3 = std::array<double, 3>;

Mat3 matmul(const Mat3& a, const Mat3& b) {
  Mat3 r{};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 3; ++k) r[3 * i + j] += a[3 * i + k] * b[3 * k + j];
  return r;
}
Mat3 rot_axis(int axis, double a) {
  const double c = std::cos(a), s = std::sin(a);
  if (axis == 0) return {1, 0, 0, 0, c, -s, 0, s, c};
  if (axis == 1) return {c, 0, s, 0, 1, 0, -s, 0, c};
  return {c, -s, 0, s, c, 0, 0, 0, 1};
}
Mat3 from_columns(const Vec3& x, const Vec3& y, const Vec3& z) {
  return {x[0], y[0], z[0], x[1], y[1], z[1], x[2], y[2], z[2]};
}
Vec3 cross(const Vec3& a, const Vec3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
Vec3 mat_vec(const Mat3& m, const Vec3& v) {
  return {m[0] * v[0] + m[1] * v[1] + m[2] * v[2], m[3] * v[0] + m[4] * v[1] + m[5] * v[2],
          m[6] * v[0] + m[7] * v[1] + m[8] * v[2]};
}

double smoothstep(double u) {
  u = std::clamp(u, 0.0, 1.0);
  return u * u * (3 - 2 * u);
}

}  // namespace

std::vector<std::string> sim_hand_names() { return {"pjg", "3f"}; }
std::vector<std::string> strategy_names() { return {"side", "top", "spherical", "grid"}; }

struct SimDriver::Impl {
  json cfg;
  std::string where;  // config file for messages
  ObjectSpec obj;
  HandLayout layout;
  data::HandSpec spec;
  std::shared_ptr<const mjModel> base;
  ModelPtr m;
  DataPtr d;
  // ids
  int b_obj = -1, b_lift = -1, b_hand = -1;
  int q_obj = -1, q_approach = -1, dof_lift = -1;
  int a_lift = -1, a_rotx = -1, a_roty = -1, a_approach = -1;
  std::vector<int> a_close, q_close, dof_close;
  std::vector<int> a_preset;
  std::vector<std::vector<int>> sensor_adr;  // [sensor][taxel] -> sensordata index
  std::vector<int> obj_geoms;
  std::vector<char> is_taxel;  // per geom
  std::vector<std::vector<std::pair<int, double>>> joint_terms;
  std::vector<double> joint_offset;
  double mass0 = 1;
  double inertia0[3] = {0, 0, 0};
  // protocol
  double dt = 0.002;
  bool touch_every_step = false;  // sim.touch_every_step (see bind())

  void bind() {
    auto id = [&](mjtObj type, const std::string& n) {
      int i = mj_name2id(m.get(), type, n.c_str());
      if (i < 0) throw DataError("sim model", "missing " + n);
      return i;
    };
    b_obj = id(mjOBJ_BODY, "object");
    b_lift = id(mjOBJ_BODY, "lift");
    b_hand = id(mjOBJ_BODY, "hand");
    q_obj = m->jnt_qposadr[id(mjOBJ_JOINT, "object")];
    q_approach = m->jnt_qposadr[id(mjOBJ_JOINT, "approach")];
    dof_lift = m->jnt_dofadr[id(mjOBJ_JOINT, "lift")];
    a_lift = id(mjOBJ_ACTUATOR, "lift");
    a_rotx = id(mjOBJ_ACTUATOR, "rot_x");
    a_roty = id(mjOBJ_ACTUATOR, "rot_y");
    a_approach = id(mjOBJ_ACTUATOR, "approach");
    a_close.clear();
    q_close.clear();
    dof_close.clear();
    for (auto& c : layout.closing) {
      a_close.push_back(id(mjOBJ_ACTUATOR, c.actuator));
      int j = id(mjOBJ_JOINT, c.joint);
      q_close.push_back(m->jnt_qposadr[j]);
      dof_close.push_back(m->jnt_dofadr[j]);
    }
    a_preset.clear();
    for (auto& p : layout.preset) a_preset.push_back(id(mjOBJ_ACTUATOR, p.actuator));
    sensor_adr.assign(layout.sensors.size(), {});
    is_taxel.assign(m->ngeom, 0);
    for (std::size_t s = 0; s < layout.sensors.size(); ++s) {
      const auto& t = layout.sensors[s];
      for (int r = 0; r < t.rows; ++r)
        for (int c = 0; c < t.cols; ++c) {
          std::string suffix = t.name + "_" + std::to_string(r) + "_" + std::to_string(c);
          sensor_adr[s].push_back(m->sensor_adr[id(mjOBJ_SENSOR, "t_" + suffix)]);
          is_taxel[id(mjOBJ_GEOM, "g_" + suffix)] = 1;
        }
    }
    obj_geoms.clear();
    for (int g = 0; g < m->ngeom; ++g)
      if (m->geom_bodyid[g] == b_obj) obj_geoms.push_back(g);
    joint_terms.clear();
    joint_offset.clear();
    for (auto& jr : layout.joints) {
      joint_offset.push_back(jr.offset);
      std::vector<std::pair<int, double>> terms;
      for (auto& [n, c] : jr.terms) terms.emplace_back(m->jnt_qposadr[id(mjOBJ_JOINT, n)], c);
      joint_terms.push_back(terms);
    }
    mass0 = base->body_mass[b_obj];
    for (int k = 0; k < 3; ++k) inertia0[k] = base->body_inertia[3 * b_obj + k];
    dt = m->opt.timestep;
    // MuJoCo's touch pass costs each of the 168-234 taxel sensors a scan of
    // every contact on its finger body; run on every physics step it was a
    // quarter of a pjg grasp's CPU time, yet the taxels are read only at the
    // recording rate. So mj_step skips sensors and read_touch() computes them
    // when a sample is taken: after mj_step, d->contact, d->efc_force and the
    // site frames still hold the state the step started from, which is what
    // mj_step's own sensor pass would have read, so the readings are the same
    // bits (test SimPjg/Sim3f LazyTouchEqualsTouchOnEveryStep; the switch is
    // sim.touch_every_step).
    touch_every_step = cfg.at("sim").value("touch_every_step", false);
    if (!touch_every_step) m->opt.disableflags |= mjDSBL_SENSOR;
  }

  /// The touch sensors' values for the state the last mj_step started from.
  void read_touch() {
    if (touch_every_step) return;
    m->opt.disableflags &= ~mjDSBL_SENSOR;
    mj_sensorAcc(m.get(), d.get());
    m->opt.disableflags |= mjDSBL_SENSOR;
  }
};

static json load_hand_config(const SimOptions& opt, std::string& where) {
  where = util::config_path("sim/" + opt.hand + ".json");
  json cfg = util::load_json_file(where);
  util::apply_overrides(cfg, opt.sets);
  if (opt.drift) cfg["sensor"]["drift_per_1000"] = *opt.drift;
  return cfg;
}

static std::string build_mjcf(const json& cfg, const ObjectSpec& obj, const HandLayout& L, const std::string& where) {
  const json& s = cfg.at("sim");
  const int condim = static_cast<int>(get_num(cfg, "sim.condim", where));
  std::ostringstream x;
  x.precision(9);
  const json arm = cfg.value("arm", json::object());
  const double skp = arm.value("slide_kp", 20000.0), sdamp = arm.value("slide_damping", 400.0);
  const double hkp = arm.value("hinge_kp", 300.0), hdamp = arm.value("hinge_damping", 10.0);
  const double harm = arm.value("hinge_armature", 0.05);
  x << "<mujoco model=\"graspml\">\n<compiler angle=\"radian\" inertiafromgeom=\"auto\"/>\n"
    << "<option timestep=\"" << get_num(cfg, "sim.timestep", where) << "\" cone=\"elliptic\" impratio=\""
    << get_num(cfg, "sim.impratio", where) << "\" noslip_iterations=\"" << s.value("noslip_iterations", 0) << "\"/>\n"
    << "<size nconmax=\"" << static_cast<int>(get_num(cfg, "sim.nconmax", where)) << "\" njmax=\""
    << static_cast<int>(get_num(cfg, "sim.njmax", where)) << "\"/>\n"
    << "<worldbody>\n<geom name=\"table\" type=\"plane\" size=\"1 1 0.01\" friction=\""
    << s.value("table_friction", 0.5) << " 0.005 0.0001\" condim=\"" << condim << "\"/>\n"
    << "<body name=\"object\" pos=\"0 0 0\">\n<freejoint name=\"object\"/>\n"
    << obj.mjcf_geoms(condim) << "</body>\n"
    // The arm: a lift slide and two world-axis hinges at the grasp centre (for
    // the ±90° rotations), then the hand in its grasp frame with an approach slide.
    << "<body name=\"lift\" pos=\"0 0 0.3\">\n"
    << "<joint name=\"lift\" type=\"slide\" axis=\"0 0 1\" damping=\"" << sdamp << "\" armature=\"1\"/>\n"
    << "<inertial pos=\"0 0 0\" mass=\"1\" diaginertia=\"0.01 0.01 0.01\"/>\n"
    << "<body name=\"wrist\">\n"
    << "<joint name=\"rot_x\" type=\"hinge\" axis=\"1 0 0\" damping=\"" << hdamp << "\" armature=\"" << harm << "\"/>\n"
    << "<joint name=\"rot_y\" type=\"hinge\" axis=\"0 1 0\" damping=\"" << hdamp << "\" armature=\"" << harm << "\"/>\n"
    << "<inertial pos=\"0 0 0\" mass=\"0.2\" diaginertia=\"0.001 0.001 0.001\"/>\n"
    << "<body name=\"hand\">\n"
    << "<joint name=\"approach\" type=\"slide\" axis=\"0 0 1\" damping=\"" << sdamp << "\" armature=\"1\"/>\n"
    << "<inertial pos=\"0 0 -0.05\" mass=\"" << cfg["hand"].value("hand_mass", 0.3)
    << "\" diaginertia=\"0.001 0.001 0.001\"/>\n"
    << L.body_xml << "</body>\n</body>\n</body>\n</worldbody>\n<actuator>\n"
    << "<position name=\"lift\" joint=\"lift\" kp=\"" << skp << "\"/>\n"
    << "<position name=\"rot_x\" joint=\"rot_x\" kp=\"" << hkp << "\"/>\n"
    << "<position name=\"rot_y\" joint=\"rot_y\" kp=\"" << hkp << "\"/>\n"
    << "<position name=\"approach\" joint=\"approach\" kp=\"" << skp << "\"/>\n"
    << L.actuator_xml << "</actuator>\n<contact>\n" << L.contact_xml << "</contact>\n<equality>\n" << L.equality_xml << "</equality>\n<sensor>\n" << L.sensor_xml << "</sensor>\n</mujoco>\n";
  return x.str();
}

SimDriver::SimDriver(const SimOptions& opt) : opt_(opt), impl_(std::make_unique<Impl>()) {
  install_mujoco_handlers();
  auto hands = sim_hand_names();
  if (std::find(hands.begin(), hands.end(), opt.hand) == hands.end()) {
    std::vector<std::string> full;
    for (auto& h : hands) full.push_back("sim:" + h);
    std::string hint = util::did_you_mean("sim:" + opt.hand, full);
    throw UsageError("unknown hand 'sim:" + opt.hand + "'" + (hint.empty() ? "" : " (did you mean '" + hint + "'?)") +
                     "; simulated hands: sim:pjg, sim:3f; bridge: jsonl:- or jsonl:tcp://HOST:PORT");
  }
  auto strategies = strategy_names();
  if (std::find(strategies.begin(), strategies.end(), opt.strategy) == strategies.end()) {
    std::string hint = util::did_you_mean(opt.strategy, strategies);
    throw UsageError("unknown strategy '" + opt.strategy + "'" + (hint.empty() ? "" : " (did you mean '" + hint + "'?)") +
                     "; strategies: side, top, spherical, grid");
  }
  for (auto [name, v] : {std::pair{"mass", opt.mass}, {"friction", opt.friction}, {"force", opt.force}})
    if (v && !(*v > 0 && std::isfinite(*v)))
      throw UsageError(std::string(name) + " must be positive, got " + std::to_string(*v));
  if (opt.drift && !(std::isfinite(*opt.drift) && std::abs(*opt.drift) < 1000))
    throw UsageError("drift must be a finite number (relative sensitivity change per 1000 grasps)");
  Impl& I = *impl_;
  I.cfg = load_hand_config(opt, I.where);
  I.obj = ObjectSpec::load(opt.object, opt.scale);
  const json& rnd = I.cfg.at("randomize");
  for (const char* k : {"force", "mass", "friction"}) {
    auto r = get_range(rnd, k, I.where);
    if (!(r[0] > 0 && r[1] >= r[0]))
      throw UsageError(std::string("randomize.") + k + " must be 0 < low <= high, got [" + std::to_string(r[0]) + ", " +
                       std::to_string(r[1]) + "]");
  }
  if (opt.strategy == "grid") {
    std::vector<int> g = opt.grid;
    if (g.empty()) g = I.cfg.at("strategies").at("grid").at("size").get<std::vector<int>>();
    if (g.size() != 3) throw UsageError("grid size must be NX x NZ x NTHETA (three numbers)");
    for (int v : g)
      if (v <= 0) throw UsageError("grid size must be positive in every dimension, got " + std::to_string(g[0]) + "x" +
                                   std::to_string(g[1]) + "x" + std::to_string(g[2]));
    opt_.grid = g;
  } else if (opt.n == 0) {
    throw UsageError("--n must be at least 1");
  }
  for (const char* k : {"protocol.rate_hz", "protocol.max_shift", "protocol.max_rotation_deg", "sim.timestep"})
    if (!(get_num(I.cfg, k, I.where) > 0)) throw UsageError(std::string(k) + " must be positive");
  for (const char* k : {"sim.nconmax", "sim.njmax"})
    if (!(get_num(I.cfg, k, I.where) >= 1)) throw UsageError(std::string(k) + " must be at least 1");
  const int condim = static_cast<int>(get_num(I.cfg, "sim.condim", I.where));
  if (condim != 1 && condim != 3 && condim != 4 && condim != 6) throw UsageError("sim.condim must be 1, 3, 4 or 6");
  const bool proximal = I.cfg.at("hand").value("proximal_sensors", false);
  I.spec = data::HandSpec::load(I.cfg.at(proximal ? "hand_spec_proximal" : "hand_spec").get<std::string>());
  I.layout = opt.hand == "pjg" ? build_pjg(I.cfg.at("hand"), opt.strategy, condim)
                               : build_3f(I.cfg.at("hand"), opt.strategy, condim);
  const double speed_scale = I.cfg.at("protocol").value("close_speed_scale", 1.0);
  for (auto& c : I.layout.closing) c.speed *= speed_scale;
  if (opt.hand == "pjg")
    for (auto& c : I.layout.closing) c.speed = get_num(I.cfg, "protocol.close_speed", I.where);
  // The hand spec must describe exactly the simulated sensors and joints.
  if (I.spec.sensors.size() != I.layout.sensors.size() || I.spec.joints.size() != I.layout.joints.size())
    throw DataError(I.where, "hand spec '" + I.spec.name + "' does not match the simulated hand's sensors/joints");
  for (std::size_t s = 0; s < I.spec.sensors.size(); ++s)
    if (I.spec.sensors[s].name != I.layout.sensors[s].name || I.spec.sensors[s].rows != I.layout.sensors[s].rows ||
        I.spec.sensors[s].cols != I.layout.sensors[s].cols)
      throw DataError(I.where, "hand spec '" + I.spec.name + "' sensor " + std::to_string(s) +
                                   " does not match the simulated sensor '" + I.layout.sensors[s].name + "'");
  std::string xml = build_mjcf(I.cfg, I.obj, I.layout, I.where);
  I.base = std::shared_ptr<const mjModel>(load_mjcf(xml), [](const mjModel* m) { mj_deleteModel(const_cast<mjModel*>(m)); });
  I.m.reset(mj_copyModel(nullptr, I.base.get()));
  I.d.reset(mj_makeData(I.m.get()));
  I.bind();
}

SimDriver::SimDriver(const SimDriver& o) : opt_(o.opt_), impl_(std::make_unique<Impl>()) {
  Impl& I = *impl_;
  const Impl& O = *o.impl_;
  I.cfg = O.cfg;
  I.where = O.where;
  I.obj = O.obj;
  I.layout = O.layout;
  I.spec = O.spec;
  I.base = O.base;
  I.m.reset(mj_copyModel(nullptr, I.base.get()));
  I.d.reset(mj_makeData(I.m.get()));
  I.bind();
}

SimDriver::~SimDriver() = default;

std::unique_ptr<hw::HandDriver> SimDriver::clone() const { return std::unique_ptr<hw::HandDriver>(new SimDriver(*this)); }
const data::HandSpec& SimDriver::hand() const { return impl_->spec; }
const json& SimDriver::config() const { return impl_->cfg; }
const ObjectSpec& SimDriver::object() const { return impl_->obj; }

std::optional<std::size_t> SimDriver::grasp_count() const {
  if (opt_.strategy == "grid") return static_cast<std::size_t>(opt_.grid[0]) * opt_.grid[1] * opt_.grid[2];
  return opt_.n;
}

TrialParams SimDriver::sample(std::size_t index) const {
  const Impl& I = *impl_;
  const json& st = I.cfg.at("strategies").at(opt_.strategy);
  util::Rng rng = util::Rng::stream(opt_.seed, index);
  TrialParams p;
  auto draw = [&](const char* key, const std::optional<double>& fixed, double nominal, bool grid) {
    auto r = get_range(I.cfg.at("randomize"), key, I.where);
    double u = rng.uniform();  // always drawn, so fixing one value does not shift the others
    if (fixed) return *fixed;
    if (grid) return nominal > 0 ? nominal : 0.5 * (r[0] + r[1]);
    return r[0] + (r[1] - r[0]) * u;
  };
  const bool grid = opt_.strategy == "grid";
  p.force = draw("force", opt_.force, -1, grid);
  p.mass = draw("mass", opt_.mass, I.obj.mass, grid);
  p.friction = draw("friction", opt_.friction, I.obj.friction, grid);
  auto sig = [&](const char* key, int k) {
    if (!st.contains(key)) return 0.0;
    return st[key][k].get<double>();
  };
  auto deg = [&](const char* key) { return st.value(key, 0.0) * kDeg; };
  const double H = I.obj.height;
  Vec3 c{0, 0, I.obj.grasp_height};
  Mat3 R{};
  Vec3 offset{rng.normal(0, sig("offset_sigma", 0)), rng.normal(0, sig("offset_sigma", 1)),
              rng.normal(0, sig("offset_sigma", 2))};
  if (opt_.strategy == "side") {
    const double phi = rng.normal(0, deg("yaw_sigma_deg"));
    const double roll = rng.normal(0, deg("roll_sigma_deg"));
    const double tilt = rng.normal(0, deg("tilt_sigma_deg"));
    Vec3 z{std::cos(phi), std::sin(phi), 0}, x{-std::sin(phi), std::cos(phi), 0};
    R = matmul(matmul(from_columns(x, cross(z, x), z), rot_axis(2, roll)), rot_axis(0, tilt));
    p.info = {{"yaw_deg", phi / kDeg}, {"roll_deg", roll / kDeg}, {"tilt_deg", tilt / kDeg}};
  } else if (opt_.strategy == "top" || grid) {
    double psi, t1 = 0, t2 = 0;
    if (grid) {
      const auto& g = opt_.grid;
      const std::size_t it = index % g[2], iz = (index / g[2]) % g[1], ix = index / (g[2] * g[1]);
      auto lerp = [](std::array<double, 2> r, std::size_t i, int n) {
        return n == 1 ? 0.5 * (r[0] + r[1]) : r[0] + (r[1] - r[0]) * static_cast<double>(i) / (n - 1);
      };
      const double gx = lerp(get_range(st, "x", I.where), ix, g[0]);
      const double gz = lerp(get_range(st, "z", I.where), iz, g[1]);
      // θ is periodic: over a full turn the last grid point would repeat the
      // first (-180° = 180°), so a full turn is split into n steps, not n - 1.
      const auto th_range = get_range(st, "theta_deg", I.where);
      const bool full_turn = std::abs(th_range[1] - th_range[0] - 360.0) < 1e-9;
      const double th = full_turn ? th_range[0] + 360.0 * static_cast<double>(it) / g[2] : lerp(th_range, it, g[2]);
      psi = th * kDeg;
      c = {gx, gz, H - st.value("depth", 0.03)};
      offset = {0, 0, 0};
      // Thesis 5.3.2: x and z span the table plane, θ turns about the vertical.
      p.info = {{"grid", {{"x", gx}, {"z", gz}, {"theta_deg", th}, {"index", {ix, iz, it}}}}};
    } else {
      psi = rng.uniform(-deg("yaw_range_deg"), deg("yaw_range_deg"));
      t1 = rng.normal(0, deg("tilt_sigma_deg"));
      t2 = rng.normal(0, deg("tilt_sigma_deg"));
      c = {0, 0, H - st.value("depth", 0.03)};
      p.info = {{"yaw_deg", psi / kDeg}, {"tilt_deg", {t1 / kDeg, t2 / kDeg}}};
    }
    Vec3 z{0, 0, -1}, x{std::cos(psi), std::sin(psi), 0};
    R = matmul(matmul(from_columns(x, cross(z, x), z), rot_axis(0, t1)), rot_axis(1, t2));
  } else {  // spherical: a random direction on the upper sphere, pointing at the centre
    auto el = get_range(st, "elevation_deg", I.where);
    const double e = rng.uniform(el[0], el[1]) * kDeg, a = rng.uniform(0, 2 * kPi);
    // Roll about the approach axis: 0 keeps the closing direction horizontal.
    const double rr = st.value("roll_range_deg", 90.0) * kDeg;
    const double roll = rng.uniform(-rr, rr);
    Vec3 u{std::cos(e) * std::cos(a), std::cos(e) * std::sin(a), std::sin(e)};
    Vec3 z{-u[0], -u[1], -u[2]}, h{-std::sin(a), std::cos(a), 0};
    R = matmul(from_columns(h, cross(z, h), z), rot_axis(2, roll));
    p.info = {{"elevation_deg", e / kDeg}, {"azimuth_deg", a / kDeg}, {"roll_deg", roll / kDeg}};
  }
  Vec3 o = mat_vec(R, offset);
  for (int k = 0; k < 3; ++k) p.grasp_pos[k] = c[k] + o[k];
  // Table clearance (strategies.<s>.table_clearance): a planner does not drive
  // the fingers into the table. When a fingertip on the closing path would end
  // below this height, the grasp is raised (the approach keeps its direction).
  if (!grid && st.contains("table_clearance") && !I.layout.tips.empty()) {
    const double clear = st.at("table_clearance").get<double>();
    double lowest = 1e9;
    for (const auto& t : I.layout.tips) lowest = std::min(lowest, p.grasp_pos[2] + mat_vec(R, {t[0], t[1], t[2]})[2]);
    const double raise = std::max(0.0, clear - lowest);
    p.grasp_pos[2] += raise;
    p.info["raised"] = raise;
  }
  p.grasp_rot = R;
  p.info["offset"] = {offset[0], offset[1], offset[2]};
  return p;
}

TrialParams SimDriver::grid_params(double x, double z, double theta_deg) const {
  if (opt_.strategy != "grid")
    throw UsageError("grasps at a given relative pose need the grid strategy (driver uses '" + opt_.strategy + "')");
  const Impl& I = *impl_;
  const json& st = I.cfg.at("strategies").at("grid");
  // The same nominal values as sample() gives a grid (fixed value, else the
  // object's default, else the middle of the randomisation range).
  auto nominal = [&](const char* key, const std::optional<double>& fixed, double object_value) {
    if (fixed) return *fixed;
    if (object_value > 0) return object_value;
    auto r = get_range(I.cfg.at("randomize"), key, I.where);
    return 0.5 * (r[0] + r[1]);
  };
  TrialParams p;
  p.force = nominal("force", opt_.force, -1);
  p.mass = nominal("mass", opt_.mass, I.obj.mass);
  p.friction = nominal("friction", opt_.friction, I.obj.friction);
  const double psi = theta_deg * kDeg;
  const Vec3 zg{0, 0, -1}, xg{std::cos(psi), std::sin(psi), 0};
  p.grasp_rot = from_columns(xg, cross(zg, xg), zg);
  p.grasp_pos = {x, z, I.obj.height - st.value("depth", 0.03)};
  p.info = {{"grid", {{"x", x}, {"z", z}, {"theta_deg", theta_deg}}}, {"offset", {0.0, 0.0, 0.0}}};
  return p;
}

hw::GraspResult SimDriver::record_grasp(std::size_t index) { return run(index, sample(index)).result; }

TrialOutcome SimDriver::run(std::size_t index, const TrialParams& p) {
  Impl& I = *impl_;
  mjModel* m = I.m.get();
  mjData* d = I.d.get();
  const json& pr = I.cfg.at("protocol");
  const json& sn = I.cfg.at("sensor");
  const std::string& W = I.where;
  auto P = [&](const char* k) { return get_num(pr, k, W + " protocol"); };
  TrialOutcome out;
  const std::string gname = "grasp " + std::to_string(index) + " (" + name() + " " + I.obj.name + " " + opt_.strategy + ")";

  // Per-trial edits of the compiled model (no recompile).
  for (int k = 0; k < 3; ++k) m->body_pos[3 * I.b_lift + k] = p.grasp_pos[k];
  mju_mat2Quat(m->body_quat + 4 * I.b_hand, p.grasp_rot.data());
  m->body_mass[I.b_obj] = p.mass;
  for (int k = 0; k < 3; ++k) m->body_inertia[3 * I.b_obj + k] = I.inertia0[k] * p.mass / I.mass0;
  for (int g : I.obj_geoms) m->geom_friction[3 * g] = p.friction;
  for (std::size_t k = 0; k < I.a_close.size(); ++k) {
    const double lim = p.force * I.layout.closing[k].force_per_newton;
    m->actuator_forcerange[2 * I.a_close[k]] = -lim;
    m->actuator_forcerange[2 * I.a_close[k] + 1] = lim;
  }
  mj_setConst(m, d);  // subtree masses etc. follow the edited object mass
  mj_resetData(m, d);
  std::memset(d->warning, 0, sizeof(d->warning));
  const double dist = P("approach_distance");
  d->qpos[I.q_approach] = -dist;
  d->ctrl[I.a_approach] = -dist;
  for (std::size_t k = 0; k < I.a_close.size(); ++k) {
    d->qpos[I.q_close[k]] = I.layout.closing[k].open;
    d->ctrl[I.a_close[k]] = I.layout.closing[k].open;
  }
  for (std::size_t k = 0; k < I.a_preset.size(); ++k) {
    d->ctrl[I.a_preset[k]] = I.layout.preset[k].target;
    d->qpos[m->jnt_qposadr[m->actuator_trnid[2 * I.a_preset[k]]]] = I.layout.preset[k].target;
  }
  // Coupled joints (equality constraints) start consistent.
  for (int e = 0; e < m->neq; ++e)
    if (m->eq_type[e] == mjEQ_JOINT && m->eq_obj2id[e] >= 0)
      d->qpos[m->jnt_qposadr[m->eq_obj1id[e]]] = d->qpos[m->jnt_qposadr[m->eq_obj2id[e]]];
  // Gravity compensation of the arm (the lift slide carries the whole hand).
  const double g = -m->opt.gravity[2];
  d->qfrc_applied[I.dof_lift] = g * (m->body_subtreemass[I.b_lift]);
  mj_forward(m, d);

  // Sampling and sensor model.
  const double dt = I.dt;
  const int every = std::max(1, static_cast<int>(std::lround(1.0 / (P("rate_hz") * dt))));
  util::Rng noise = util::Rng::stream(opt_.seed ^ 0x5E4503A11CEull, index);
  const double fs_force = get_num(sn, "full_scale_force", W + " sensor");
  const double rel = sn.value("noise_relative", 0.0), absn = sn.value("noise_counts", 0.0);
  const double gain_drift = sn.value("session_gain", 1.0) * (1.0 - sn.value("drift_per_1000", 0.0) * index / 1000.0);
  const double hyst = sn.value("hysteresis", 0.0);
  // A session's zero offset (counts on every taxel, also unloaded ones): the
  // pre-contact baseline that the baseline compensation tares away (issue #14).
  const double offset = sn.value("session_offset", 0.0);
  data::GraspSequence seq = data::GraspSequence::for_hand(I.spec);
  std::vector<std::vector<float>> frames(I.spec.sensors.size());
  for (std::size_t s = 0; s < frames.size(); ++s) frames[s].assign(I.spec.sensors[s].taxel_count(), 0.f);
  std::vector<float> jv(I.spec.joints.size());
  double t_rec = 0;
  auto take_sample = [&] {
    I.read_touch();
    for (std::size_t s = 0; s < frames.size(); ++s) {
      const double full = I.spec.sensors[s].full_scale > 0 ? I.spec.sensors[s].full_scale : 1e30;
      const double gain = (I.spec.sensors[s].full_scale > 0 ? full / fs_force : 1.0) * gain_drift;
      for (std::size_t k = 0; k < frames[s].size(); ++k) {
        const double f = d->sensordata[I.sensor_adr[s][k]];
        double v = 0;
        // Noise only on loaded taxels: an unloaded cell of a real array reads 0
        // after the sensor's threshold, which keeps off-object taxels at 0.
        if (f > 0) v = std::clamp(gain * f * (1 + rel * noise.normal()) + absn * noise.normal(), 0.0, full);
        if (offset != 0) v = std::clamp(v + offset, 0.0, full);
        if (hyst > 0) v = std::max(v, static_cast<double>(frames[s][k]) * (1 - hyst));
        // Integer counts for sensors with a full scale (a 12-bit ADC reads
        // integers; it also lets the store compress the images well).
        frames[s][k] = static_cast<float>(I.spec.sensors[s].full_scale > 0 ? std::round(v) : std::round(v * 1e4) / 1e4);
      }
    }
    for (std::size_t j = 0; j < jv.size(); ++j) {
      double v = I.joint_offset[j];
      for (auto [q, c] : I.joint_terms[j]) v += c * d->qpos[q];
      jv[j] = static_cast<float>(v);
    }
    std::vector<std::span<const float>> fr;
    for (auto& f : frames) fr.emplace_back(f);
    seq.push_sample(t_rec, fr, jv);
  };
  int step_count = 0;
  bool recording = false;
  auto step = [&] {
    mj_step(m, d);
    out.max_contacts = std::max<double>(out.max_contacts, d->ncon);
    if (recording) {
      t_rec = ++step_count * dt;  // a multiple of dt, no accumulated rounding
      if (step_count % every == 0) take_sample();
    }
  };
  auto run_for = [&](double T, const std::function<void(double)>& ctl) {
    const int n = static_cast<int>(std::lround(T / dt));
    for (int i = 0; i < n; ++i) {
      ctl((i + 1) * dt / T);
      step();
    }
  };

  // 1. Approach along the grasp frame's z axis.
  run_for(P("approach_time"), [&](double u) { d->ctrl[I.a_approach] = -dist * (1 - smoothstep(u)); });
  // 2. Preshape (targets were set from the start; the hand settles). Recording starts here, before contact.
  recording = true;
  take_sample();
  run_for(pr.value("preshape_time", 0.05), [&](double) {});
  // 3. Guarded close: targets ramp towards closed at the closing speed; the
  //    actuators' force limits cap the grip force at F. Ends when the fingers
  //    stop (contact at the force limit) or at the time limit.
  const double close_min = P("close_min_time"), close_max = P("close_max_time");
  const double settle_v = P("settle_speed"), settle_t = P("settle_time");
  double tc = 0, settled = 0;
  while (tc < close_max) {
    tc += dt;
    for (std::size_t k = 0; k < I.a_close.size(); ++k) {
      const auto& c = I.layout.closing[k];
      const double span = c.closed - c.open;
      const double travel = std::min(c.speed * tc, std::abs(span));
      d->ctrl[I.a_close[k]] = c.open + (span >= 0 ? travel : -travel);
    }
    step();
    bool still = true;
    for (std::size_t k = 0; k < I.dof_close.size(); ++k)
      still &= std::abs(d->qvel[I.dof_close[k]]) < settle_v * std::max(1e-9, I.layout.closing[k].speed / I.layout.closing[0].speed);
    settled = still ? settled + dt : 0;
    if (tc >= close_min && settled >= settle_t) break;
  }
  if (step_count % every != 0) take_sample();  // the last sample is the end of closing
  recording = false;
  // What the hand feels at the end of closing, for diagnostics and tests.
  out.force_image.resize(frames.size());
  I.read_touch();
  for (std::size_t s = 0; s < frames.size(); ++s) {
    out.force_image[s].resize(frames[s].size());
    for (std::size_t k = 0; k < frames[s].size(); ++k) {
      out.force_image[s][k] = d->sensordata[I.sensor_adr[s][k]];
      out.contacts_sensed += out.force_image[s][k] > 0;
    }
  }
  bool unsensed = false;
  for (int c = 0; c < d->ncon; ++c) {
    const int g1 = d->contact[c].geom1, g2 = d->contact[c].geom2;
    const bool o1 = m->geom_bodyid[g1] == I.b_obj, o2 = m->geom_bodyid[g2] == I.b_obj;
    if (o1 == o2) continue;
    const int other = o1 ? g2 : g1;
    if (m->geom_bodyid[other] != 0 && !I.is_taxel[other]) unsensed = true;
  }
  // 4. Hold.
  run_for(P("hold_time"), [&](double) {});
  auto rel_pose = [&](double* pos, double* mat) {
    const double* ph = d->xpos + 3 * I.b_hand;
    const double* Rh = d->xmat + 9 * I.b_hand;
    const double* po = d->xpos + 3 * I.b_obj;
    const double* Ro = d->xmat + 9 * I.b_obj;
    double dp[3] = {po[0] - ph[0], po[1] - ph[1], po[2] - ph[2]};
    mju_mulMatTVec(pos, Rh, dp, 3, 3);
    mju_mulMatTMat(mat, Rh, Ro, 3, 3, 3);
  };
  double p0[3], R0[9];
  rel_pose(p0, R0);
  const double z0 = d->xpos[3 * I.b_obj + 2];
  auto track = [&] {
    double p1[3], R1[9], Rd[9];
    rel_pose(p1, R1);
    out.shift = std::max(out.shift, std::hypot(p1[0] - p0[0], p1[1] - p0[1], p1[2] - p0[2]));
    mju_mulMatTMat(Rd, R0, R1, 3, 3, 3);
    const double cosang = std::clamp((Rd[0] + Rd[4] + Rd[8] - 1) / 2, -1.0, 1.0);
    out.rotation_deg = std::max(out.rotation_deg, std::acos(cosang) / kDeg);
  };
  // Once the object has moved twice the label thresholds its quality is 0
  // whatever follows (quality = 1 − ratio/2, clamped), so the rest of the
  // protocol cannot change label or quality: the trial ends there. Unstable
  // grasps mostly end during the lift, which spares the rotations' 2.4 s of
  // simulated time (docs/record.md, benchmark). Samples are recorded only up
  // to the end of closing, so the sequence is the same either way.
  const double max_shift = P("max_shift"), max_rot = P("max_rotation_deg");
  const bool cut_lost = pr.value("stop_when_lost", true);
  struct Lost {};
  auto lost = [&] { return std::max(out.shift / max_shift, out.rotation_deg / max_rot) >= 2.0; };
  int tick = 0;
  auto tracked = [&](double T, const std::function<void(double)>& ctl) {
    run_for(T, [&](double u) {
      ctl(u);
      if (++tick % 5 == 0) {
        track();
        if (cut_lost && lost()) throw Lost{};
      }
    });
  };
  const double lift_h = P("lift_height");
  const std::vector<std::string> axes = pr.value("rotate_axes", std::vector<std::string>{"x", "y"});
  for (const auto& ax : axes)
    if (ax != "x" && ax != "y") throw UsageError("protocol.rotate_axes: axis '" + ax + "' is not x or y");
  bool ended_early = false;
  try {
    // 5. Lift.
    tracked(P("lift_time"), [&](double u) { d->ctrl[I.a_lift] = lift_h * smoothstep(u); });
    // 6. Rotate ±angle about each axis (thesis: ±90° about two axes): 0 → +a → -a → 0.
    const double ang = P("rotate_deg") * kDeg, Tr = P("rotate_time");
    for (const auto& ax : axes) {
      const int a = ax == "x" ? I.a_rotx : I.a_roty;
      tracked(Tr, [&](double u) { d->ctrl[a] = ang * smoothstep(u); });
      tracked(2 * Tr, [&](double u) { d->ctrl[a] = ang * (1 - 2 * smoothstep(u)); });
      tracked(Tr, [&](double u) { d->ctrl[a] = -ang * (1 - smoothstep(u)); });
    }
    tracked(P("final_hold"), [&](double) {});
    track();
  } catch (const Lost&) {
    ended_early = true;
  }
  // Lifted: the object went up with the hand and is still up (an object lost
  // on the way is not).
  out.lifted = !ended_early && d->xpos[3 * I.b_obj + 2] - z0 > 0.5 * lift_h;

  // Contact-buffer overflow or a blown-up simulation: this grasp is invalid.
  const int nfull = d->warning[mjWARN_CONTACTFULL].number, ncfull = d->warning[mjWARN_CNSTRFULL].number;
  const int nbad = d->warning[mjWARN_BADQACC].number + d->warning[mjWARN_BADQPOS].number + d->warning[mjWARN_BADQVEL].number;
  if (nfull || ncfull || nbad) {
    out.result.status = hw::GraspStatus::Failed;
    std::ostringstream e;
    e << gname << ": ";
    if (nfull || ncfull)
      e << "MuJoCo contact buffers overflowed (" << nfull << " steps with the contact list full, " << ncfull
        << " with the constraint list full; sim.nconmax = " << m->nconmax << ", sim.njmax = " << m->njmax
        << "); contacts were dropped, so the grasp is invalid; raise them with --set sim.nconmax=N --set sim.njmax=N";
    else
      e << "the simulation became unstable (bad accelerations); try a smaller sim.timestep";
    out.result.error = e.str();
    return out;
  }

  const double ratio = std::max(out.shift / max_shift, out.rotation_deg / max_rot);
  out.quality = out.lifted ? std::clamp(1.0 - 0.5 * ratio, 0.0, 1.0) : 0.0;

  char idbuf[32];
  std::snprintf(idbuf, sizeof(idbuf), "%06zu", index);
  seq.id = (opt_.session.empty() ? "s" + std::to_string(opt_.seed) : opt_.session) + "-" + idbuf;
  seq.object = I.obj.name;
  seq.object_class = I.obj.object_class;
  seq.strategy = opt_.strategy;
  seq.session = opt_.session.empty() ? "s" + std::to_string(opt_.seed) : opt_.session;
  seq.label = out.quality > 0.5 ? data::Label::Stable : data::Label::Unstable;
  data::Pose pose;
  pose.x = p.grasp_pos[0];
  pose.y = p.grasp_pos[1];
  pose.z = p.grasp_pos[2];
  double q[4];
  mju_mat2Quat(q, p.grasp_rot.data());
  pose.qw = q[0], pose.qx = q[1], pose.qy = q[2], pose.qz = q[3];
  seq.pose = pose;
  auto r6 = [](double v) { return std::round(v * 1e6) / 1e6; };
  seq.extra = {{"hand", name()},
               {"seed", opt_.seed},
               {"index", index},
               {"scale", I.obj.scale},
               {"force", r6(p.force)},
               {"mass", r6(p.mass)},
               {"friction", r6(p.friction)},
               {"quality", r6(out.quality)},
               {"shift_mm", r6(out.shift * 1000)},
               {"rotation_deg", r6(out.rotation_deg)},
               {"lifted", out.lifted},
               {"protocol_completed", !ended_early},
               {"close_time", r6(tc)},
               {"taxels_loaded", out.contacts_sensed},
               {"unsensed_contact", unsensed},
               {"sensor_gain", r6(gain_drift)},
               {"strategy", p.info}};
  seq.time = seq.time;  // (time stamps start at 0 when recording starts)
  seq.validate(I.spec, gname);
  out.result.status = hw::GraspStatus::Recorded;
  out.result.sequence = std::move(seq);
  return out;
}

}  // namespace graspml::sim

// Shared with arm_sim.cpp (mjcf_compile.hpp): the same handlers and VFS loader.
#include "graspml/sim/mjcf_compile.hpp"
namespace graspml::sim {
mjModel* compile_mjcf(const std::string& xml) {
  install_mujoco_handlers();
  return load_mjcf(xml);
}
}  // namespace graspml::sim
