#pragma once
// `grasp-ml eval --continuous`: the continuous-stability protocol of thesis
// 4.3 / 4.5.4 (Tables 4.11-4.16, Figs 4.6-4.7). The options are parsed by the
// eval verb (eval.cpp); the run lives in eval_continuous.cpp, which is only
// compiled with the temporal module.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace graspml::app {

struct ContinuousEvalArgs {
  std::vector<std::string> data;   ///< exactly one grasps.h5 (training, and test data under CV)
  std::vector<std::string> test;   ///< --test: at most one grasps.h5 to test on (Table 4.16)
  std::string train_sessions, test_sessions;  ///< cross-session validation within the input
  std::vector<std::string> where;  ///< only "session=S": cross-validation within one session
  std::string classifiers, features;
  std::vector<std::string> sets;
  int folds = 0;
  std::optional<std::uint64_t> seed;
  int threads = 0;
  bool search = false, json = false, quiet = false;
  std::string output;              ///< folder: continuous.json, continuous.md
  std::string plots_dir, plot_sequences, per_sample, save_model;
};

void run_eval_continuous(const ContinuousEvalArgs& a);

}  // namespace graspml::app
