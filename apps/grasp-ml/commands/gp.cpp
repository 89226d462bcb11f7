// grasp-ml gp: Gaussian-process object models (thesis 5.3.2).
//   gp fit     grid (grasps.h5 or CSV) -> object.gpm
//   gp predict object.gpm poses.csv -> CSV of means, variances, P(stable)
//   gp eval    held-out error histograms + timings: exact vs FITC 33% / 5% (Fig. 5.9)
//   gp synth   the synthetic 11 x 11 x 25 grid as CSV
#include <filesystem>
#include <iostream>

#include "graspml/util/strings.hpp"
#include "commands/commands.hpp"
#include "graspml/gp/evaluate.hpp"
#include "graspml/gp/grid_io.hpp"
#include "graspml/gp/object_model.hpp"
#include "graspml/util/config.hpp"
#include "graspml/util/error.hpp"

namespace graspml::app {
namespace {

std::vector<std::string> split_commas(const std::string& s) { return util::split_list(s); }

void require_folder(const std::string& path) {
  if (path.empty() || path == "-") return;
  const auto dir = std::filesystem::path(path).parent_path();
  if (!dir.empty() && !std::filesystem::is_directory(dir))
    throw IoError(path + ": cannot write: folder '" + dir.string() + "' does not exist");
}

/// Options shared by fit and eval: configs/gp.json <- --config <- --set <- flags.
struct ModelFlags {
  std::string config;
  std::vector<std::string> sets;
  std::string covariance, inference, inducing_method;
  double inducing_fraction = 0;
  int inducing = -1, restarts = -1, max_evaluations = -1;
  bool allow_duplicates = false, require_convergence = false;
  std::uint64_t seed = 1;
  int threads = 0;

  void add(CLI::App* c) {
    c->add_option("--config", config, "configuration file (default: configs/gp.json)");
    c->add_option("--set", sets, "override a configuration value, e.g. --set restarts=5");
    c->add_option("--covariance", covariance, "nn_iso, nn_ard, se_ard or a sum like nn_ard+se_ard");
    c->add_option("--inference", inference, "fitc or exact");
    c->add_option("--inducing-fraction", inducing_fraction, "FITC inducing inputs as a fraction of n (thesis: 0.05)")
        ->check(CLI::Range(1e-6, 1.0));
    c->add_option("--inducing", inducing, "number of FITC inducing inputs (overrides the fraction)")->check(CLI::PositiveNumber);
    c->add_option("--inducing-method", inducing_method, "random (seeded subset) or kmeans");
    c->add_option("--restarts", restarts, "optimiser restarts from random hyperparameters")->check(CLI::NonNegativeNumber);
    c->add_option("--max-evaluations", max_evaluations, "optimiser evaluations per run")->check(CLI::PositiveNumber);
    c->add_flag("--allow-duplicates", allow_duplicates, "accept repeated identical poses");
    c->add_flag("--require-convergence", require_convergence, "fail if the optimiser stops at the evaluation limit");
    c->add_option("--seed", seed, "seed for inducing inputs, restarts and splits");
    c->add_option("--threads", threads, "threads (0 = all cores)")->check(CLI::NonNegativeNumber);
  }

  nlohmann::json config_json() const {
    nlohmann::json cfg = util::load_json_file(config.empty() ? util::config_path("gp.json") : config);
    util::apply_overrides(cfg, sets);
    return cfg;
  }

  gp::ObjectModelOptions options(const nlohmann::json& cfg) const {
    gp::ObjectModelOptions o = gp::object_model_options_from_json(cfg);
    if (!covariance.empty()) o.covariance = covariance;
    if (!inference.empty()) o.inference = inference;
    if (!inducing_method.empty()) o.inducing_method = inducing_method;
    if (inducing_fraction > 0) o.inducing_fraction = inducing_fraction;
    if (inducing > 0) o.inducing_count = inducing;
    if (restarts >= 0) o.restarts = restarts;
    if (max_evaluations > 0) o.max_evaluations = max_evaluations;
    o.allow_duplicates = allow_duplicates;
    o.require_convergence = require_convergence;
    o.seed = seed;
    o.threads = threads;
    return o;
  }
};

struct GridFlags {
  std::string data;
  std::string inputs = "x,z,theta";
  std::string outputs = "joints,stability";
  bool theta_deg = false;
  void add(CLI::App* c, bool required) {
    auto* d = c->add_option("--data", data, "grid: grasps.h5 (record --strategy grid) or CSV with x,z,theta,<outputs>");
    if (required) d->required();
    c->add_option("--inputs", inputs, "input columns (pose): x,z,theta");
    c->add_option("--outputs", outputs, "outputs: joints (all joint channels), joint names, stability|quality|label");
    c->add_flag("--theta-deg", theta_deg, "CSV theta is in degrees (default radians)");
  }
  gp::GridData read() const {
    gp::GridReadOptions ro;
    ro.inputs = split_commas(inputs);
    ro.outputs = split_commas(outputs);
    ro.theta_in_degrees = theta_deg;
    if (ro.outputs.empty()) throw UsageError("--outputs is empty");
    return gp::read_grid(data, ro);
  }
};

void print_warnings(const gp::ObjectModel& m) {
  if (m.fit_report().contains("warnings"))
    for (const auto& w : m.fit_report()["warnings"]) std::cerr << "grasp-ml gp: warning: " << w.get<std::string>() << "\n";
}

// ---------------------------------------------------------------- fit
struct FitOptions {
  GridFlags grid;
  ModelFlags model;
  std::string output;
  bool json = false;
};

void run_gp_fit(const FitOptions& o) {
  require_folder(o.output);
  const gp::ObjectModelOptions mo = o.model.options(o.model.config_json());
  const gp::GridData g = o.grid.read();
  const gp::ObjectModel m = gp::ObjectModel::fit(g, mo);
  print_warnings(m);
  m.save(o.output);
  if (o.json && o.output != "-") {
    std::cout << gp::describe_object_model(o.output).dump(2) << "\n";
  } else if (o.output != "-") {
    std::cerr << "gp fit: " << g.poses.rows() << " grid points, " << m.measurement_count() << " measurement GP(s)"
              << (m.has_stability() ? " + stability GP" : "") << ", " << mo.inference << " -> " << o.output << "\n";
  }
}

// ---------------------------------------------------------------- predict
struct PredictOptions {
  std::string model, poses, output = "-";
  int threads = 0;
};

void run_gp_predict(const PredictOptions& o) {
  require_folder(o.output);
  const gp::ObjectModel m = gp::ObjectModel::load(o.model);
  const auto& names = m.input_names();
  const gp::NumericTable t = gp::read_csv_columns(o.poses, names);
  gp::write_predictions_csv(m, t.values, o.output, o.threads);
}

// ---------------------------------------------------------------- eval
struct EvalOptions {
  GridFlags grid;
  ModelFlags model;
  bool synthetic = false;
  std::string output = "gp_eval";
  double holdout = -1;
  std::string fractions;
  bool no_exact = false;
  bool json = false;
};

void run_gp_eval(const EvalOptions& o) {
  if (o.synthetic == !o.grid.data.empty()) throw UsageError("give either --data GRID or --synthetic");
  const nlohmann::json cfg = o.model.config_json();
  gp::EvalOptions eo;
  eo.model = o.model.options(cfg);
  const nlohmann::json ec = cfg.value("eval", nlohmann::json::object());
  eo.holdout = o.holdout > 0 ? o.holdout : ec.value("holdout", 0.2);
  eo.fractions = o.fractions.empty() ? ec.value("fractions", std::vector<double>{0.33, 0.05}) : std::vector<double>{};
  for (const auto& f : split_commas(o.fractions)) {
    try {
      eo.fractions.push_back(std::stod(f));
    } catch (...) {
      throw UsageError("--fractions: '" + f + "' is not a number");
    }
  }
  eo.bins = ec.value("bins", 40);
  eo.exact = !o.no_exact;
  const gp::GridData g = o.synthetic ? gp::make_synthetic_grid(o.model.seed) : o.grid.read();
  std::filesystem::create_directories(o.output);
  const gp::EvalResult r = gp::evaluate_object_models(g, eo);
  const std::string base = (std::filesystem::path(o.output) / "gp_eval").string();
  gp::write_eval_summary_csv(r, base + ".csv");
  gp::write_eval_histogram_csv(r, base + "_hist.csv", eo.bins);
  if (r.measurement_outputs) gp::write_eval_histogram_png(r, base + "_hist.png", eo.bins);
  if (o.json) {
    nlohmann::json j = {{"train", r.train}, {"test", r.test}, {"outputs", r.outputs}, {"methods", nlohmann::json::array()},
                        {"files", {base + ".csv", base + "_hist.csv", base + "_hist.png"}}};
    for (const auto& m : r.methods)
      j["methods"].push_back({{"method", m.method}, {"inducing", m.inducing}, {"rmse", m.rmse},
                              {"measurement_rmse", m.measurement_rmse}, {"fit_seconds", m.fit_seconds},
                              {"predict_seconds", m.predict_seconds}});
    std::cout << j.dump(2) << "\n";
    return;
  }
  std::printf("gp eval: %zu training / %zu held-out grid points (%s)\n", r.train, r.test,
              o.synthetic ? "synthetic grid" : o.grid.data.c_str());
  std::printf("%-8s %9s %14s", "method", "inducing", "RMSE(T|G,O)");
  for (const auto& n : r.outputs) std::printf(" %12s", n.c_str());
  std::printf(" %9s %10s\n", "fit_s", "predict_s");
  for (const auto& m : r.methods) {
    std::printf("%-8s %9d %14.4f", m.method.c_str(), m.inducing, m.measurement_rmse);
    for (double e : m.rmse) std::printf(" %12.4f", e);
    std::printf(" %9.2f %10.4f\n", m.fit_seconds, m.predict_seconds);
  }
  std::printf("files: %s.csv %s_hist.csv %s_hist.png\n", base.c_str(), base.c_str(), base.c_str());
}

// ---------------------------------------------------------------- synth
struct SynthOptions {
  std::string output;
  std::uint64_t seed = 1;
  double noise = 0.01;
  int nx = 11, nz = 11, ntheta = 25;
};

void run_gp_synth(const SynthOptions& o) {
  require_folder(o.output);
  gp::write_grid_csv(gp::make_synthetic_grid(o.seed, o.noise, o.nx, o.nz, o.ntheta), o.output);
}

}  // namespace

void register_gp(CLI::App& parent) {
  auto* gpc = parent.add_subcommand("gp", "Gaussian-process object models: fit, predict, eval, synth (thesis 5.3.2)");
  gpc->require_subcommand(1);
  gpc->footer(
      "Examples:\n"
      "  grasp-ml gp synth -o grid.csv\n"
      "  grasp-ml gp fit --data grid.csv --inputs x,z,theta --outputs joints,stability -o object.gpm\n"
      "  grasp-ml gp predict object.gpm poses.csv -o predictions.csv\n"
      "  grasp-ml gp eval --synthetic -o gp_eval/");

  auto fo = std::make_shared<FitOptions>();
  auto* fit = gpc->add_subcommand("fit", "learn an object model (.gpm) from a pose grid");
  fo->grid.add(fit, true);
  fo->model.add(fit);
  fit->add_option("-o,--output", fo->output, "object model file (.gpm)")->required();
  fit->add_flag("--json", fo->json, "print the model description as JSON");
  fit->callback([fo] { run_gp_fit(*fo); });

  auto po = std::make_shared<PredictOptions>();
  auto* pr = gpc->add_subcommand("predict", "predict measurements and stability at poses (CSV with x,z,theta)");
  pr->add_option("model", po->model, "object model (.gpm)")->required();
  pr->add_option("poses", po->poses, "CSV with columns x,z,theta (- = stdin)")->required();
  pr->add_option("-o,--output", po->output, "output CSV (default stdout)");
  pr->add_option("--threads", po->threads, "threads (0 = all cores)")->check(CLI::NonNegativeNumber);
  pr->callback([po] { run_gp_predict(*po); });

  auto eo = std::make_shared<EvalOptions>();
  auto* ev = gpc->add_subcommand("eval", "held-out error histograms and timings: exact vs FITC 33% / 5% (Fig. 5.9)");
  eo->grid.add(ev, false);
  eo->model.add(ev);
  ev->add_flag("--synthetic", eo->synthetic, "use the synthetic 11 x 11 x 25 grid (seeded by --seed)");
  ev->add_option("-o,--output", eo->output, "output folder for gp_eval.csv, gp_eval_hist.csv, gp_eval_hist.png");
  ev->add_option("--holdout", eo->holdout, "held-out fraction (default from config: 0.2)")->check(CLI::Range(1e-6, 0.999));
  ev->add_option("--fractions", eo->fractions, "FITC inducing fractions, e.g. 0.33,0.05");
  ev->add_flag("--no-exact", eo->no_exact, "skip the exact GP");
  ev->add_flag("--json", eo->json, "print results as JSON");
  ev->callback([eo] { run_gp_eval(*eo); });

  auto so = std::make_shared<SynthOptions>();
  auto* sy = gpc->add_subcommand("synth", "write the synthetic pose grid (discontinuous joint angles) as CSV");
  sy->add_option("-o,--output", so->output, "output CSV")->required();
  sy->add_option("--seed", so->seed, "noise seed");
  sy->add_option("--noise", so->noise, "noise sd")->check(CLI::NonNegativeNumber);
  sy->add_option("--nx", so->nx, "grid points in x")->check(CLI::PositiveNumber);
  sy->add_option("--nz", so->nz, "grid points in z")->check(CLI::PositiveNumber);
  sy->add_option("--ntheta", so->ntheta, "grid points in theta")->check(CLI::PositiveNumber);
  sy->callback([so] { run_gp_synth(*so); });
}

}  // namespace graspml::app
