// grasp-ml plan: probabilistic grasping under pose uncertainty (thesis
// chapter 5). `plan run` executes Algorithm 5.1 against a world and prints one
// line per grasp; `plan bench` repeats it over random true poses (Table 5.1).
// Option parsing and printing only; the algorithms are in lib/graspml/plan.
#include <filesystem>
#include <iostream>
#include <map>
#include <memory>
#include <mutex>

#include "commands/commands.hpp"
#include "graspml/plan/bench.hpp"
#include "graspml/plan/catalog.hpp"
#include "graspml/plan/planner.hpp"
#include "graspml/plan/report.hpp"
#include "graspml/util/atomic_file.hpp"
#include "graspml/util/config.hpp"
#include "graspml/util/error.hpp"
#include "graspml/util/progress.hpp"
#include "graspml/util/rng.hpp"
#if GRASPML_HW_HAS_PLAN
#include "graspml/hw/plan_world.hpp"
#endif
#if GRASPML_SIM_HAS_PLAN
#include "graspml/sim/plan_world.hpp"
#endif

namespace graspml::app {
namespace {

struct PlanCommon {
  std::string config;
  std::vector<std::string> sets;
  std::string inference, optimizer, objective;
  int particles = 0;
  int threads = 0;
  std::uint64_t seed = 1;
  bool json = false;
};

struct PlanRunOptions : PlanCommon {
  std::string object = "rect6x2";
  std::string world = "model";
  std::vector<double> true_pose;
  std::string sim_object;
  int grasps = 0;
  double threshold = -1;
  std::string output;
  bool no_png = false;
};

struct PlanBenchOptions : PlanCommon {
  std::string objects;
  int runs = 100;
  int grasps = 4;
  std::string world = "model";
  std::string sim_objects;
  std::string output, csv;
};

// Worlds of the modules after plan (world.hpp): the MuJoCo hands and the
// JSON-Lines bridge. Registered once, before any world is made.
void register_worlds() {
  static std::once_flag once;
  std::call_once(once, [] {
#if GRASPML_SIM_HAS_PLAN
    sim::register_plan_world();
#endif
#if GRASPML_HW_HAS_PLAN
    hw::register_plan_world();
#endif
  });
}

nlohmann::json world_options(const nlohmann::json& config) {
  nlohmann::json w = config.value("world", nlohmann::json::object());
  if (!w.is_object()) throw UsageError("configuration: \"world\" must be an object");
  return w;
}

// The effective configuration: file, then --set, then the explicit flags.
struct Loaded {
  nlohmann::json json;
  std::string where;
  plan::PlannerConfig planner;
};

Loaded load(const PlanCommon& o) {
  Loaded l;
  l.where = o.config.empty() ? util::config_path("plan.json") : o.config;
  l.json = util::load_json_file(l.where);
  util::apply_overrides(l.json, o.sets);
  if (!l.json.contains("planner")) throw UsageError(l.where + ": missing the \"planner\" section");
  l.planner = plan::PlannerConfig::from_json(l.json["planner"], l.where);
  if (!o.inference.empty()) l.planner.inference = plan::parse_inference(o.inference);
  if (!o.optimizer.empty()) l.planner.optimizer = plan::parse_optimizer(o.optimizer);
  if (!o.objective.empty() && o.objective != "both") l.planner.objective = plan::parse_objective(o.objective);
  if (o.particles > 0) l.planner.particles = static_cast<std::size_t>(o.particles);
  return l;
}

double world_threshold(const Loaded& l) {
  const auto& w = l.json.value("world", nlohmann::json::object());
  const double t = w.value("outcome_threshold", 0.5);
  if (!(t >= 0.0 && t <= 1.0)) throw UsageError(l.where + ": 'world.outcome_threshold' must be in [0, 1]");
  return t;
}

plan::Pose pose3(const nlohmann::json& j, const std::string& key, const std::string& where, plan::Pose fallback) {
  if (!j.contains(key)) return fallback;
  const auto& a = j[key];
  if (!a.is_array() || a.size() != 3 || !a[0].is_number() || !a[1].is_number() || !a[2].is_number())
    throw UsageError(where + ": '" + key + "' must be an array of 3 numbers");
  return {a[0].get<double>(), a[1].get<double>(), a[2].get<double>()};
}

void add_common(CLI::App* c, PlanCommon& o) {
  c->add_option("--config", o.config, "planner configuration (default: configs/plan.json)");
  c->add_option("--set", o.sets, "override a configuration value, e.g. --set planner.pso.particles=20");
  c->add_option("--inference", o.inference, "posterior update: metropolis (Alg. 5.5) or particle_filter (Alg. 5.4)");
  c->add_option("--optimizer", o.optimizer, "grasp optimiser: pso or particles (Alg. 5.3)");
  c->add_option("--particles", o.particles, "pose particles n (default 1000)")->check(CLI::Range(2, 10'000'000));
  c->add_option("--seed", o.seed, "seed of every random choice");
  c->add_option("--threads", o.threads, "worker threads (0 = all cores)")->check(CLI::Range(0, 1024));
  c->add_flag("--json", o.json, "machine-readable output on stdout");
}

void run_plan_run(const PlanRunOptions& o) {
  Loaded l = load(o);
  if (o.grasps > 0) l.planner.max_grasps = o.grasps;
  if (o.threshold >= 0) l.planner.threshold = o.threshold;
  const auto model = plan::make_object_model(o.object, l.json, l.where);
  plan::WorldRequest req;
  req.model = model;
  if (!o.true_pose.empty()) {
    if (o.true_pose.size() != 3) throw UsageError("--true-pose needs three values x,y,theta");
    req.true_pose = plan::Pose(o.true_pose[0], o.true_pose[1], o.true_pose[2]);
  }
  req.outcome_threshold = world_threshold(l);
  req.options = world_options(l.json);
  if (!o.sim_object.empty()) req.options["sim"]["object"] = o.sim_object;
  register_worlds();
  std::uint64_t world_seed = o.seed ^ 0x5EEDull;
  req.seed = util::splitmix64(world_seed);
  auto world = plan::make_world(o.world, req);
  if (!o.output.empty()) {
    // Fail before the run, not after it, when the output cannot be written.
    namespace fs = std::filesystem;
    const fs::path out(o.output), parent = fs::path(o.output).parent_path();
    std::error_code ec;
    if (fs::exists(out, ec) && !fs::is_directory(out, ec)) throw IoError(o.output + ": exists and is not a folder");
    if (!parent.empty() && !fs::is_directory(parent, ec))
      throw IoError(o.output + ": cannot write: folder '" + parent.string() + "' does not exist");
  }
  const plan::Planner planner(*model, l.planner, o.threads);
  const auto names = model->measurement_names();
  // With --world jsonl:- the requests to the robot go to stdout, so
  // everything meant for the user goes to stderr.
  std::ostream& out = (o.world == "jsonl:-" || o.world == "jsonl:" || o.world == "jsonl") ? std::cerr : std::cout;
  if (!o.json)
    out << "plan: " << world->describe() << "; " << l.planner.particles << " particles, "
              << plan::to_string(l.planner.inference) << ", " << plan::to_string(l.planner.optimizer) << ", objective "
              << plan::to_string(l.planner.objective) << ", p = " << l.planner.threshold << "\n";
  const auto result = planner.run(*world, o.seed, [&](const plan::GraspRecord& r) {
    if (!o.json) out << plan::grasp_line(r, names) << std::endl;
  });
  auto j = plan::episode_json(result, *model, o.world, o.seed);
  j["config"] = l.json["planner"];
  if (!o.output.empty()) plan::write_episode_files(o.output, result, j, world->true_pose(), !o.no_png);
  if (o.json) {
    out << j.dump(2) << "\n";
  } else {
    out << (result.reached_threshold ? "stopped: P(S|G) > p" : "stopped: maximum number of grasps") << "\n";
  }
}

std::vector<std::string> split_list(const std::string& s) {
  std::vector<std::string> out;
  std::string cur;
  for (char ch : s + ",") {
    if (ch == ',') {
      if (!cur.empty()) out.push_back(cur);
      cur.clear();
    } else {
      cur += ch;
    }
  }
  return out;
}

void run_plan_bench(const PlanBenchOptions& o) {
  Loaded l = load(o);
  plan::BenchOptions b;
  const auto bench_cfg = l.json.value("bench", nlohmann::json::object());
  if (!o.objects.empty()) {
    b.objects = split_list(o.objects);
  } else if (bench_cfg.contains("objects")) {
    b.objects = bench_cfg["objects"].get<std::vector<std::string>>();
  }
  if (b.objects.empty()) throw UsageError("plan bench: no objects (--objects a,b,c)");
  std::map<std::string, std::shared_ptr<const plan::ObjectModel>> models;
  for (const auto& name : b.objects) models[name] = plan::make_object_model(name, l.json, l.where);
  b.true_low = pose3(bench_cfg, "true_pose_low", l.where, b.true_low);
  b.true_high = pose3(bench_cfg, "true_pose_high", l.where, b.true_high);
  if (o.objective == "both") {
    b.objectives = {plan::Objective::stability, plan::Objective::information};
  } else {
    b.objectives = {l.planner.objective};
  }
  b.runs = o.runs;
  b.grasps = o.grasps;
  b.seed = o.seed;
  b.threads = o.threads;
  b.outcome_threshold = world_threshold(l);
  if (o.world != "model" && !o.world.empty()) {
    // Each object's grasps executed in a world other than its own model
    // (Table 5.1 on the simulated hands): --sim-objects names the simulated
    // object of each --objects entry, in order.
    const auto sim_objects = split_list(o.sim_objects);
    if (!sim_objects.empty() && sim_objects.size() != b.objects.size())
      throw UsageError("--sim-objects has " + std::to_string(sim_objects.size()) + " names for " +
                       std::to_string(b.objects.size()) + " objects");
    register_worlds();
    auto options = std::make_shared<nlohmann::json>(world_options(l.json));
    auto mu = std::make_shared<std::mutex>();
    const double threshold = b.outcome_threshold;
    const std::string world = o.world;
    std::map<std::string, std::string> sim_of;
    for (std::size_t i = 0; i < sim_objects.size(); ++i) sim_of[b.objects[i]] = sim_objects[i];
    b.world = [=](const std::string& object, const plan::Pose& truth, std::uint64_t seed) {
      plan::WorldRequest req;
      req.model = models.at(object);
      req.true_pose = truth;
      req.outcome_threshold = threshold;
      req.seed = seed;
      req.options = *options;
      if (auto it = sim_of.find(object); it != sim_of.end()) req.options["sim"]["object"] = it->second;
      // Building a MuJoCo model is not known to be thread-safe; the runs
      // themselves are (one mjModel copy and mjData per world).
      std::lock_guard<std::mutex> lock(*mu);
      return plan::make_world(world, req);
    };
    // Fail now, not after the first run, when the world cannot be made.
    b.world(b.objects.front(), b.true_low, 0);
  }
  if (!o.output.empty()) util::AtomicOutput probe(o.output);
  if (!o.csv.empty()) util::AtomicOutput probe(o.csv);
  util::Progress progress("plan bench", b.objects.size() * b.objectives.size() * static_cast<std::size_t>(b.runs));
  const auto r = plan::run_bench([&](const std::string& n) { return models.at(n); }, l.planner, b,
                                 [&] { progress.advance(); });
  progress.finish();
  const std::string md = plan::bench_markdown(r);
  if (!o.output.empty()) util::write_text_atomic(o.output, md);
  if (!o.csv.empty()) util::write_text_atomic(o.csv, plan::bench_csv(r));
  if (o.json) {
    auto j = plan::bench_json(r);
    j["config"] = l.json["planner"];
    std::cout << j.dump(2) << "\n";
  } else {
    std::cout << md;
  }
}

}  // namespace

void register_plan(CLI::App& parent) {
  auto* c = parent.add_subcommand("plan", "Grasp under pose uncertainty: pose posterior from grasp attempts, "
                                          "grasp choice marginalised over it (thesis chapter 5)");
  c->require_subcommand(1);
  c->footer("Examples:\n  grasp-ml plan run --object rect6x2 --true-pose 0,-0.3,-15 -o fig55/\n"
            "  grasp-ml plan bench --runs 100 --grasps 4 --objective both");

  auto ro = std::make_shared<PlanRunOptions>();
  auto* run = c->add_subcommand("run", "Run Algorithm 5.1 once and print every grasp");
  run->footer("Example:\n  grasp-ml plan run --object rect6x2 --world model --true-pose 0,-0.3,-15 "
              "--inference particle_filter --optimizer particles -o out/");
  add_common(run, *ro);
  run->add_option("--object", ro->object, "object model: a name from configs/plan.json \"objects\" or a .gpm file");
  run->add_option("--world", ro->world, "where grasps are executed: model (simulate from the object model), "
                                        "sim:<hand>, jsonl:<address>");
  run->add_option("--true-pose", ro->true_pose, "true object pose x,y,theta (worlds model and sim)")->delimiter(',');
  run->add_option("--sim-object", ro->sim_object, "object the simulated hand grasps (default: config world.sim.object)");
  run->add_option("--grasps", ro->grasps, "maximum number of grasps (default from config)")->check(CLI::Range(1, 1000));
  run->add_option("--threshold", ro->threshold, "stop when P(S|G) > p (default from config)")->check(CLI::Range(0.0, 1e9));
  run->add_option("--objective", ro->objective, "stability (eq. 5.3) or information (expected posterior entropy)");
  run->add_option("-o,--output", ro->output, "folder for posterior_<q>.csv/.png per grasp and run.json");
  run->add_flag("--no-png", ro->no_png, "write the CSV files only");
  run->callback([ro] { run_plan_run(*ro); });

  auto bo = std::make_shared<PlanBenchOptions>();
  auto* bench = c->add_subcommand("bench", "Table 5.1: stable-grasp fraction after grasp 1..k over random true poses");
  bench->footer("Example:\n  grasp-ml plan bench --runs 100 --grasps 4 --objects rect6x2,rect4x2,bar8x1 "
                "--objective both -o table.md");
  add_common(bench, *bo);
  bench->add_option("--objects", bo->objects, "comma-separated objects (default: config bench.objects)");
  bench->add_option("--runs", bo->runs, "runs (random true poses) per object")->check(CLI::Range(1, 1'000'000));
  bench->add_option("--grasps", bo->grasps, "grasps per run")->check(CLI::Range(1, 1000));
  bench->add_option("--world", bo->world, "where grasps are executed: model (default) or sim:<hand>");
  bench->add_option("--sim-objects", bo->sim_objects, "simulated object per --objects entry (with --world sim:...)");
  bench->add_option("--objective", bo->objective, "stability, information, or both (comparison)");
  bench->add_option("-o,--output", bo->output, "write the Markdown tables here too");
  bench->add_option("--csv", bo->csv, "write the per-grasp numbers as CSV");
  bench->callback([bo] { run_plan_bench(*bo); });
}

}  // namespace graspml::app
