// grasp-ml eval: cross-validation and the thesis result matrices (4.5.2-4.5.3);
// grasp-ml eval merge: join the shards of a batch.
#include <iostream>
#include <memory>
#include <tuple>

#include "commands/commands.hpp"
#include "commands/eval_continuous.hpp"
#include "graspml/eval/batch.hpp"
#include "graspml/eval/results.hpp"
#include "graspml/util/error.hpp"
#include "graspml/util/strings.hpp"

namespace graspml::app {
namespace {

struct EvalCliOptions {
  eval::EvalOptions o;
  std::vector<std::string> positional;
  std::string names, sizes, shard;
  std::string compensate;  // comma list (drift, issue #14)
  int folds = 0;
  std::uint64_t seed = 0;
  bool seed_given = false;
  std::size_t max_samples = 0;
  bool json = false, quiet = false, print_config = false, plan = false;
  bool continuous = false;
  ContinuousEvalArgs cont;  ///< the --continuous-only options
};

struct MergeCliOptions {
  eval::MergeOptions o;
  bool json = false, quiet = false;
};

void print_report(const eval::EvalReport& r, bool json, bool quiet, bool shard) {
  if (json) {
    nlohmann::json j = {{"cells", r.cells_total}, {"cells_in_run", r.cells_in_shard}, {"from_cache", r.from_cache},
                        {"computed", r.computed}, {"corrupt_cache_entries", r.corrupt}, {"written", r.written},
                        {"seconds", r.seconds}};
    std::cout << j.dump(2) << "\n";
    return;
  }
  if (!r.markdown.empty() && !quiet) std::cout << r.markdown;
  if (!quiet) {
    std::cerr << "eval: " << r.cells_total << " cells";
    if (shard) std::cerr << " (" << r.cells_in_shard << " in this shard)";
    std::cerr << "; " << r.from_cache << " from cache, " << r.computed << " computed";
    if (r.corrupt) std::cerr << " (" << r.corrupt << " corrupt cache entries recomputed)";
    std::cerr << " in " << r.seconds << " s";
    if (!r.written.empty()) std::cerr << "; wrote " << r.written.front() << (r.written.size() > 1 ? " ..." : "");
    std::cerr << "\n";
  }
}

// eval --continuous (thesis 4.5.4) shares the data, feature, classifier,
// fold, seed, --set, --threads, --test and -o options with the grid; the
// grid-only options make no sense there and are refused by name.
void run_continuous_cli(EvalCliOptions& c, const std::vector<const CLI::Option*>& grid_only) {
  for (const CLI::Option* opt : grid_only)
    if (opt->count() > 0) throw UsageError(opt->get_name() + " does not apply to eval --continuous");
  ContinuousEvalArgs a = c.cont;
  a.data = c.positional;
  a.data.insert(a.data.end(), c.o.data.begin(), c.o.data.end());
  a.test = c.o.test_data;
  a.where = c.o.where;
  a.classifiers = c.o.classifiers;
  a.features = c.o.features;
  a.sets = c.o.sets;
  a.folds = c.folds;
  if (c.seed_given) a.seed = c.seed;
  a.threads = c.o.threads;
  a.json = c.json;
  a.quiet = c.quiet;
  a.output = c.o.output;
#if GRASPML_HAS_TEMPORAL
  run_eval_continuous(a);
#else
  throw UsageError("eval --continuous needs the temporal module, which this build leaves out");
#endif
}

void run_eval_cli(EvalCliOptions& c) {
  eval::EvalOptions& o = c.o;
  o.data.insert(o.data.begin(), c.positional.begin(), c.positional.end());
  if (!c.names.empty()) o.names = util::split_list(c.names);
  if (!c.sizes.empty())
    for (const auto& s : util::split_list(c.sizes)) {
      try {
        std::size_t p = 0;
        const long long v = std::stoll(s, &p);
        if (p != s.size() || v <= 0) throw std::invalid_argument(s);
        o.sizes.push_back(static_cast<std::size_t>(v));
      } catch (const std::exception&) {
        throw UsageError("--sizes '" + c.sizes + "': expected positive integers, e.g. 50,100,150,200");
      }
    }
  if (!c.shard.empty()) std::tie(o.shard_k, o.shard_n) = eval::parse_shard(c.shard);
  // --train-sessions / --test-sessions serve both modes (cross-session, issue #14).
  o.train_sessions = util::split_list(c.cont.train_sessions);
  o.test_sessions = util::split_list(c.cont.test_sessions);
  o.compensations = util::split_list(c.compensate);
  if (c.folds) o.folds = c.folds;
  if (c.seed_given) o.seed = c.seed;
  if (c.max_samples) o.max_samples = c.max_samples;
  if (c.print_config) {
    std::cout << eval::effective_config(o).dump(2) << "\n";
    return;
  }
  if (c.plan) {
    const eval::Plan p = eval::plan_eval(o);
    nlohmann::json units = nlohmann::json::array();
    for (const auto& u : p.units) {
      nlohmann::json folds = nlohmann::json::array();
      for (const auto& s : u.splits) folds.push_back({{"train", s.train.size()}, {"test", s.test.size()}});
      units.push_back({{"id", u.info.id}, {"label", u.info.label}, {"samples", u.eval_rows.size()}, {"folds", folds}});
    }
    std::cout << nlohmann::json({{"features", p.features}, {"classifiers", p.config["classifier_list"]}, {"units", units}})
                     .dump(2)
              << "\n";
    return;
  }
  print_report(eval::run_eval(o), c.json, c.quiet, o.shard_n > 0);
}

}  // namespace

void register_eval(CLI::App& parent) {
  auto c = std::make_shared<EvalCliOptions>();
  auto* cmd = parent.add_subcommand("eval", "Cross-validate feature x classifier combinations (thesis 4.5.2-4.5.3)");
  cmd->footer(
      "Examples:\n"
      "  grasp-ml eval --data D1.h5 D2.h5 --features all --classifiers all -o results/   (Tables 4.3-4.5)\n"
      "  grasp-ml eval objects.h5 --features moments -c adaboost --protocol loo --group object   (Table 4.7)\n"
      "  grasp-ml eval cyl.h5 --protocol train-test --test box.h5 cone.h5 -f moments -c adaboost (Table 4.8)\n"
      "  grasp-ml eval real.h5 --protocol train-test --group session --train-on day1   (cross-session)\n"
      "  grasp-ml eval s.h5 --train-sessions s1 --test-sessions s2 --compensate none,baseline+robust,session\n"
      "  grasp-ml eval obj.h5 --protocol curve --sizes 50,100,150,200 -f moments -c adaboost  (Table 4.6)\n"
      "  grasp-ml eval sim.h5 --protocol hierarchy --level root --level object_class --level object_class,strategy\n"
      "  grasp-ml eval --data D*.h5 --shard 3/8 -o out/ && grasp-ml eval merge out/shard-*.json -o final/\n"
      "Continuous stability (thesis 4.5.4; defaults in configs/temporal.json):\n"
      "  grasp-ml eval --continuous grasps.h5 -o out/                          (10-fold CV, Tables 4.11-4.15)\n"
      "  grasp-ml eval --continuous grasps.h5 --search --json                  ((w, thr), (alpha, thr) on training folds)\n"
      "  grasp-ml eval --continuous d1.h5 --test d2.h5                         (train on D1, test on D2: Table 4.16)\n"
      "  grasp-ml eval --continuous all.h5 --train-sessions s1 --test-sessions s2\n"
      "  grasp-ml eval --continuous grasps.h5 -o out/ --plot-sequences g3,g7   (Figs 4.6-4.7 in out/plots/)\n"
      "  grasp-ml eval --continuous grasps.h5 --save-model model.gmb           (then: grasp-ml stream --model model.gmb)\n"
      "Inputs are features.h5 or grasps.h5 (features extracted with configs/features.json + --set features.*).\n"
      "Outputs in -o FOLDER: matrix.md/.csv, summary.md (Table 4.3), confusion.md, results.json, cache/,\n"
      "histograms/*.png with --histograms. Defaults: configs/eval.json; docs/eval.md explains the rules.");
  cmd->add_option("data", c->positional, "data files (features.h5 or grasps.h5; - for stdin)");
  cmd->add_option("--data", c->o.data, "data files (as the positional arguments)");
  cmd->add_option("--names", c->names, "comma-separated row names for the data files (default: file stems)");
  cmd->add_option("-f,--features", c->o.features, "representations: all, or e.g. moments,histogram,pca");
  cmd->add_option("-c,--classifiers", c->o.classifiers, "classifiers: all (svm,gmm,knn,adaboost) or a list");
  cmd->add_option("--protocol", c->o.protocol, "kfold (default), loo, train-test, curve or hierarchy");
  cmd->add_option("-k,--folds", c->folds, "folds of the cross-validation (default 10)")->check(CLI::Range(2, 1000000));
  cmd->add_option("--seed", c->seed, "seed of balancing, folds and training")->each([c](const std::string&) { c->seed_given = true; });
  cmd->add_option("--group", c->o.group, "group column for loo / train-test (object, object_class, strategy, session)");
  cmd->add_option("--train-on", c->o.train_on, "train-test by group: the value to train on");
  cmd->add_option("--test-on", c->o.test_on, "train-test by group: the value(s) to test on (default: every other)");
  cmd->add_flag("--leave-one-session-out", c->o.leave_one_session_out, "train on all other sessions, test on each");
  cmd->add_option("--compensate", c->compensate,
                  "drift compensations to compare, one row each: none,baseline,robust,session (+ combines; "
                  "session is transductive); docs/drift.md");
  cmd->add_option("--test", c->o.test_data, "train-test by files: test files (one training file in --data)");
  cmd->add_option("--sizes", c->sizes, "curve: balanced training-set sizes, e.g. 50,100,150,200");
  cmd->add_option("--level", c->o.levels, "hierarchy: group keys of one level (root, object_class, object_class,strategy)");
  cmd->add_option("--where", c->o.where, "keep rows with COLUMN=VALUE (or COLUMN!=VALUE); repeatable");
  cmd->add_option("--max-samples", c->max_samples, "balanced cap on the samples of each unit");
  cmd->add_option("--significance", c->o.significance, "intervals (Agresti-Coull, default) or mcnemar");
  cmd->add_option("--set", c->o.sets, "override a config value: folds=5, svm.C=1, features.histogram.bins=20");
  cmd->add_option("-o,--output", c->o.output, "output folder");
  cmd->add_option("--cache", c->o.cache, "cache folder (default: OUTPUT/cache)");
  cmd->add_flag("--no-cache", c->o.no_cache, "do not read or write the cell cache");
  cmd->add_option("--shard", c->shard, "run only shard K of N (K/N), for job arrays; merge with 'eval merge'");
  cmd->add_flag("--histograms", c->o.histograms, "write Fig. 4.15 log-likelihood-ratio histograms (PNG)");
  cmd->add_option("--threads", c->o.threads, "worker threads (0 = all cores)")->check(CLI::NonNegativeNumber);
  cmd->add_flag("--json", c->json, "print a JSON summary on stdout instead of the table");
  cmd->add_flag("--print-config", c->print_config, "print the effective configuration and exit");
  cmd->add_flag("--plan", c->plan, "print the evaluation units and fold sizes and exit");
  cmd->add_flag("-q,--quiet", c->quiet, "print nothing on success");

  const std::string cont = "Continuous stability (thesis 4.3, 4.5.4)";
  cmd->add_flag("--continuous", c->continuous, "run the continuous protocol (Tables 4.11-4.16) instead of the grid")->group(cont);
  cmd->add_option("--train-sessions", c->cont.train_sessions,
                  "cross-session validation: train on these sessions of the input (grid: comma list; Table 4.16)");
  cmd->add_option("--test-sessions", c->cont.test_sessions,
                  "... and test on this one (grid: comma list, default every other session)");
  cmd->add_flag("--search", c->cont.search, "search (w, thr) and (alpha, thr) on the training folds only")->group(cont);
  cmd->add_option("--plots", c->cont.plots_dir, "write Figs 4.6-4.7 style PNGs into this folder (default with -o: OUTPUT/plots)")->group(cont);
  cmd->add_option("--plot-sequences", c->cont.plot_sequences, "comma-separated sequence ids to plot (default: one stable, one unstable)")->group(cont);
  cmd->add_option("--per-sample", c->cont.per_sample, "CSV of every test sample's output and filter values")->group(cont);
  cmd->add_option("--save-model", c->cont.save_model, "also train on all training data and write a .gmb for grasp-ml stream")->group(cont);
  std::vector<const CLI::Option*> continuous_only;
  for (const auto* name : {"--search", "--plots", "--plot-sequences", "--per-sample", "--save-model"})
    continuous_only.push_back(cmd->get_option(name));
  std::vector<const CLI::Option*> grid_only;
  for (const auto* name : {"--names", "--protocol", "--group", "--train-on", "--sizes", "--level", "--max-samples",
                           "--significance", "--cache", "--no-cache", "--shard", "--histograms", "--print-config", "--plan",
                           "--test-on", "--leave-one-session-out", "--compensate"})
    grid_only.push_back(cmd->get_option(name));

  auto m = std::make_shared<MergeCliOptions>();
  auto* merge = cmd->add_subcommand("merge", "Join shard files of one eval run into its tables");
  merge->footer("Example:\n  grasp-ml eval merge out/shard-*.json -o final/");
  merge->add_option("shards", m->o.inputs, "shard files (shard-K-of-N.json)")->required();
  merge->add_option("-o,--output", m->o.output, "output folder")->required();
  merge->add_flag("--histograms", m->o.histograms, "write the Fig. 4.15 histograms too");
  merge->add_flag("--json", m->json, "print a JSON summary on stdout");
  merge->add_flag("-q,--quiet", m->quiet, "print nothing on success");
  merge->callback([m] { print_report(eval::run_eval_merge(m->o), m->json, m->quiet, false); });

  cmd->callback([c, cmd, continuous_only, grid_only] {
    if (cmd->got_subcommand("merge")) return;
    if (c->continuous) return run_continuous_cli(*c, grid_only);
    for (const CLI::Option* opt : continuous_only)
      if (opt->count() > 0) throw UsageError(opt->get_name() + " needs --continuous");
    run_eval_cli(*c);
  });
}

}  // namespace graspml::app
