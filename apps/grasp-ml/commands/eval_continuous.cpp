// grasp-ml continuous: the continuous-stability evaluation of thesis 4.5.4
// (Tables 4.11-4.16, Figs 4.6-4.7). Meant to become `grasp-ml eval --continuous`
// once the eval verb exists; the logic is temporal::run_continuous.
#include <cstdint>
#include <iostream>
#include <memory>

#include "commands/commands.hpp"
#include "graspml/temporal/continuous.hpp"
#include "graspml/util/atomic_file.hpp"
#include "graspml/util/error.hpp"

namespace graspml::app {
namespace {

struct ContinuousCmdOptions {
  temporal::ContinuousOptions c;
  std::string output;
  std::string plot_ids;
  std::uint64_t seed = 0;
  bool json = false;
};

void run_continuous_cmd(ContinuousCmdOptions o, bool seed_given) {
  if (seed_given) o.c.seed = o.seed;
  std::string item;
  for (std::size_t i = 0; i <= o.plot_ids.size(); ++i) {
    if (i == o.plot_ids.size() || o.plot_ids[i] == ',') {
      if (!item.empty()) o.c.plot_ids.push_back(item);
      item.clear();
    } else {
      item += o.plot_ids[i];
    }
  }
  if (!o.plot_ids.empty() && o.c.plots_dir.empty()) throw UsageError("--plot-sequences needs --plots DIR");
  const temporal::ContinuousReport rep = temporal::run_continuous(o.c);
  if (!o.output.empty()) util::write_text_atomic(o.output, rep.json.dump(2) + "\n");
  if (o.json)
    std::cout << rep.json.dump(2) << "\n";
  else
    std::cout << rep.markdown;
}

}  // namespace

void register_continuous(CLI::App& parent) {
  auto o = std::make_shared<ContinuousCmdOptions>();
  auto* c = parent.add_subcommand("continuous",
                                  "Continuous grasp stability: per-sample classification, filters, early decisions (thesis 4.5.4)");
  c->footer(
      "Examples:\n"
      "  grasp-ml continuous grasps.h5                                   (10-fold CV, Tables 4.11-4.15)\n"
      "  grasp-ml continuous grasps.h5 --search --json -o results.json   ((w, thr), (alpha, thr) on training folds)\n"
      "  grasp-ml continuous d1.h5 --validate d2.h5                      (train on D1, test on D2: Table 4.16)\n"
      "  grasp-ml continuous grasps.h5 --train-session s1 --test-session s2\n"
      "  grasp-ml continuous grasps.h5 --plots plots/ --plot-sequences g3,g7   (Figs 4.6-4.7)\n"
      "  grasp-ml continuous grasps.h5 --save-model model.gmb             (then: grasp-ml stream --model model.gmb)\n"
      "Training per thesis 4.3: first sample of each grasp labelled unstable, last sample by outcome.\n"
      "Defaults: configs/temporal.json; classifier parameters: configs/classifiers.json (--set svm.C=1).");
  c->add_option("input", o->c.input, "grasps.h5 (training data; test data too under cross-validation)")->required();
  c->add_option("--validate", o->c.validate, "grasps.h5 to test on after training on all of the input");
  c->add_option("--train-session", o->c.train_session, "cross-session validation: train on this session of the input");
  c->add_option("--test-session", o->c.test_session, "... and test on this one");
  c->add_option("-c,--classifier", o->c.classifier, "svm, adaboost, knn or gmm (default: evaluation.classifier)");
  c->add_option("-f,--features", o->c.features, "representations, e.g. moments,rowcol, or a spec .json");
  c->add_option("-k,--folds", o->c.folds, "cross-validation folds over sequences (default: evaluation.folds)");
  auto* seed = c->add_option("--seed", o->seed, "seed of the folds and of the classifier");
  c->add_flag("--search", o->c.search, "search (w, thr) and (alpha, thr) on the training folds only");
  c->add_option("--set", o->c.sets, "override configs/temporal.json or configs/classifiers.json (svm.C=1)");
  c->add_option("--threads", o->c.threads, "worker threads (0 = all cores)")->check(CLI::NonNegativeNumber);
  c->add_option("--plots", o->c.plots_dir, "write Figs 4.6-4.7 style PNGs into this folder");
  c->add_option("--plot-sequences", o->plot_ids, "comma-separated sequence ids to plot (default: one stable, one unstable)");
  c->add_option("--per-sample", o->c.per_sample_csv, "CSV of every test sample's output and filter values");
  c->add_option("--save-model", o->c.save_model, "also train on all training data and write a .gmb for grasp-ml stream");
  c->add_option("-o,--output", o->output, "write the JSON results to this file");
  c->add_flag("--json", o->json, "print JSON instead of Markdown tables");
  c->callback([o, seed] { run_continuous_cmd(*o, seed->count() > 0); });
}

}  // namespace graspml::app
