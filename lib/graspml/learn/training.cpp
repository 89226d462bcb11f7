#include "graspml/learn/training.hpp"

#include <algorithm>
#include <cmath>
#include <map>

#include "graspml/data/dataset.hpp"
#include "graspml/data/grasp_store.hpp"
#include "graspml/features/compensation.hpp"
#include "graspml/features/extract_file.hpp"
#include "graspml/features/spec.hpp"
#include "graspml/learn/blob.hpp"
#include "graspml/learn/cross_validation.hpp"
#include "graspml/util/config.hpp"
#include "graspml/util/error.hpp"
#include "graspml/util/rng.hpp"
#include "graspml/version.hpp"

namespace graspml::learn {

namespace {

// Rethrow a DataError from training with the input file as its location.
template <class F>
auto with_input(const std::string& input, F&& f) -> decltype(f()) {
  try {
    return f();
  } catch (const FormatError&) {
    throw;
  } catch (const DataError& e) {
    if (e.where() == "training data" || e.where().empty()) throw DataError(input, e.detail());
    throw;
  }
}

bool looks_like_spec_file(const std::string& s) {
  return s.find('/') != std::string::npos || s.ends_with(".json") || s.ends_with(".h5");
}

features::FeatureTable load_training_table(const TrainOptions& opt) {
  if (!opt.features.empty()) {
    // grasps.h5 + a spec: representations "moments,histogram" or a spec file.
    nlohmann::json spec;
    if (looks_like_spec_file(opt.features)) {
      spec = features::load_spec(opt.features);
    } else {
      spec = features::ExtractSpec::default_json();
      nlohmann::json reps = nlohmann::json::array();
      std::string s = opt.features;
      std::size_t p = 0;
      while (p <= s.size()) {
        const auto q = std::min(s.find(',', p), s.size());
        if (q > p) reps.push_back(s.substr(p, q - p));
        p = q + 1;
      }
      spec["representations"] = reps;
    }
    features::ExtractFileOptions eo;
    eo.threads = opt.threads;
    return features::extract_file(opt.input, features::ExtractSpec::from_json(spec), eo);
  }
  try {
    return features::read_feature_table(opt.input);
  } catch (const FormatError& e) {
    // A grasps.h5 needs to be told which features to extract.
    bool is_grasps = false;
    try {
      data::GraspFileReader r(opt.input);
      is_grasps = true;
    } catch (const Error&) {
    }
    if (is_grasps)
      throw UsageError(opt.input + " is a grasps.h5 (raw sequences): say which features to train on with "
                       "--features moments (or a spec .json / features.h5)");
    throw;
  }
}

std::string label_word(int c) { return c ? "stable" : "unstable"; }

// The compensation section of a spec (defaults when there is none).
features::Compensation compensation_of(const nlohmann::json& spec) {
  if (!spec.is_object() || !spec.contains("compensation")) return {};
  return features::Compensation::from_json(spec["compensation"]);
}

// The session of each row ("" when the table has no session column).
std::vector<std::string> session_column(const features::FeatureTable& t) {
  auto it = t.groups.find("session");
  if (it != t.groups.end() && it->second.size() == t.rows()) return it->second;
  return std::vector<std::string>(t.rows());
}

}  // namespace

TrainReport run_training(const TrainOptions& opt) {
  // Configuration first: bad options are usage errors before any data is read.
  nlohmann::json cfg = load_classifier_config();
  util::apply_overrides(cfg, opt.sets);
  const auto& names = classifier_names();
  if (std::find(names.begin(), names.end(), opt.classifier) == names.end()) make_classifier(opt.classifier);  // throws
  const nlohmann::json& tcfg = cfg.at("training");
  const std::string balance = opt.balance.empty() ? tcfg.value("balance", std::string("subsample")) : opt.balance;
  if (balance != "subsample" && balance != "weight" && balance != "none")
    throw UsageError("--balance " + balance + ": expected subsample, weight or none");
  const std::uint64_t seed = opt.seed ? *opt.seed : tcfg.value("seed", std::uint64_t{1});
  if (opt.grid && opt.classifier != "svm") throw UsageError("--grid searches C and gamma of the SVM; use -c svm");
  if (opt.output.empty() && opt.cv_folds <= 0) throw UsageError("-o/--output is required (or -v K for cross-validation only)");
  if (opt.cv_folds == 1) throw UsageError("-v needs at least 2 folds");
  // Validate the classifier parameters now (UsageError, exit 2).
  nlohmann::json params = cfg.at(opt.classifier);
  make_classifier(opt.classifier, params);

  features::FeatureTable t = load_training_table(opt);
  const std::string& in = opt.input;
  if (t.rows() == 0 || t.cols() == 0)
    throw DataError(in, "no samples to train on (" + std::to_string(t.rows()) + " rows x " + std::to_string(t.cols()) +
                            " features)");
  for (Eigen::Index r = 0; r < t.X.rows(); ++r)
    for (Eigen::Index c = 0; c < t.X.cols(); ++c)
      if (!std::isfinite(t.X(r, c)))
        throw DataError(in + ":/X", "non-finite value (NaN or Inf) at row " + std::to_string(r) + ", column " +
                                        std::to_string(c) + " (" + t.feature_names[c] + ")");

  // Per-session re-standardisation (drift, issue #14): transductive, fitted on
  // every row of each training session (labels unused) before anything else.
  std::optional<features::SessionStandardizer> session_std;
  if (compensation_of(t.spec).session_standardize) {
    session_std.emplace();
    t.X = session_std->fit_transform(t.X, t.feature_names, session_column(t));
  }

  // Labelled rows, then balancing (thesis: balanced training data, seeded subsample).
  std::vector<std::size_t> rows[2];
  std::size_t unlabelled = 0;
  for (std::size_t i = 0; i < t.rows(); ++i) {
    if (t.label[i] == 0 || t.label[i] == 1)
      rows[t.label[i]].push_back(i);
    else
      ++unlabelled;
  }
  if (rows[0].empty() && rows[1].empty())
    throw DataError(in + ":/label", "no labelled samples (all " + std::to_string(t.rows()) + " are unlabelled)");
  if (rows[0].empty() || rows[1].empty())
    throw DataError(in + ":/label", "only one class present (" + std::to_string(rows[0].size() + rows[1].size()) + " " +
                                        label_word(rows[1].empty() ? 0 : 1) +
                                        " samples); training needs stable and unstable samples");
  const std::size_t counts_before[2] = {rows[0].size(), rows[1].size()};
  FitOptions fo;
  fo.seed = seed;
  if (balance == "subsample") {
    const int big = rows[0].size() > rows[1].size() ? 0 : 1;
    util::Rng rng = util::Rng::stream(seed, 0xBA1A);
    rng.shuffle(rows[big]);
    rows[big].resize(rows[1 - big].size());
    std::sort(rows[big].begin(), rows[big].end());
  } else if (balance == "weight") {
    const double n = static_cast<double>(rows[0].size() + rows[1].size());
    fo.class_weight = {n / (2.0 * rows[0].size()), n / (2.0 * rows[1].size())};
  }
  std::vector<std::size_t> use;
  use.insert(use.end(), rows[0].begin(), rows[0].end());
  use.insert(use.end(), rows[1].begin(), rows[1].end());
  std::sort(use.begin(), use.end());
  Matrix X(static_cast<Eigen::Index>(use.size()), t.X.cols());
  std::vector<int> y(use.size());
  for (std::size_t i = 0; i < use.size(); ++i) {
    X.row(i) = t.X.row(use[i]);
    y[i] = t.label[use[i]];
  }

  // Content hash of exactly the training data (columns, values, labels).
  Fnv1a64 h;
  for (const auto& n : t.feature_names) h.add(n.data(), n.size() + 1);
  h.add(X.data(), sizeof(float) * X.size());
  for (int v : y) h.add(&v, sizeof v);

  auto make = [&](const nlohmann::json& p) {
    return std::unique_ptr<Classifier>(new Pipeline(t.feature_names, t.spec, opt.classifier, p));
  };
  TrainReport rep;
  nlohmann::json summary = {{"classifier", opt.classifier},
                            {"balance", balance},
                            {"class_weight", {fo.class_weight[0], fo.class_weight[1]}},
                            {"seed", seed}};
  with_input(in, [&] {
    if (opt.grid) {
      GridCell best{};
      rep.grid = svm_grid_search(params, X, y, fo, &best, opt.threads, make);
      rep.best = best;
      params["C"] = std::exp2(best.log2c);
      params["gamma"] = std::exp2(best.log2g);
      nlohmann::json cells = nlohmann::json::array();
      for (const auto& c : rep.grid) cells.push_back({c.log2c, c.log2g, c.accuracy});
      summary["grid"] = {{"folds", params["grid"]["folds"]}, {"cells", cells},
                         {"best", {{"log2c", best.log2c}, {"log2g", best.log2g}, {"accuracy", best.accuracy}}}};
    }
    if (opt.cv_folds > 0) {
      const auto folds = stratified_folds(y, opt.cv_folds, seed);
      rep.cv_accuracy = cross_validation_accuracy([&] { return make(params); }, X, y, folds, fo, opt.threads);
      summary["cross_validation"] = {{"folds", opt.cv_folds}, {"accuracy", *rep.cv_accuracy}};
    }
    return 0;
  });
  summary["params"] = params;
  rep.summary = summary;
  if (opt.output.empty()) return rep;

  ModelBundle b;
  b.hand = t.hand;
  b.extraction = t.spec;
  b.feature_names = t.feature_names;
  auto pipe = std::make_unique<Pipeline>(t.feature_names, t.spec, opt.classifier, params);
  with_input(in, [&] {
    pipe->fit(X, y, fo);
    return 0;
  });
  b.model = std::move(pipe);
  b.training = summary;
  if (session_std)
    b.training["compensation"] = {{"session_standardizer", session_std->to_json()},
                                  {"note", "transductive: predict refits it on each session of its input"}};
  std::size_t used[2] = {0, 0};
  for (int v : y) ++used[v];
  b.provenance = {{"training_data", opt.input},
                  {"training_data_hash", "fnv1a64:" + h.hex()},
                  {"samples_in_file", t.rows()},
                  {"unlabelled_skipped", unlabelled},
                  {"label_counts", {{"unstable", counts_before[0]}, {"stable", counts_before[1]}}},
                  {"samples_used", use.size()},
                  {"label_counts_used", {{"unstable", used[0]}, {"stable", used[1]}}},
                  {"sequences", [&] {
                     std::vector<std::int64_t> s(t.sequence);
                     std::sort(s.begin(), s.end());
                     return static_cast<std::size_t>(std::unique(s.begin(), s.end()) - s.begin());
                   }()},
                  {"seed", seed},
                  {"tool_version", kToolVersion},
                  {"created", data::iso8601_now()}};
  save_model_bundle(b, opt.output);
  rep.wrote_model = true;
  return rep;
}

features::FeatureTable load_table_for_model(const ModelBundle& b, const std::string& path, int threads) {
  try {
    features::FeatureTable t = features::read_feature_table(path);
    b.check_hand(t.hand, path);
    b.check_columns(t.feature_names, path);
    // Same names but other frame compensation would give silently wrong inputs.
    const auto want = compensation_of(b.extraction);
    const auto have = compensation_of(t.spec);
    if (want.frames() != have.frames() || want.baseline != have.baseline || want.normalise != have.normalise)
      throw DataError(path, "extracted with compensation '" + have.name() + "' but the model expects '" + want.name() +
                                "' (extract with the model's spec, or give the grasps.h5)");
    return t;
  } catch (const FormatError& fe) {
    std::optional<data::GraspFileReader> r;
    try {
      r.emplace(path);
    } catch (const Error&) {
      throw fe;  // neither features.h5 nor grasps.h5: report the features.h5 error
    }
    b.check_hand(r->hand(), path);
    r.reset();
    features::ExtractFileOptions eo;
    eo.threads = threads;
    features::FeatureTable t = features::extract_file(path, features::ExtractSpec::from_json(b.extraction), eo);
    b.check_columns(t.feature_names, path);
    return t;
  }
}

std::vector<PredictionRow> run_prediction(const PredictOptions& opt, nlohmann::json* summary) {
  const ModelBundle b = load_model_bundle(opt.model);
  features::FeatureTable t = load_table_for_model(b, opt.input, opt.threads);
  // Transductive per-session standardisation: refitted on each session of the input.
  const bool transductive = compensation_of(b.extraction).session_standardize;
  std::vector<std::string> fitted_sessions;
  if (transductive) {
    features::SessionStandardizer st;
    t.X = st.fit_transform(t.X, t.feature_names, session_column(t));
    fitted_sessions = st.sessions();
  }
  // Choose the rows: each sequence's final sample x_T, or all.
  std::vector<std::size_t> pick;
  if (opt.all_samples) {
    for (std::size_t i = 0; i < t.rows(); ++i) pick.push_back(i);
  } else {
    std::map<std::int64_t, std::size_t> last;
    for (std::size_t i = 0; i < t.rows(); ++i) {
      auto [it, fresh] = last.emplace(t.sequence[i], i);
      if (!fresh && t.time_index[i] >= t.time_index[it->second]) it->second = i;
    }
    for (const auto& [s, i] : last) pick.push_back(i);
  }
  std::vector<PredictionRow> out(pick.size());
  std::size_t labelled = 0, correct = 0;
  for (std::size_t k = 0; k < pick.size(); ++k) {
    const std::size_t i = pick[k];
    const float* x = t.X.row(static_cast<Eigen::Index>(i)).data();
    PredictionRow& r = out[k];
    r.sequence_id = i < t.sequence_id.size() ? t.sequence_id[i] : std::to_string(t.sequence[i]);
    r.sequence = t.sequence[i];
    r.time_index = t.time_index[i];
    r.probability = b.model->probability(x);
    r.label = b.model->predict(x);
    r.true_label = t.label[i];
    if (r.true_label == 0 || r.true_label == 1) {
      ++labelled;
      correct += r.label == r.true_label;
    }
  }
  if (summary) {
    *summary = {{"model", opt.model},
                {"input", opt.input},
                {"classifier", b.model->type()},
                {"rows", out.size()},
                {"per", opt.all_samples ? "sample" : "sequence"},
                {"labelled", labelled}};
    if (labelled) (*summary)["accuracy"] = static_cast<double>(correct) / static_cast<double>(labelled);
    if (transductive)
      (*summary)["transductive"] = {{"compensation", "session_standardize"}, {"fitted_on_sessions", fitted_sessions},
                                    {"note", "per-session standardisation fitted on the input's own unlabelled rows"}};
  }
  return out;
}

}  // namespace graspml::learn
