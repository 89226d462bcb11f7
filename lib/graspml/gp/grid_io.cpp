#include "graspml/gp/grid_io.hpp"

#include <cmath>
#include <fstream>
#include <iostream>
#include <sstream>

#include "graspml/data/csv.hpp"
#include "graspml/data/grasp_store.hpp"
#include "graspml/util/atomic_file.hpp"
#include "graspml/util/error.hpp"

namespace graspml::gp {

using Eigen::MatrixXd;
using Eigen::VectorXd;

namespace {

bool is_stability_name(const std::string& s) { return s == "stability" || s == "quality" || s == "label"; }

bool looks_like_hdf5(const std::string& path) {
  if (path == "-") return false;
  std::ifstream f(path, std::ios::binary);
  char sig[8] = {};
  f.read(sig, 8);
  return f.gcount() == 8 && std::string(sig, 8) == std::string("\x89HDF\r\n\x1a\n", 8);
}

std::string fmt(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.17g", v);
  return b;
}

/// Yaw about y of a unit quaternion (w, x, y, z): atan2(R02, R00), R = rotation matrix.
double yaw_about_y(const data::Pose& p) {
  const double r02 = 2 * (p.qx * p.qz + p.qw * p.qy), r00 = 1 - 2 * (p.qy * p.qy + p.qz * p.qz);
  return std::atan2(r02, r00);
}

GridData read_grid_h5(const std::string& path, const GridReadOptions& opt) {
  if (opt.inputs != std::vector<std::string>{"x", "z", "theta"})
    throw UsageError("grasps.h5 grids take the inputs x,z,theta (the relative pose on the table plane)");
  data::GraspFileReader r(path);
  const auto& seqs = r.sequences();
  const std::size_t n = seqs.size();
  const std::size_t J = r.hand().joints.size();
  GridData g;
  g.source = path;
  g.input_units = "m";
  g.poses.resize(static_cast<Eigen::Index>(n), 3);
  bool want_joints = false;
  std::string stab;
  for (const auto& o : opt.outputs) {
    if (o == "joints") want_joints = true;
    else if (is_stability_name(o)) {
      if (!stab.empty()) throw UsageError("only one stability output (stability, quality or label) may be given");
      stab = o;
    } else {
      bool joint = false;
      for (const auto& js : r.hand().joints) joint |= js.name == o;
      if (!joint)
        throw UsageError("unknown output '" + o + "' for grasps.h5 (expected joints, a joint name, stability, quality or label)");
    }
  }
  std::vector<std::size_t> joint_idx;
  for (const auto& o : opt.outputs) {
    if (o == "joints")
      for (std::size_t j = 0; j < J; ++j) joint_idx.push_back(j);
    else
      for (std::size_t j = 0; j < J; ++j)
        if (r.hand().joints[j].name == o) joint_idx.push_back(j);
  }
  (void)want_joints;
  for (auto j : joint_idx) g.measurement_names.push_back(r.hand().joints[j].name);
  g.measurements.resize(static_cast<Eigen::Index>(n), static_cast<Eigen::Index>(joint_idx.size()));
  if (!stab.empty()) {
    g.stability.resize(static_cast<Eigen::Index>(n));
    g.stability_name = stab;
  }
  for (std::size_t i = 0; i < n; ++i) {
    const auto& s = seqs[i];
    const Eigen::Index row = static_cast<Eigen::Index>(i);
    const std::string where = path + ":/sequences/pose[" + std::to_string(i) + "]";
    // A grid recorded by `record --strategy grid` carries its own grid
    // coordinates (x, z on the table, θ about the vertical: thesis 5.3.2) in
    // extra.strategy.grid; they are the inputs exactly. The stored relative
    // pose also holds the approach orientation (a top-down hand is turned
    // 180° about a horizontal axis), from which θ is not a plain yaw.
    const nlohmann::json* grid = nullptr;
    if (s.extra.is_object() && s.extra.contains("strategy") && s.extra["strategy"].is_object() &&
        s.extra["strategy"].contains("grid") && s.extra["strategy"]["grid"].is_object())
      grid = &s.extra["strategy"]["grid"];
    if (grid && grid->contains("x") && grid->contains("z") && grid->contains("theta_deg") && (*grid)["x"].is_number() &&
        (*grid)["z"].is_number() && (*grid)["theta_deg"].is_number()) {
      g.poses.row(row) << (*grid)["x"].get<double>(), (*grid)["z"].get<double>(),
          (*grid)["theta_deg"].get<double>() * M_PI / 180.0;
    } else {
      if (!s.pose) throw DataError(where, "sequence '" + s.id + "' has no pose; a grid needs every grasp's relative pose");
      g.poses.row(row) << s.pose->x, s.pose->z, yaw_about_y(*s.pose);
    }
    if (!joint_idx.empty()) {
      if (s.length == 0) throw DataError(path + ":/sequences/length[" + std::to_string(i) + "]", "sequence without samples");
      const auto last = r.read_samples(i, static_cast<std::size_t>(s.length - 1), 1);
      for (std::size_t k = 0; k < joint_idx.size(); ++k) {
        const double v = last.joints[joint_idx[k]];
        if (!std::isfinite(v))
          throw DataError(path + ":/samples/joints", "output '" + g.measurement_names[k] + "': sequence '" + s.id +
                                                         "' has a non-finite last joint value");
        g.measurements(row, static_cast<Eigen::Index>(k)) = v;
      }
    }
    if (!stab.empty()) {
      double v;
      if (stab == "label") {
        if (s.label == data::Label::Unlabelled)
          throw DataError(path + ":/sequences/label[" + std::to_string(i) + "]", "output 'label': sequence '" + s.id + "' is unlabelled");
        v = s.label == data::Label::Stable ? 1.0 : 0.0;
      } else {
        const std::string w = path + ":/sequences/extra[" + std::to_string(i) + "]";
        if (!s.extra.contains("quality") || !s.extra["quality"].is_number())
          throw DataError(w, "output '" + stab + "': sequence '" + s.id + "' has no number under key \"quality\"");
        v = s.extra["quality"].get<double>();
        if (!std::isfinite(v)) throw DataError(w, "output '" + stab + "': quality is not finite");
      }
      g.stability(row) = v;
    }
  }
  return g;
}

GridData read_grid_csv(const std::string& path, const GridReadOptions& opt) {
  if (opt.inputs.size() != 3) throw UsageError("an object model takes 3 inputs (x, z, theta), got " + std::to_string(opt.inputs.size()));
  // read the header to expand prefixes
  std::vector<std::string> header;
  {
    std::istringstream first(util::read_text(path));
    data::CsvReader cr(first, path);
    if (!cr.next(header)) throw DataError(path + ":1", "empty CSV file; expected a header row");
  }
  std::vector<std::string> meas;
  std::string stab;
  for (const auto& o : opt.outputs) {
    bool exact = false;
    for (const auto& h : header) exact |= h == o;
    if (is_stability_name(o) && exact) {
      if (!stab.empty()) throw UsageError("only one stability output (stability, quality or label) may be given");
      stab = o;
      continue;
    }
    if (exact) {
      meas.push_back(o);
      continue;
    }
    std::string pre = o;
    std::vector<std::string> hits;
    for (const auto& h : header)
      if (h.rfind(pre, 0) == 0 && h != pre) hits.push_back(h);
    if (hits.empty() && pre.size() > 1 && pre.back() == 's') {  // "joints" → joint0, joint1, ...
      pre.pop_back();
      for (const auto& h : header)
        if (h.rfind(pre, 0) == 0 && h != pre) hits.push_back(h);
    }
    if (hits.empty())
      throw DataError(path + ":1", "output '" + o + "': no column of that name or prefix in the header");
    for (auto& h : hits) meas.push_back(h);
  }
  std::vector<std::string> wanted = opt.inputs;
  for (auto& m : meas) wanted.push_back(m);
  if (!stab.empty()) wanted.push_back(stab);
  const NumericTable t = read_csv_columns(path, wanted);
  GridData g;
  g.source = path;
  g.input_units = "csv units";
  g.theta_in_degrees = opt.theta_in_degrees;
  g.poses = t.values.leftCols(3);
  g.measurement_names = meas;
  g.measurements = t.values.middleCols(3, static_cast<Eigen::Index>(meas.size()));
  if (!stab.empty()) {
    g.stability = t.values.col(t.values.cols() - 1);
    g.stability_name = stab;
  }
  return g;
}

}  // namespace

NumericTable read_csv_columns(const std::string& path, const std::vector<std::string>& wanted) {
  std::istringstream in(util::read_text(path));
  data::CsvReader cr(in, path == "-" ? "<stdin>" : path);
  std::vector<std::string> f;
  if (!cr.next(f)) throw DataError(cr.name() + ":1", "empty CSV file; expected a header row");
  std::vector<int> idx;
  for (const auto& w : wanted) {
    int k = -1;
    for (std::size_t i = 0; i < f.size(); ++i)
      if (f[i] == w) k = static_cast<int>(i);
    if (k < 0) throw DataError(cr.where(), "missing column '" + w + "' in the header");
    idx.push_back(k);
  }
  std::vector<double> vals;
  std::size_t rows = 0;
  while (cr.next(f)) {
    if (!f.empty() && !f[0].empty() && f[0][0] == '#') continue;
    for (std::size_t k = 0; k < idx.size(); ++k) {
      const auto c = static_cast<std::size_t>(idx[k]);
      double v;
      if (c >= f.size()) throw DataError(cr.where(), "row has " + std::to_string(f.size()) + " fields, column '" + wanted[k] + "' missing");
      if (!data::parse_finite(f[c], &v))
        throw DataError(cr.where(), "column '" + wanted[k] + "': '" + f[c] + "' is not a finite number");
      vals.push_back(v);
    }
    ++rows;
  }
  NumericTable t;
  t.names = wanted;
  t.values = Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
      vals.data(), static_cast<Eigen::Index>(rows), static_cast<Eigen::Index>(wanted.size()));
  return t;
}

GridData read_grid(const std::string& path, const GridReadOptions& opt) {
  return looks_like_hdf5(path) ? read_grid_h5(path, opt) : read_grid_csv(path, opt);
}

void write_predictions_csv(const ObjectModel& m, const MatrixXd& poses, const std::string& path, int threads) {
  MatrixXd mean, var;
  VectorXd smean, svar;
  if (m.measurement_count()) m.predict(poses, &mean, &var, threads);
  if (m.has_stability()) m.predict_stability(poses, &smean, &svar, threads);
  std::string s = "x,z,theta";
  for (const auto& n : m.measurement_names()) s += "," + n + "_mean," + n + "_var";
  if (m.has_stability()) s += ",stability_mean,stability_var,p_stable";
  s += "\n";
  const double thr = m.stability_threshold();
  for (Eigen::Index i = 0; i < poses.rows(); ++i) {
    s += fmt(poses(i, 0)) + "," + fmt(poses(i, 1)) + "," + fmt(poses(i, 2));
    for (Eigen::Index c = 0; c < mean.cols(); ++c) s += "," + fmt(mean(i, c)) + "," + fmt(var(i, c));
    if (m.has_stability()) {
      const double sd = std::sqrt(std::max(svar(i), 1e-300));
      const double p = 0.5 * std::erfc(-(smean(i) - thr) / (sd * std::sqrt(2.0)));
      s += "," + fmt(smean(i)) + "," + fmt(svar(i)) + "," + fmt(p);
    }
    s += "\n";
  }
  util::write_text_atomic(path, s);
}

ObjectModelOptions object_model_options_from_json(const nlohmann::json& j) {
  ObjectModelOptions o;
  try {
    o.covariance = j.value("covariance", o.covariance);
    o.inference = j.value("inference", o.inference);
    o.inducing_fraction = j.value("inducing_fraction", o.inducing_fraction);
    o.inducing_count = j.value("inducing_count", o.inducing_count);
    o.inducing_method = j.value("inducing_method", o.inducing_method);
    o.restarts = j.value("restarts", o.restarts);
    o.max_evaluations = j.value("max_evaluations", o.max_evaluations);
    o.stability_threshold = j.value("stability_threshold", o.stability_threshold);
    o.exact_hyper_subset = j.value("exact_hyper_subset", o.exact_hyper_subset);
  } catch (const nlohmann::json::exception& e) {
    throw UsageError(std::string("bad gp configuration value: ") + e.what());
  }
  if (!(o.inducing_fraction > 0 && o.inducing_fraction <= 1)) throw UsageError("inducing_fraction must be in (0, 1]");
  if (o.restarts < 0) throw UsageError("restarts must be >= 0");
  if (o.max_evaluations < 1) throw UsageError("max_evaluations must be >= 1");
  if (o.inducing_count < 0) throw UsageError("inducing_count must be >= 0");
  return o;
}

void write_grid_csv(const GridData& g, const std::string& path) {
  std::string s = "x,z,theta";
  for (const auto& n : g.measurement_names) s += "," + n;
  if (g.stability.size()) s += "," + g.stability_name;
  s += "\n";
  for (Eigen::Index i = 0; i < g.poses.rows(); ++i) {
    s += fmt(g.poses(i, 0)) + "," + fmt(g.poses(i, 1)) + "," + fmt(g.poses(i, 2));
    for (Eigen::Index c = 0; c < g.measurements.cols(); ++c) s += "," + fmt(g.measurements(i, c));
    if (g.stability.size()) s += "," + fmt(g.stability(i));
    s += "\n";
  }
  util::write_text_atomic(path, s);
}

}  // namespace graspml::gp
