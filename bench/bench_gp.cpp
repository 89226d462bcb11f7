// bench_gp: the GP object-model workload of one four-grasp thesis planning
// experiment (5.3.2): fit on a 3,025-point grid (exact and FITC with 151
// inducing inputs), then mean + variance at 0.5 M poses for each measurement
// GP and the mean at 3 M poses for the stability GP. Prints JSON; wall and
// process CPU seconds. scripts/bench/gp_vs_sklearn.py runs it beside
// scikit-learn on the same grid.
//   bench_gp [grid.csv] [--threads N] [--poses 500000] [--stability-poses 3000000]
#include <chrono>
#include <ctime>
#include <iostream>
#include <string>

#include "graspml/gp/grid_io.hpp"
#include "graspml/gp/object_model.hpp"
#include "graspml/util/parallel.hpp"
#include "graspml/util/rng.hpp"

using namespace graspml;

namespace {
double wall() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }
double cpu() {
  timespec t;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}
Eigen::MatrixXd random_poses(std::size_t n, std::uint64_t seed, const Eigen::Matrix<double, 3, 2>& r) {
  util::Rng rng(seed);
  Eigen::MatrixXd p(static_cast<Eigen::Index>(n), 3);
  for (Eigen::Index i = 0; i < p.rows(); ++i)
    for (int j = 0; j < 3; ++j) p(i, j) = rng.uniform(r(j, 0), r(j, 1));
  return p;
}
}  // namespace

int main(int argc, char** argv) {
  std::string grid_path;
  int threads = 0;
  std::size_t n_meas = 500000, n_stab = 3000000;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--threads" && i + 1 < argc) threads = std::stoi(argv[++i]);
    else if (a == "--poses" && i + 1 < argc) n_meas = std::stoul(argv[++i]);
    else if (a == "--stability-poses" && i + 1 < argc) n_stab = std::stoul(argv[++i]);
    else grid_path = a;
  }
  try {
    const gp::GridData g = grid_path.empty() ? gp::make_synthetic_grid() : gp::read_grid(grid_path, {});
    nlohmann::json out;
    out["grid_points"] = g.poses.rows();
    out["threads"] = util::thread_count(threads);
    gp::ObjectModelOptions o;
    o.restarts = 0;  // as scikit-learn's n_restarts_optimizer=0
    o.threads = threads;
    for (const std::string inf : {"exact", "fitc"}) {
      o.inference = inf;
      o.inducing_count = 151;
      double w0 = wall(), c0 = cpu();
      const gp::ObjectModel m = gp::ObjectModel::fit(g, o);
      out["fit_" + inf] = {{"wall_s", wall() - w0}, {"cpu_s", cpu() - c0}, {"report", m.fit_report()["outputs"]}};
      if (inf == "exact") continue;
      const Eigen::MatrixXd pm = random_poses(n_meas, 1, m.input_ranges());
      const Eigen::MatrixXd ps = random_poses(n_stab, 2, m.input_ranges());
      Eigen::MatrixXd mean, var;
      w0 = wall(), c0 = cpu();
      m.predict(pm, &mean, &var, threads);
      const double wm = wall() - w0, cm = cpu() - c0;
      w0 = wall(), c0 = cpu();
      const Eigen::VectorXd s = m.predict_stability(ps, threads);
      const double ws = wall() - w0, cs = cpu() - c0;
      out["predict_fitc151"] = {{"measurement_gps", m.measurement_count()},
                                {"measurement_poses", n_meas},
                                {"measurement_mean_var_wall_s", wm},
                                {"measurement_mean_var_cpu_s", cm},
                                {"stability_poses", n_stab},
                                {"stability_mean_wall_s", ws},
                                {"stability_mean_cpu_s", cs},
                                {"total_wall_s", wm + ws},
                                {"total_cpu_s", cm + cs},
                                {"checksum", mean.sum() + var.sum() + s.sum()}};
    }
    std::cout << out.dump(2) << "\n";
  } catch (const std::exception& e) {
    std::cerr << "bench_gp: error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
