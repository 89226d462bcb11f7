// grasp-ml action: embodiment-independent grasp actions (thesis chapter 3).
//   action validate FILE.xml                      check an abstract state machine
//   action translate FILE.xml --platform P        print the CSM and the fall-backs
//   action run FILE.xml --platform sim:3f [--stability model.gmb]   execute it; run log JSON + Fig. 3.14 PNG
#include <cstdio>
#include <iostream>
#include <memory>

#include "commands/commands.hpp"
#include "graspml/action/asm.hpp"
#include "graspml/action/platforms.hpp"
#include "graspml/action/plot.hpp"
#include "graspml/action/runtime.hpp"
#include "graspml/action/sim_platform.hpp"
#include "graspml/learn/model_bundle.hpp"
#include "graspml/util/atomic_file.hpp"
#include "graspml/util/config.hpp"
#include "graspml/util/error.hpp"

namespace graspml::app {
namespace {

struct ActionOptions {
  std::string file;
  std::string platform = "kin:pjg";
  std::string config;
  std::vector<std::string> sets;
  std::optional<double> object_mass;
  std::string stability;
  std::string log, plot;
  double dt = 0.01, max_time = 120;
  bool json = false;
};

// The bundle is read only for a platform that can use it (a usage error first).
std::shared_ptr<const learn::ModelBundle> stability_bundle(const ActionOptions& o) {
  if (o.stability.empty()) return nullptr;
  if (o.platform.rfind("sim:", 0) != 0)
    throw UsageError("--stability: platform '" + o.platform +
                     "' has no taxel arrays to feed a model bundle; use sim:pjg or sim:3f");
  return std::make_shared<learn::ModelBundle>(learn::load_model_bundle(o.stability));
}

nlohmann::json platform_config(const ActionOptions& o) {
  auto cfg = util::load_json_file(o.config.empty() ? util::config_path("actions/platforms.json") : o.config);
  util::apply_overrides(cfg, o.sets);
  if (o.object_mass) {
    if (*o.object_mass <= 0) throw UsageError("--object-mass must be positive");
    cfg["kin_world"]["object_mass"] = *o.object_mass;
    cfg["sim_world"]["object_mass"] = *o.object_mass;
  }
  return cfg;
}

void run_validate(const ActionOptions& o) {
  const auto m = action::load_asm_file(o.file);
  if (o.json) {
    std::cout << nlohmann::json{{"file", o.file}, {"valid", true}, {"states", m.states.size()},
                                {"transitions", m.transitions.size()}, {"start", m.start}}
                     .dump(2)
              << "\n";
  } else {
    std::cout << o.file << ": valid (" << m.states.size() << " states, " << m.transitions.size()
              << " transitions, start '" << m.start << "')\n";
  }
}

void run_translate(const ActionOptions& o) {
  const auto m = action::load_asm_file(o.file);
  const auto bundle = stability_bundle(o);
  auto p = action::make_platform(o.platform, platform_config(o), bundle, o.stability);
  const auto csm = action::translate(m, *p.factory);
  if (o.json) {
    std::cout << nlohmann::json{{"platform", csm.report.platform}, {"grip_force", csm.report.grip_force},
                                {"states", csm.report.states}, {"transitions", csm.report.transitions},
                                {"fallbacks", csm.report.fallbacks}}
                     .dump(2)
              << "\n";
  } else {
    std::cout << action::format_report(csm.report);
  }
}

void run_run(const ActionOptions& o) {
  if (o.dt <= 0 || o.max_time <= 0) throw UsageError("--dt and --max-time must be positive");
  const auto m = action::load_asm_file(o.file);
  const auto cfg = platform_config(o);
  const auto bundle = stability_bundle(o);
  auto p = action::make_platform(o.platform, cfg, bundle, o.stability);
  auto csm = action::translate(m, *p.factory);
  auto world = action::make_world(p, m.object);
  action::RunOptions ro;
  ro.dt = o.dt;
  ro.max_time = o.max_time;
  const auto rep = action::run_csm(csm, *world, ro);
  auto log = rep.to_json(csm);
  log["file"] = o.file;
  log["declared_mass"] = *m.object.weight;
  const auto info = world->info();
  log["actual_mass"] = info.at("actual_mass");
  log["world"] = info;
  if (p.stability) {
    log["stability"] = p.stability->trace_json();
    log["stability"]["file"] = o.stability;
  }
  // Write both outputs only after the run finished; each is atomic.
  if (!o.log.empty()) util::write_text_atomic(o.log, log.dump(1) + "\n");
  if (!o.plot.empty())
    action::write_force_plot(rep, o.plot, o.platform + ": " + rep.outcome + " (" + rep.end_state + ")");
  if (o.json) {
    log.erase("trace");
    std::cout << log.dump(2) << "\n";
  } else {
    std::cout << "platform " << o.platform << ", object mass " << info.at("actual_mass").get<double>() << " kg (declared "
              << *m.object.weight << " kg)\n";
    for (const auto& v : rep.visits) {
      std::printf("  %7.2f s  %-18s", v.enter, v.state.c_str());
      if (v.transition_line) {
        std::string c;
        for (const auto& s : v.fired) c += (c.empty() ? "" : "+") + s;
        std::printf(" left at %.2f s on %s", v.leave, c.c_str());
      }
      std::printf("\n");
    }
    std::cout << "outcome: " << rep.outcome << " (" << rep.end_state << ") after " << rep.duration << " s\n";
  }
  std::cout.flush();
  // A failure end state is a detected failure (3.4.2), reported like any failed command.
  if (rep.outcome != "success")
    throw Error("the action ended in " + rep.outcome + " state '" + rep.end_state + "' at " +
                std::to_string(rep.duration) + " s" + (o.log.empty() ? "" : " (run log: " + o.log + ")"));
}

void add_common(CLI::App* c, ActionOptions& o, bool platform) {
  c->add_option("file", o.file, "abstract state machine (XML, thesis Fig. 3.5)")->required();
  c->add_flag("--json", o.json, "machine-readable output");
  if (!platform) return;
  c->add_option("--platform", o.platform, "kin:pjg, kin:3f (kinematic world), sim:pjg, sim:3f (MuJoCo simulation)");
  c->add_option("--config", o.config, "platform capabilities (default: configs/actions/platforms.json)");
  c->add_option("--set", o.sets, "override a platform value, e.g. --set 3f.grip_safety=3 kin_world.object_mass=1.5 or sim_world.timestep=0.001");
}

}  // namespace

void register_action(CLI::App& parent) {
  auto opt = std::make_shared<ActionOptions>();
  auto* a = parent.add_subcommand("action", "embodiment-independent grasp actions: validate, translate and run an abstract state machine (thesis ch. 3)");
  a->require_subcommand(1);
  auto* v = a->add_subcommand("validate", "check an ASM: unknown states/conditions, reachability, poses, transport without grasp");
  add_common(v, *opt, false);
  v->callback([opt] { run_validate(*opt); });
  auto* t = a->add_subcommand("translate", "translate an ASM for a platform; prints the CSM and every fall-back");
  add_common(t, *opt, true);
  t->callback([opt] { run_translate(*opt); });
  auto* r = a->add_subcommand("run", "run an ASM on a platform to its end state; run log JSON and Fig. 3.14 plot");
  add_common(r, *opt, true);
  r->add_option("--object-mass", opt->object_mass, "actual object mass in kg (3.4.2: heavier than declared -> grasp_lost)");
  t->add_option("--stability", opt->stability, "translate with the model bundle's grasp_stable/grasp_lost (see run)");
  r->add_option("--stability", opt->stability, "model bundle (grasp-ml train) for grasp_stable/grasp_lost instead of the tactile force rule; sim:* only, trained for the same hand");
  r->add_option("--log", opt->log, "run log JSON: states, transitions, times, sensor traces");
  r->add_option("--plot", opt->plot, "PNG: total tactile force with state changes (Fig. 3.14)");
  r->add_option("--dt", opt->dt, "control period [s]");
  r->add_option("--max-time", opt->max_time, "give up after this many seconds (outcome time_limit, exit 1)");
  r->footer("Examples:\n"
            "  grasp-ml action run configs/actions/pick_and_place.xml --platform sim:3f --log run.json --plot run.png\n"
            "  grasp-ml action run configs/actions/pick_and_place.xml --platform sim:pjg --object-mass 1.5 --plot fail.png\n"
            "  grasp-ml action run configs/actions/pick_and_place.xml --platform sim:pjg --stability model.gmb");
  r->callback([opt] { run_run(*opt); });
}

}  // namespace graspml::app
