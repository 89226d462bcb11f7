// grasp-ml train: features.h5 (or grasps.h5 + --features) -> model bundle (.gmb)
// with one of the classifiers of thesis 4.2 (Table 4.2 defaults).
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>

#include "commands/commands.hpp"
#include "graspml/learn/cross_validation.hpp"
#include "graspml/learn/training.hpp"
#include "graspml/util/error.hpp"

namespace graspml::app {
namespace {

struct TrainCliOptions {
  learn::TrainOptions t;
  std::uint64_t seed = 0;
  bool seed_given = false;
  bool json = false;
  bool quiet = false;
};

void run_train(TrainCliOptions& o) {
  if (o.seed_given) o.t.seed = o.seed;
  if (!o.t.output.empty() && o.t.output != "-") {
    const auto dir = std::filesystem::path(o.t.output).parent_path();
    if (!dir.empty() && !std::filesystem::is_directory(dir))
      throw IoError(o.t.output + ": cannot write the model: folder '" + dir.string() + "' does not exist");
  }
  const learn::TrainReport r = learn::run_training(o.t);
  if (o.json) {
    nlohmann::json j = r.summary;
    j["output"] = r.wrote_model ? nlohmann::json(o.t.output) : nlohmann::json(nullptr);
    std::cout << j.dump(2) << "\n";
    return;
  }
  if (r.best) {
    // As libsvm's grid.py: one line per cell, then "C gamma rate" of the best.
    for (const auto& c : r.grid) std::printf("log2c=%g log2g=%g rate=%g\n", c.log2c, c.log2g, c.accuracy);
    std::printf("%g %g %g\n", std::exp2(r.best->log2c), std::exp2(r.best->log2g), r.best->accuracy);
  }
  if (r.cv_accuracy) std::printf("%s\n", learn::format_cv_accuracy(*r.cv_accuracy).c_str());
  std::fflush(stdout);
  if (!o.quiet && r.wrote_model)
    std::cerr << "train: " << o.t.classifier << " -> " << o.t.output << " (balance " << r.summary["balance"].get<std::string>()
              << ")\n";
}

}  // namespace

void register_train(CLI::App& parent) {
  auto o = std::make_shared<TrainCliOptions>();
  auto* c = parent.add_subcommand("train", "Train a grasp-stability classifier (thesis 4.2) into a model bundle");
  c->footer(
      "Examples:\n"
      "  grasp-ml train features.h5 -c svm -o model.gmb\n"
      "  grasp-ml train grasps.h5 --features moments -c adaboost -o model.gmb\n"
      "  grasp-ml train features.h5 -c svm --set svm.C=1 --set svm.gamma=0.1 -o model.gmb\n"
      "  grasp-ml train features.h5 -c svm --grid -o model.gmb      (C, gamma by grid.py-style search)\n"
      "  grasp-ml train features.h5 -c knn -v 10                    (prints Cross Validation Accuracy = x%)\n"
      "Classifiers: svm, adaboost, knn, gmm; defaults (Table 4.2) in configs/classifiers.json,\n"
      "docs/classifiers.md describes every parameter.");
  c->add_option("input", o->t.input, "features.h5, or grasps.h5 with --features")->required();
  c->add_option("-o,--output", o->t.output, "model bundle to write (.gmb)");
  c->add_option("-c,--classifier", o->t.classifier, "svm, adaboost, knn or gmm")->capture_default_str();
  c->add_option("-f,--features", o->t.features,
                "for grasps.h5 input: comma-separated representations (e.g. moments) or a spec .json / features.h5");
  c->add_option("--set", o->t.sets, "override configs/classifiers.json, e.g. svm.C=1, training.balance=none");
  c->add_option("--balance", o->t.balance, "subsample (default, seeded), weight or none")
      ->check(CLI::IsMember({"subsample", "weight", "none"}));
  c->add_flag("--grid", o->t.grid, "search svm C and gamma on a log2 grid with inner cross-validation (grid.py)");
  c->add_option("-v,--cross-validation", o->t.cv_folds, "K-fold cross-validation accuracy, as svm-train -v K")
      ->check(CLI::Range(2, 1000000));
  c->add_option("--seed", o->seed, "seed of balancing, folds and training (default: training.seed of the config)")
      ->each([o](const std::string&) { o->seed_given = true; });
  c->add_option("--threads", o->t.threads, "worker threads (0 = all cores)")->check(CLI::NonNegativeNumber);
  c->add_flag("--json", o->json, "print a JSON summary on stdout");
  c->add_flag("-q,--quiet", o->quiet, "no summary on stderr");
  c->callback([o] { run_train(*o); });
}

}  // namespace graspml::app
