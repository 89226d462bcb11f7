#include "graspml/gp/object_model.hpp"

#include <Eigen/Dense>
#include <chrono>
#include <cmath>
#include <exception>
#include <fstream>
#include <map>
#include <numbers>
#include <optional>
#include <sstream>

#include "graspml/data/dataset.hpp"
#include "graspml/gp/gp.hpp"
#include "graspml/gp/optimize.hpp"
#include "graspml/util/atomic_file.hpp"
#include "graspml/util/error.hpp"
#include "graspml/util/parallel.hpp"
#include "graspml/util/rng.hpp"
#include "graspml/version.hpp"

namespace graspml::gp {

using Eigen::MatrixXd;
using Eigen::VectorXd;

struct ObjectModel::Impl {
  struct Channel {
    std::string name;
    double y_mean = 0, y_sd = 1, y_min = 0, y_max = 0;  // targets are standardised for the GP
    GaussianProcess gp;
  };
  std::vector<std::string> input_names{"x", "z", "theta"};
  std::string input_units = "m";
  bool theta_deg = false;
  Eigen::Matrix<double, 3, 2> ranges = Eigen::Matrix<double, 3, 2>::Zero();
  std::vector<std::string> measurement_names;
  std::vector<Channel> channels;  // measurements, then stability if has_stability
  bool has_stability = false;
  std::string stability_name = "stability";
  double stability_threshold = 0.1;
  std::size_t training_count = 0;
  nlohmann::json provenance = nlohmann::json::object();
  nlohmann::json options = nlohmann::json::object();
  nlohmann::json fit = nlohmann::json::object();

  /// (x, z, θ) → (x̂, ẑ, sin θ, cos θ): x, z mapped to [-1, 1] over the training
  /// range, θ periodic.
  MatrixXd features(const MatrixXd& poses) const {
    if (poses.cols() != 3)
      throw UsageError("object model poses need 3 columns (x, z, theta), got " + std::to_string(poses.cols()));
    MatrixXd F(poses.rows(), 4);
    const double tscale = theta_deg ? std::numbers::pi / 180.0 : 1.0;
    for (int j = 0; j < 2; ++j) {
      const double c = 0.5 * (ranges(j, 0) + ranges(j, 1));
      const double h = std::max(0.5 * (ranges(j, 1) - ranges(j, 0)), 1e-300);
      F.col(j) = (poses.col(j).array() - c) / h;
    }
    F.col(2) = (poses.col(2).array() * tscale).sin();
    F.col(3) = (poses.col(2).array() * tscale).cos();
    return F;
  }

  void predict_channel(const Channel& ch, const MatrixXd& F, double* mean, double* var, Eigen::Index stride,
                       int threads) const {
    VectorXd m, v;
    ch.gp.predict(F, mean ? &m : nullptr, var ? &v : nullptr, true, threads);
    // mean/var point at column storage (stride = rows); fill in original units
    if (mean) Eigen::Map<VectorXd>(mean, m.size()) = (m.array() * ch.y_sd + ch.y_mean).matrix();
    if (var) Eigen::Map<VectorXd>(var, v.size()) = v * (ch.y_sd * ch.y_sd);
    (void)stride;
  }
};

ObjectModel::ObjectModel() : impl_(std::make_shared<Impl>()) {}

namespace {

std::string step_where(const std::string& output, const std::string& step) {
  return "output '" + output + "', " + step;
}

void check_grid(const GridData& d, const ObjectModelOptions& opt) {
  const Eigen::Index n = d.poses.rows();
  if (d.poses.cols() != 3) throw UsageError("grid poses need 3 columns (x, z, theta)");
  if (n < 3) throw DataError("", "input check: the grid has " + std::to_string(n) + " points; a GP needs at least 3");
  if (d.measurements.rows() != n && d.measurements.size() != 0)
    throw UsageError("grid measurements and poses differ in rows");
  if (static_cast<std::size_t>(d.measurements.cols()) != d.measurement_names.size())
    throw UsageError("grid measurement names and columns differ");
  if (d.stability.size() != 0 && d.stability.size() != n) throw UsageError("grid stability and poses differ in rows");
  if (d.measurements.cols() == 0 && d.stability.size() == 0)
    throw UsageError("object model needs at least one output (measurement channel or stability)");
  for (Eigen::Index i = 0; i < n; ++i)
    for (int j = 0; j < 3; ++j)
      if (!std::isfinite(d.poses(i, j)))
        throw DataError(d.source.empty() ? "" : d.source,
                        "input check: row " + std::to_string(i) + " has a non-finite " +
                            std::string(j == 0 ? "x" : j == 1 ? "z" : "theta"));
  if (!opt.allow_duplicates) {
    std::map<std::array<double, 3>, Eigen::Index> seen;
    for (Eigen::Index i = 0; i < n; ++i) {
      auto [it, fresh] = seen.emplace(std::array<double, 3>{d.poses(i, 0), d.poses(i, 1), d.poses(i, 2)}, i);
      if (!fresh)
        throw DataError(d.source, "input check: rows " + std::to_string(it->second) + " and " + std::to_string(i) +
                                      " have the same pose (x, z, theta); average repeated grasps first or allow duplicates");
    }
  }
}

void check_output(const VectorXd& y, const std::string& name, const std::string& source) {
  for (Eigen::Index i = 0; i < y.size(); ++i)
    if (!std::isfinite(y(i)))
      throw DataError(source, step_where(name, "input check") + ": row " + std::to_string(i) + " is not a finite number");
  const double sd = std::sqrt((y.array() - y.mean()).square().mean());
  if (!(sd > 1e-12 * std::max(1.0, std::abs(y.mean()))))
    throw DataError(source, step_where(name, "input check") + ": the output is constant (" + std::to_string(y(0)) +
                                ") so there is nothing to learn");
}

}  // namespace

ObjectModel ObjectModel::fit(const GridData& data, const ObjectModelOptions& opt) {
  check_grid(data, opt);
  auto impl = std::make_shared<Impl>();
  const Eigen::Index n = data.poses.rows();
  impl->theta_deg = data.theta_in_degrees;
  impl->input_units = data.input_units;
  for (int j = 0; j < 3; ++j) {
    impl->ranges(j, 0) = data.poses.col(j).minCoeff();
    impl->ranges(j, 1) = data.poses.col(j).maxCoeff();
  }
  for (int j = 0; j < 2; ++j)
    if (impl->ranges(j, 1) <= impl->ranges(j, 0))
      throw DataError(data.source, std::string("input check: ") + (j == 0 ? "x" : "z") +
                                       " is constant over the grid; a pose grid must vary in x and z");
  impl->measurement_names = data.measurement_names;
  impl->stability_threshold = opt.stability_threshold;
  impl->stability_name = data.stability_name;
  impl->training_count = static_cast<std::size_t>(n);
  const MatrixXd F = impl->features(data.poses);
  const Inference inf = parse_inference(opt.inference);
  make_covariance(opt.covariance, 4);  // UsageError early for a bad name

  MatrixXd U;
  int m = 0;
  if (inf == Inference::Fitc) {
    m = opt.inducing_count > 0 ? opt.inducing_count
                               : std::max(1, static_cast<int>(std::lround(opt.inducing_fraction * static_cast<double>(n))));
    U = select_inducing(F, m, opt.inducing_method, opt.seed, "all outputs");
  }
  // Subset for the exact GP's hyperparameters (see ObjectModelOptions).
  std::vector<Eigen::Index> sub;
  if (inf == Inference::Exact && opt.exact_hyper_subset > 0 && n > opt.exact_hyper_subset) {
    std::vector<Eigen::Index> all(static_cast<std::size_t>(n));
    for (Eigen::Index i = 0; i < n; ++i) all[static_cast<std::size_t>(i)] = i;
    util::Rng rng(opt.seed ^ 0x5eedull);
    rng.shuffle(all);
    sub.assign(all.begin(), all.begin() + opt.exact_hyper_subset);
    std::sort(sub.begin(), sub.end());
  }

  std::vector<std::pair<std::string, VectorXd>> outputs;
  for (Eigen::Index c = 0; c < data.measurements.cols(); ++c)
    outputs.emplace_back(data.measurement_names[static_cast<std::size_t>(c)], data.measurements.col(c));
  if (data.stability.size() > 0) outputs.emplace_back(data.stability_name, data.stability);
  impl->has_stability = data.stability.size() > 0;

  // The outputs are independent GPs on the same inputs, each with its own
  // seed stream, so they are fitted in parallel (opt.threads) and assembled
  // in output order: the model, its report and any error are the same for
  // every thread count.
  for (const auto& [name, y] : outputs) check_output(y, name, data.source);
  struct Fitted {
    std::optional<Impl::Channel> channel;
    OptimizeReport report;
    double seconds = 0;
    std::exception_ptr error;
  };
  std::vector<Fitted> fitted(outputs.size());
  util::parallel_for(
      outputs.size(),
      [&](std::size_t o) {
        Fitted& f = fitted[o];
        try {
          const auto& [name, y] = outputs[o];
          const auto t0 = std::chrono::steady_clock::now();
          Impl::Channel ch{name, y.mean(), std::sqrt((y.array() - y.mean()).square().mean()), y.minCoeff(),
                           y.maxCoeff(), GaussianProcess(make_covariance(opt.covariance, 4), inf)};
          const VectorXd ys = (y.array() - ch.y_mean) / ch.y_sd;
          // start: unit length-scales and signal, noise sd 0.1 of the output's sd, mean 0
          VectorXd theta = ch.gp.hyperparameters();
          theta.setZero();
          theta(theta.size() - 2) = std::log(0.1);
          ch.gp.set_hyperparameters(theta);
          OptimizeOptions oo;
          oo.restarts = opt.restarts;
          oo.max_evaluations = opt.max_evaluations;
          oo.seed = util::Rng::stream(opt.seed, o)();
          if (!sub.empty()) {
            MatrixXd Fs(static_cast<Eigen::Index>(sub.size()), F.cols());
            VectorXd yss(static_cast<Eigen::Index>(sub.size()));
            for (std::size_t i = 0; i < sub.size(); ++i) {
              Fs.row(static_cast<Eigen::Index>(i)) = F.row(sub[i]);
              yss(static_cast<Eigen::Index>(i)) = ys(sub[i]);
            }
            f.report = optimize_hyperparameters(ch.gp, Fs, yss, U, oo, step_where(name, "hyperparameter optimisation"));
          } else {
            f.report = optimize_hyperparameters(ch.gp, F, ys, U, oo, step_where(name, "hyperparameter optimisation"));
          }
          if (f.report.converged || !opt.require_convergence) ch.gp.condition(F, ys, U, step_where(name, "conditioning"));
          f.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
          f.channel.emplace(std::move(ch));
        } catch (...) {
          f.error = std::current_exception();
        }
      },
      opt.threads);

  nlohmann::json fit_outputs = nlohmann::json::array();
  nlohmann::json warnings = nlohmann::json::array();
  for (std::size_t o = 0; o < outputs.size(); ++o) {
    Fitted& f = fitted[o];
    const std::string& name = outputs[o].first;
    if (f.error) std::rethrow_exception(f.error);
    const OptimizeReport& rep = f.report;
    if (!rep.converged) {
      const std::string msg = step_where(name, "hyperparameter optimisation") + ": the optimiser did not converge (" +
                              rep.stop_reason + " after " + std::to_string(rep.evaluations) + " evaluations in " +
                              std::to_string(opt.restarts + 1) + " runs); raise max_evaluations";
      if (opt.require_convergence) throw DataError(data.source, msg);
      warnings.push_back(msg);
    }
    fit_outputs.push_back({{"output", name},
                           {"log_marginal_likelihood", rep.lml},
                           {"evaluations", rep.evaluations},
                           {"runs_converged", rep.runs_converged},
                           {"runs_failed", rep.runs_failed},
                           {"converged", rep.converged},
                           {"stop_reason", rep.stop_reason},
                           {"hyperparameter_points", sub.empty() ? n : static_cast<Eigen::Index>(sub.size())},
                           {"seconds", f.seconds}});
    impl->channels.push_back(std::move(*f.channel));
  }
  impl->fit = {{"outputs", fit_outputs}, {"warnings", warnings}};
  impl->options = {{"covariance", opt.covariance},
                   {"inference", opt.inference},
                   {"inducing_count", m},
                   {"inducing_method", opt.inducing_method},
                   {"restarts", opt.restarts},
                   {"max_evaluations", opt.max_evaluations},
                   {"exact_hyper_subset", opt.exact_hyper_subset},
                   {"seed", opt.seed}};
  impl->provenance = data::Provenance::now(data.source.empty() ? "gp fit" : "gp fit: " + data.source).to_json();
  ObjectModel om;
  om.impl_ = std::move(impl);
  return om;
}

void ObjectModel::predict(const MatrixXd& poses, MatrixXd* mean, MatrixXd* var, int threads) const {
  const std::size_t c = impl_->measurement_names.size();
  if (c == 0) throw UsageError("the object model has no measurement channels");
  const MatrixXd F = impl_->features(poses);
  if (mean) mean->resize(poses.rows(), static_cast<Eigen::Index>(c));
  if (var) var->resize(poses.rows(), static_cast<Eigen::Index>(c));
  for (std::size_t k = 0; k < c; ++k)
    impl_->predict_channel(impl_->channels[k], F, mean ? mean->col(static_cast<Eigen::Index>(k)).data() : nullptr,
                           var ? var->col(static_cast<Eigen::Index>(k)).data() : nullptr, poses.rows(), threads);
}

VectorXd ObjectModel::predict_stability(const MatrixXd& poses, int threads) const {
  VectorXd m;
  predict_stability(poses, &m, nullptr, threads);
  return m;
}

void ObjectModel::predict_stability(const MatrixXd& poses, VectorXd* mean, VectorXd* var, int threads) const {
  if (!impl_->has_stability) throw UsageError("the object model has no stability GP (fit it with a stability output)");
  const MatrixXd F = impl_->features(poses);
  if (mean) mean->resize(poses.rows());
  if (var) var->resize(poses.rows());
  impl_->predict_channel(impl_->channels.back(), F, mean ? mean->data() : nullptr, var ? var->data() : nullptr,
                         poses.rows(), threads);
}

std::size_t ObjectModel::measurement_count() const { return impl_->measurement_names.size(); }
const std::vector<std::string>& ObjectModel::measurement_names() const { return impl_->measurement_names; }
bool ObjectModel::has_stability() const { return impl_->has_stability; }
double ObjectModel::stability_threshold() const { return impl_->stability_threshold; }
Eigen::Matrix<double, 3, 2> ObjectModel::input_ranges() const { return impl_->ranges; }
const std::vector<std::string>& ObjectModel::input_names() const { return impl_->input_names; }
const std::string& ObjectModel::input_units() const { return impl_->input_units; }
bool ObjectModel::theta_in_degrees() const { return impl_->theta_deg; }
const nlohmann::json& ObjectModel::fit_report() const { return impl_->fit; }

double ObjectModel::noise_variance(std::size_t c) const {
  if (c >= impl_->measurement_names.size()) throw UsageError("measurement channel out of range");
  const auto& ch = impl_->channels[c];
  return ch.gp.noise_variance() * ch.y_sd * ch.y_sd;
}

const GaussianProcess& ObjectModel::measurement_gp(std::size_t c) const {
  if (c >= impl_->measurement_names.size()) throw UsageError("measurement channel out of range");
  return impl_->channels[c].gp;
}

const GaussianProcess& ObjectModel::stability_gp() const {
  if (!impl_->has_stability) throw UsageError("the object model has no stability GP");
  return impl_->channels.back().gp;
}

// ---------------------------------------------------------------- file

nlohmann::json ObjectModel::to_json() const {
  const Impl& m = *impl_;
  nlohmann::json j;
  j["format"] = kObjectModelFormatName;
  j["version"] = kObjectModelVersion;
  j["inputs"] = {{"names", m.input_names},
                 {"units", m.input_units},
                 {"theta_unit", m.theta_deg ? "deg" : "rad"},
                 {"ranges", {{m.ranges(0, 0), m.ranges(0, 1)}, {m.ranges(1, 0), m.ranges(1, 1)}, {m.ranges(2, 0), m.ranges(2, 1)}}},
                 {"features", {"x_scaled", "z_scaled", "sin_theta", "cos_theta"}}};
  nlohmann::json outs = nlohmann::json::array();
  for (std::size_t k = 0; k < m.channels.size(); ++k) {
    const auto& ch = m.channels[k];
    const bool stab = m.has_stability && k + 1 == m.channels.size();
    outs.push_back({{"name", ch.name},
                    {"role", stab ? "stability" : "measurement"},
                    {"target_mean", ch.y_mean},
                    {"target_sd", ch.y_sd},
                    {"range", {ch.y_min, ch.y_max}},
                    {"gp", ch.gp.to_json(false)}});
  }
  j["outputs"] = outs;
  j["stability_threshold"] = m.stability_threshold;
  j["training_count"] = m.training_count;
  j["options"] = m.options;
  j["fit"] = m.fit;
  j["provenance"] = m.provenance;
  return j;
}

ObjectModel ObjectModel::from_json(const nlohmann::json& j, const std::string& where) {
  if (!j.is_object() || !j.contains("format") || j["format"] != kObjectModelFormatName)
    throw FormatError(where, std::string("not a grasp-ml object model (expected format \"") + kObjectModelFormatName + "\")");
  if (!j.contains("version") || !j["version"].is_number_integer())
    throw FormatError(where, "object model without an integer \"version\"");
  const int v = j["version"].get<int>();
  if (v > kObjectModelVersion || v < 1)
    throw FormatError(where, "object model version " + std::to_string(v) + " is not supported (this grasp-ml reads version " +
                                 std::to_string(kObjectModelVersion) + ")");
  auto impl = std::make_shared<Impl>();
  try {
    const auto& in = j.at("inputs");
    impl->input_names = in.at("names").get<std::vector<std::string>>();
    impl->input_units = in.at("units").get<std::string>();
    const std::string tu = in.at("theta_unit").get<std::string>();
    if (tu != "deg" && tu != "rad") throw DataError(where + ":/inputs/theta_unit", "expected \"deg\" or \"rad\"");
    impl->theta_deg = tu == "deg";
    const auto r = in.at("ranges");
    if (r.size() != 3) throw DataError(where + ":/inputs/ranges", "expected 3 (min, max) pairs");
    for (int i = 0; i < 3; ++i) {
      impl->ranges(i, 0) = r[static_cast<std::size_t>(i)].at(0).get<double>();
      impl->ranges(i, 1) = r[static_cast<std::size_t>(i)].at(1).get<double>();
    }
    const auto& outs = j.at("outputs");
    for (std::size_t k = 0; k < outs.size(); ++k) {
      const auto& o = outs[k];
      const std::string w = where + ":/outputs/" + std::to_string(k);
      const std::string role = o.at("role").get<std::string>();
      Impl::Channel ch{o.at("name").get<std::string>(), o.at("target_mean").get<double>(), o.at("target_sd").get<double>(),
                       o.at("range").at(0).get<double>(), o.at("range").at(1).get<double>(),
                       GaussianProcess::from_json(o.at("gp"), 4, w + "/gp")};
      if (role == "stability") {
        if (k + 1 != outs.size()) throw DataError(w, "the stability output must be the last output");
        impl->has_stability = true;
        impl->stability_name = ch.name;
      } else if (role == "measurement") {
        impl->measurement_names.push_back(ch.name);
      } else {
        throw DataError(w + "/role", "expected \"measurement\" or \"stability\", got \"" + role + "\"");
      }
      impl->channels.push_back(std::move(ch));
    }
    if (impl->channels.empty()) throw DataError(where + ":/outputs", "no outputs");
    impl->stability_threshold = j.at("stability_threshold").get<double>();
    impl->training_count = j.value("training_count", std::size_t{0});
    impl->options = j.value("options", nlohmann::json::object());
    impl->fit = j.value("fit", nlohmann::json::object());
    impl->provenance = j.value("provenance", nlohmann::json::object());
  } catch (const nlohmann::json::exception& e) {
    throw DataError(where, std::string("bad object model: ") + e.what());
  }
  ObjectModel om;
  om.impl_ = std::move(impl);
  return om;
}

void ObjectModel::save(const std::string& path) const {
  util::write_text_atomic(path, to_json().dump() + "\n");
}

namespace {
nlohmann::json parse_model_file(const std::string& path) {
  const std::string text = util::read_text(path);
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    // parse_error, and out_of_range for a number that overflows a double
    // (found by fuzz_gp_object_model).
    throw FormatError(path, std::string("not a grasp-ml object model (JSON parse error: ") + e.what() + ")");
  }
}
}  // namespace

ObjectModel ObjectModel::load(const std::string& path) { return from_json(parse_model_file(path), path); }

nlohmann::json describe_object_model(const std::string& path) {
  const nlohmann::json j = parse_model_file(path);
  const ObjectModel m = ObjectModel::from_json(j, path);  // validates
  nlohmann::json d;
  d["kind"] = "object model";
  d["format"] = j["format"];
  d["version"] = j["version"];
  d["inputs"] = j["inputs"];
  d["training_count"] = j.value("training_count", 0);
  d["stability_threshold"] = j["stability_threshold"];
  nlohmann::json outs = nlohmann::json::array();
  for (std::size_t k = 0; k < j["outputs"].size(); ++k) {
    const auto& o = j["outputs"][k];
    const GaussianProcess& gp = m.has_stability() && k + 1 == j["outputs"].size() ? m.stability_gp() : m.measurement_gp(k);
    nlohmann::json h = nlohmann::json::object();
    const auto names = gp.hyperparameter_names();
    const VectorXd t = gp.hyperparameters();
    for (std::size_t i = 0; i < names.size(); ++i) h[names[i]] = t(static_cast<Eigen::Index>(i));
    outs.push_back({{"name", o["name"]},
                    {"role", o["role"]},
                    {"range", o["range"]},
                    {"covariance", o["gp"]["covariance"]["type"]},
                    {"inference", o["gp"]["inference"]},
                    {"support_points", gp.support().rows()},
                    {"noise_sd", std::sqrt(gp.noise_variance()) * o["target_sd"].get<double>()},
                    {"hyperparameters", h}});
  }
  d["outputs"] = outs;
  d["options"] = j.value("options", nlohmann::json::object());
  d["fit"] = j.value("fit", nlohmann::json::object());
  d["provenance"] = j.value("provenance", nlohmann::json::object());
  return d;
}

// ---------------------------------------------------------------- synthetic grid

GridData make_synthetic_grid(std::uint64_t seed, double noise, int nx, int nz, int ntheta) {
  // A box (half extents 35 × 20 mm) at the origin; the hand at (x, z) rotated
  // by θ closes two fingers from +x (at lateral offsets ±20 mm) and one from -x
  // (offset 0). In the object frame each finger sweeps a line; where it meets
  // the box the joint angle depends on the contact depth, where it misses the
  // finger closes fully (1.6 rad) — the discontinuity the NN covariance is for.
  GridData g;
  g.source = "synthetic grid " + std::to_string(nx) + "x" + std::to_string(nz) + "x" + std::to_string(ntheta) +
             " seed " + std::to_string(seed);
  g.measurement_names = {"joint0", "joint1", "joint2"};
  const int n = nx * nz * ntheta;
  g.poses.resize(n, 3);
  g.measurements.resize(n, 3);
  g.stability.resize(n);
  util::Rng rng(seed);
  const double a = 0.035, b = 0.020, reach = 0.08;
  const double offsets[3] = {0.02, -0.02, 0.0};
  const double side[3] = {1.0, 1.0, -1.0};
  int row = 0;
  for (int ix = 0; ix < nx; ++ix)
    for (int iz = 0; iz < nz; ++iz)
      for (int it = 0; it < ntheta; ++it, ++row) {
        const double x = nx == 1 ? 0 : -0.05 + 0.1 * ix / (nx - 1);
        const double z = nz == 1 ? 0 : -0.05 + 0.1 * iz / (nz - 1);
        const double th = ntheta == 1 ? 0 : -std::numbers::pi + 2 * std::numbers::pi * it / (ntheta - 1);
        g.poses.row(row) << x, z, th;
        const double c = std::cos(th), s = std::sin(th);
        int contacts = 0;
        for (int f = 0; f < 3; ++f) {
          // finger line in the hand frame: points (t, offset); in the object
          // frame p(t) = (x, z) + R(θ)(t, offset); it meets the box where both
          // slabs |u| ≤ a and |v| ≤ b hold
          const double off = offsets[f];
          double lo = -1e9, hi = 1e9;
          const double u0 = x - s * off, du = c, v0 = z + c * off, dv = s;
          auto slab = [&](double d0, double dd, double half) {
            if (std::abs(dd) < 1e-12) {
              if (std::abs(d0) > half) lo = 1e9, hi = -1e9;
              return;
            }
            double t1 = (-half - d0) / dd, t2 = (half - d0) / dd;
            if (t1 > t2) std::swap(t1, t2);
            lo = std::max(lo, t1);
            hi = std::min(hi, t2);
          };
          slab(u0, du, a);
          slab(v0, dv, b);
          double joint = 1.6;
          if (lo <= hi) {
            const double contact = side[f] > 0 ? hi : -lo;  // distance from the palm centre line
            if (contact > -reach && contact < reach) {
              joint = 0.2 + 8.0 * (reach - contact) * (reach - contact) / reach;
              ++contacts;
            }
          }
          g.measurements(row, f) = joint + noise * rng.normal();
        }
        const double centred = std::exp(-(x * x + z * z) / (0.03 * 0.03));
        const double q = contacts == 3 ? 0.05 + 0.25 * centred * (0.5 + 0.5 * std::abs(c)) : -0.2;
        g.stability(row) = q + noise * rng.normal();
      }
  return g;
}

}  // namespace graspml::gp
