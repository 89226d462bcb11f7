// grasp-ml eval --continuous: option checks and printing; the protocol is
// temporal::run_continuous (thesis 4.3, 4.5.4).
#include "commands/eval_continuous.hpp"

#include <filesystem>
#include <iostream>

#include "graspml/temporal/continuous.hpp"
#include "graspml/util/atomic_file.hpp"
#include "graspml/util/error.hpp"
#include "graspml/util/strings.hpp"

namespace graspml::app {

void run_eval_continuous(const ContinuousEvalArgs& a) {
  temporal::ContinuousOptions c;
  if (a.data.size() != 1)
    throw UsageError("eval --continuous takes exactly one grasps.h5 to train on (got " + std::to_string(a.data.size()) +
                     "); test files go in --test");
  c.input = a.data.front();
  if (a.test.size() > 1) throw UsageError("eval --continuous takes at most one --test file");
  if (!a.test.empty()) c.validate = a.test.front();
  const auto train_s = util::split_list(a.train_sessions), test_s = util::split_list(a.test_sessions);
  if (train_s.size() > 1 || test_s.size() > 1)
    throw UsageError("eval --continuous: --train-sessions and --test-sessions take one session each");
  for (const auto& w : a.where) {
    if (w.rfind("session=", 0) != 0 || w.size() == 8 || !c.session.empty())
      throw UsageError("eval --continuous: --where takes one session=NAME (got '" + w + "')");
    c.session = w.substr(8);
  }
  if (!train_s.empty()) c.train_session = train_s.front();
  if (!test_s.empty()) c.test_session = test_s.front();
  const auto clfs = util::split_list(a.classifiers);
  if (clfs.size() > 1 || a.classifiers == "all")
    throw UsageError("eval --continuous evaluates one classifier at a time (-c svm); got '" + a.classifiers + "'");
  if (!clfs.empty()) c.classifier = clfs.front();
  c.features = a.features;
  c.sets = a.sets;
  c.folds = a.folds;
  c.seed = a.seed;
  c.threads = a.threads;
  c.search = a.search;
  c.per_sample_csv = a.per_sample;
  c.save_model = a.save_model;
  c.plot_ids = util::split_list(a.plot_sequences);
  c.plots_dir = a.plots_dir;
  if (c.plots_dir.empty() && !a.output.empty() && !c.plot_ids.empty())
    c.plots_dir = (std::filesystem::path(a.output) / "plots").string();
  if (!c.plot_ids.empty() && c.plots_dir.empty()) throw UsageError("--plot-sequences needs --plots DIR or -o DIR");

  // The output folder is created before the run so that a wrong path fails
  // before any work; the files in it are each written atomically at the end.
  if (!a.output.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(a.output, ec);
    if (ec || !std::filesystem::is_directory(a.output))
      throw IoError(a.output + ": cannot create the output folder (" + ec.message() + ")");
    if (c.plots_dir == (std::filesystem::path(a.output) / "plots").string())
      std::filesystem::create_directories(c.plots_dir, ec);
  }
  const temporal::ContinuousReport rep = temporal::run_continuous(c);
  if (!a.output.empty()) {
    const std::filesystem::path out(a.output);
    util::write_text_atomic((out / "continuous.json").string(), rep.json.dump(2) + "\n");
    util::write_text_atomic((out / "continuous.md").string(), rep.markdown);
  }
  if (a.json)
    std::cout << rep.json.dump(2) << "\n";
  else if (!a.quiet)
    std::cout << rep.markdown;
}

}  // namespace graspml::app
