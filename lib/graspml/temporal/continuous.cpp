#include "graspml/util/strings.hpp"
#include "graspml/temporal/continuous.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <cctype>
#include <map>
#include <set>
#include <sstream>

#include "graspml/data/grasp_store.hpp"
#include "graspml/features/compensation.hpp"
#include "graspml/features/extract_file.hpp"
#include "graspml/features/spec.hpp"
#include "graspml/learn/cross_validation.hpp"
#include "graspml/temporal/plot.hpp"
#include "graspml/util/atomic_file.hpp"
#include "graspml/util/config.hpp"
#include "graspml/util/error.hpp"
#include "graspml/util/parallel.hpp"
#include "graspml/version.hpp"

namespace graspml::temporal {

std::vector<TrainingRow> continuous_training_rows(const std::vector<data::GraspSequence>& seqs,
                                                  const std::vector<std::size_t>& which) {
  features::SampleSelection sel;
  sel.mode = features::SampleMode::FirstLast;
  std::vector<TrainingRow> rows;
  rows.reserve(which.size() * 2);
  for (std::size_t i : which) {
    const auto& s = seqs.at(i);
    if (s.label == data::Label::Unlabelled || s.length() == 0) continue;
    for (const auto& r : features::select_samples(s, sel)) rows.push_back({i, r.t, static_cast<int>(r.label)});
  }
  return rows;
}

SampleFeatures all_sample_features(const data::HandSpec& hand, const std::vector<data::GraspSequence>& seqs,
                                   const nlohmann::json& spec_json, int threads) {
  nlohmann::json js = spec_json;
  js["samples"] = {{"mode", "all"}, {"k", 1}};
  const features::ExtractSpec spec = features::ExtractSpec::from_json(js);
  spec.validate(hand);
  // A "pca" representation writes raw taxel columns; the Pipeline fits the PCA
  // on each training set (no leakage), as train and eval do.
  SampleFeatures F;
  features::FeatureTable t = features::extract_features(hand, seqs, spec, threads, 0);
  F.offset.resize(seqs.size());
  std::size_t off = 0;
  for (std::size_t i = 0; i < seqs.size(); ++i) {
    F.offset[i] = off;
    off += seqs[i].length();
  }
  if (off != t.rows()) throw DataError("features", "expected " + std::to_string(off) + " sample rows, extraction gave " +
                                                       std::to_string(t.rows()));
  // The layout of extract_features with samples = all: sequence-major, t ascending. Checked, not assumed.
  for (std::size_t i = 0; i < seqs.size(); ++i)
    for (std::size_t k = 0; k < seqs[i].length(); k += std::max<std::size_t>(1, seqs[i].length() - 1)) {
      const std::size_t r = F.offset[i] + k;
      if (t.sequence[r] != static_cast<std::int64_t>(i) || t.time_index[r] != static_cast<std::int32_t>(k))
        throw DataError("features", "unexpected row order from extract_features at row " + std::to_string(r));
    }
  if (spec.compensation.session_standardize) {
    // Drift (issue #14): transductive per-session standardisation, fitted on
    // all samples of each session (train and test sessions alike), labels unused.
    std::vector<std::string> ses(t.rows());
    for (std::size_t r = 0; r < t.rows(); ++r) ses[r] = seqs[static_cast<std::size_t>(t.sequence[r])].session;
    features::SessionStandardizer st;
    t.X = st.fit_transform(t.X, t.feature_names, ses);
  }
  F.X = std::move(t.X);
  F.names = t.feature_names;
  js["samples"] = {{"mode", "first_last"}, {"k", 1}};
  F.spec = features::ExtractSpec::from_json(js).to_json();
  return F;
}

std::unique_ptr<learn::Pipeline> fit_continuous(const SampleFeatures& F, const std::vector<data::GraspSequence>& seqs,
                                                const std::vector<std::size_t>& train, const ModelChoice& m) {
  const auto rows = continuous_training_rows(seqs, train);
  learn::Matrix X(static_cast<Eigen::Index>(rows.size()), F.X.cols());
  std::vector<int> y(rows.size());
  std::size_t count[2] = {0, 0};
  for (std::size_t k = 0; k < rows.size(); ++k) {
    X.row(static_cast<Eigen::Index>(k)) = F.X.row(static_cast<Eigen::Index>(F.offset[rows[k].seq] + rows[k].t));
    y[k] = rows[k].label;
    ++count[y[k]];
  }
  if (count[0] == 0 || count[1] == 0)
    throw DataError("training data", "the first/last training samples (thesis 4.3) hold only one class (" +
                                         std::to_string(count[0]) + " unstable, " + std::to_string(count[1]) +
                                         " stable): continuous training needs stable grasps");
  learn::FitOptions fo;
  fo.seed = m.seed;
  if (m.balance == "weight") {
    const double n = static_cast<double>(rows.size());
    fo.class_weight = {n / (2.0 * count[0]), n / (2.0 * count[1])};
  }
  auto p = std::make_unique<learn::Pipeline>(F.names, F.spec, m.type, m.params);
  p->fit(X, y, fo);
  return p;
}

std::vector<SequenceOutputs> apply_continuous(const learn::Classifier& clf, const SampleFeatures& F,
                                              const std::vector<data::GraspSequence>& seqs,
                                              const std::vector<std::size_t>& which, int threads) {
  std::vector<SequenceOutputs> out(which.size());
  util::parallel_for(
      which.size(),
      [&](std::size_t k) {
        const std::size_t i = which[k];
        auto& o = out[k];
        o.seq = i;
        o.id = seqs[i].id;
        o.truth = static_cast<int>(seqs[i].label);
        const std::size_t T = seqs[i].length();
        o.probability.resize(T);
        o.label.resize(T);
        for (std::size_t t = 0; t < T; ++t) {
          const float* x = F.X.row(static_cast<Eigen::Index>(F.offset[i] + t)).data();
          o.probability[t] = clf.probability(x);
          o.label[t] = clf.predict(x);
        }
      },
      threads);
  return out;
}

double Confusion::rate(int truth, int predicted) const {
  const std::size_t row = n[truth][0] + n[truth][1];
  return row ? double(n[truth][predicted]) / double(row) : 0.0;
}
double Confusion::accuracy() const {
  const std::size_t all = n[0][0] + n[0][1] + n[1][0] + n[1][1];
  return all ? double(n[0][0] + n[1][1]) / double(all) : 0.0;
}
double Confusion::balanced_accuracy() const { return 0.5 * (rate(0, 0) + rate(1, 1)); }
nlohmann::json Confusion::to_json() const {
  return {{"counts", {{"stable", {{"predicted_stable", n[1][1]}, {"predicted_unstable", n[1][0]}}},
                      {"unstable", {{"predicted_stable", n[0][1]}, {"predicted_unstable", n[0][0]}}}}},
          {"rates", {{"stable", {rate(1, 1), rate(1, 0)}}, {"unstable", {rate(0, 1), rate(0, 0)}}}},
          {"accuracy", accuracy()},
          {"balanced_accuracy", balanced_accuracy()}};
}

void MethodResult::add(int truth, const Decision& d) {
  confusion.add(truth, d.label);
  if (d.label == 1) {
    ++stable_decisions;
    fraction_sum += d.fraction();
    if (truth == 1) {
      ++tp;
      fraction_tp_sum += d.fraction();
    }
  }
}
nlohmann::json MethodResult::to_json() const {
  return {{"method", method},
          {"confusion", confusion.to_json()},
          {"stable_decisions", stable_decisions},
          {"mean_fraction_at_stable_decision", mean_fraction()},
          {"mean_fraction_at_true_stable_decision", mean_fraction_tp()}};
}

Decision decide_last(const SequenceOutputs& o) {
  Decision d;
  d.length = o.label.size();
  if (!o.label.empty() && o.label.back() >= 0.5) {
    d.label = 1;
    d.time = static_cast<std::int64_t>(d.length) - 1;  // the whole grasp was observed
  }
  return d;
}

SearchGrid SearchGrid::from_config(const nlohmann::json& s) {
  SearchGrid g;
  try {
    g.windows = s.at("window").get<std::vector<int>>();
    g.alphas = s.at("alpha").get<std::vector<double>>();
    g.thresholds = s.at("threshold").get<std::vector<double>>();
  } catch (const nlohmann::json::exception& e) {
    throw UsageError(std::string("configs/temporal.json: evaluation.search: ") + e.what());
  }
  if (g.windows.empty() || g.alphas.empty() || g.thresholds.empty())
    throw UsageError("configs/temporal.json: evaluation.search: window, alpha and threshold lists must not be empty");
  std::sort(g.windows.begin(), g.windows.end());
  std::sort(g.alphas.begin(), g.alphas.end());
  std::sort(g.thresholds.begin(), g.thresholds.end());
  return g;
}

SearchResult search_filter(const std::vector<SequenceOutputs>& outputs, const FilterParams& base, const SearchGrid& grid,
                           FilterInput input) {
  if (base.kind == FilterKind::None) throw UsageError("search_filter: the unfiltered decision has no parameters");
  SearchResult res;
  const std::size_t np = base.kind == FilterKind::Mean ? grid.windows.size() : grid.alphas.size();
  for (std::size_t a = 0; a < np; ++a) {
    FilterParams p = base;
    if (base.kind == FilterKind::Mean)
      p.window = grid.windows[a];
    else
      p.alpha = grid.alphas[a];
    p.threshold = 0;
    p.validate();
    // Filter once per parameter; every threshold is then a scan of the running maximum.
    std::vector<Confusion> conf(grid.thresholds.size());
    for (const auto& o : outputs) {
      if (o.truth != 0 && o.truth != 1) continue;
      const auto y = filter_sequence(o.input(input), p);
      double ymax = -INFINITY;
      for (double v : y) ymax = std::max(ymax, v);
      for (std::size_t k = 0; k < grid.thresholds.size(); ++k) conf[k].add(o.truth, ymax >= grid.thresholds[k] ? 1 : 0);
    }
    for (std::size_t k = 0; k < grid.thresholds.size(); ++k) {
      const double score = conf[k].balanced_accuracy();
      res.cells.push_back({base.kind == FilterKind::Mean ? double(p.window) : p.alpha, grid.thresholds[k], score});
      if (score > res.score) {
        res.score = score;
        res.best = p;
        res.best.threshold = grid.thresholds[k];
      }
    }
  }
  return res;
}

// ------------------------------------------------------------------ the command

namespace {

using util::split_list;

bool is_classifier_key(const std::string& set) {
  const auto dot = set.find('.');
  if (dot == std::string::npos) return false;
  const std::string head = set.substr(0, dot);
  for (const auto& n : learn::classifier_names())
    if (n == head) return true;
  return head == "training";
}

std::string fmt(double v, int prec = 2) {
  char b[32];
  std::snprintf(b, sizeof b, "%.*f", prec, v);
  return b;
}

void require_folder(const std::string& path, const char* what) {
  if (path.empty() || path == "-") return;
  const auto dir = std::filesystem::path(path).parent_path();
  if (!dir.empty() && !std::filesystem::is_directory(dir))
    throw IoError(path + ": cannot write " + what + ": folder '" + dir.string() + "' does not exist");
}

std::string confusion_table(const std::string& title, const Confusion& c) {
  std::ostringstream s;
  s << "| " << title << " | P. Stab. | P. Unstab. |\n|---|---|---|\n";
  s << "| Stable | " << fmt(c.rate(1, 1)) << " | " << fmt(c.rate(1, 0)) << " |\n";
  s << "| Unstable | " << fmt(c.rate(0, 1)) << " | " << fmt(c.rate(0, 0)) << " |\n";
  return s.str();
}

// Everything one evaluation (CV or validation) needs about a split.
struct Evaluated {
  std::vector<SequenceOutputs> test;          // per-sample outputs of the test sequences
  FilterParams mean, exp;                     // parameters used on them
  std::optional<SearchResult> mean_search, exp_search;
};

}  // namespace

ContinuousReport run_continuous(const ContinuousOptions& opt) {
  // Configuration first: usage errors before any data is read.
  std::vector<std::string> tsets, csets;
  for (const auto& s : opt.sets) (is_classifier_key(s) ? csets : tsets).push_back(s);
  const nlohmann::json cfg = load_temporal_config(tsets);
  nlohmann::json ccfg = learn::load_classifier_config();
  util::apply_overrides(ccfg, csets);
  const nlohmann::json& ecfg = cfg.at("evaluation");
  const nlohmann::json& fcfg = cfg.at("filters");
  const FilterInput input = parse_filter_input(fcfg.value("input", std::string("label")));
  FilterParams mean0 = FilterParams::from_config(fcfg, FilterKind::Mean);
  FilterParams exp0 = FilterParams::from_config(fcfg, FilterKind::Exponential);
  FilterParams none0 = FilterParams::from_config(fcfg, FilterKind::None);
  ModelChoice mc;
  mc.type = opt.classifier.empty() ? ecfg.value("classifier", std::string("svm")) : opt.classifier;
  learn::make_classifier(mc.type, ccfg.contains(mc.type) ? ccfg[mc.type] : nlohmann::json::object());  // validates
  mc.params = ccfg.at(mc.type);
  mc.balance = ecfg.value("balance", std::string("weight"));
  if (mc.balance != "weight" && mc.balance != "none")
    throw UsageError("evaluation.balance must be 'weight' or 'none' (got '" + mc.balance + "')");
  mc.seed = opt.seed ? *opt.seed : ecfg.value("seed", std::uint64_t{1});
  const int folds = opt.folds > 0 ? opt.folds : ecfg.value("folds", 10);
  if (folds < 2) throw UsageError("--folds must be at least 2");
  const SearchGrid grid = SearchGrid::from_config(ecfg.at("search"));
  const int inner_folds = ecfg.at("search").value("inner_folds", 5);
  if (opt.search && inner_folds < 2) throw UsageError("evaluation.search.inner_folds must be at least 2");
  const bool validation = !opt.validate.empty() || !opt.train_session.empty() || !opt.test_session.empty();
  if (opt.train_session.empty() != opt.test_session.empty())
    throw UsageError("--train-session and --test-session go together");
  if (validation && !opt.session.empty())
    throw UsageError("--where session=S selects the sessions of a cross-validation; with a test set use --train-sessions");
  if (!opt.validate.empty() && !opt.train_session.empty())
    throw UsageError("give either --validate FILE or --train-session/--test-session, not both");
  if (opt.input.empty()) throw UsageError("an input grasps.h5 is required");
  nlohmann::json spec = features::ExtractSpec::default_json();
  {
    std::string f = opt.features;
    if (f.empty()) {
      std::vector<std::string> reps = ecfg.value("features", std::vector<std::string>{"moments"});
      for (const auto& r : reps) f += (f.empty() ? "" : ",") + r;
    }
    if (f.ends_with(".json") || f.ends_with(".h5"))
      spec.merge_patch(features::load_spec(f));
    else
      spec["representations"] = split_list(f);
  }
  require_folder(opt.save_model, "the model");
  require_folder(opt.per_sample_csv, "the per-sample CSV");
  if (!opt.plots_dir.empty() && !std::filesystem::is_directory(opt.plots_dir))
    throw IoError(opt.plots_dir + ": plot folder does not exist");

  // Data: train and test sequences in one list (so one feature extraction serves both).
  data::Dataset ds = data::read_dataset(opt.input);
  std::vector<std::size_t> train_idx, test_idx;
  std::string train_name = opt.input, test_name = opt.input;
  if (!opt.validate.empty()) {
    data::Dataset other = data::read_dataset(opt.validate);
    std::string diff;
    if (!ds.hand.compatible_with(other.hand, &diff))
      throw DataError(opt.validate, "hand differs from " + opt.input + "'s: " + diff);
    for (std::size_t i = 0; i < ds.sequences.size(); ++i) train_idx.push_back(i);
    for (auto& s : other.sequences) {
      test_idx.push_back(ds.sequences.size());
      ds.sequences.push_back(std::move(s));
    }
    test_name = opt.validate;
  } else if (!opt.train_session.empty()) {
    for (std::size_t i = 0; i < ds.sequences.size(); ++i) {
      if (ds.sequences[i].session == opt.train_session) train_idx.push_back(i);
      if (ds.sequences[i].session == opt.test_session) test_idx.push_back(i);
    }
    std::set<std::string> sessions;
    for (const auto& s : ds.sequences) sessions.insert(s.session);
    std::string known;
    for (const auto& s : sessions) known += (known.empty() ? "" : ", ") + s;
    if (train_idx.empty()) throw DataError(opt.input, "no sequences in session '" + opt.train_session + "' (sessions: " + known + ")");
    if (test_idx.empty()) throw DataError(opt.input, "no sequences in session '" + opt.test_session + "' (sessions: " + known + ")");
    train_name += " session " + opt.train_session;
    test_name += " session " + opt.test_session;
  } else {
    for (std::size_t i = 0; i < ds.sequences.size(); ++i)
      if (opt.session.empty() || ds.sequences[i].session == opt.session) train_idx.push_back(i);
    if (train_idx.empty()) throw DataError(opt.input, "no sequences in session '" + opt.session + "'");
    if (!opt.session.empty()) train_name += " session " + opt.session;
  }
  auto labelled = [&](std::vector<std::size_t>& v) {
    v.erase(std::remove_if(v.begin(), v.end(), [&](std::size_t i) { return ds.sequences[i].label == data::Label::Unlabelled; }),
            v.end());
  };
  labelled(train_idx);
  labelled(test_idx);
  if (train_idx.empty()) throw DataError(train_name, "no labelled sequences");
  if (validation && test_idx.empty()) throw DataError(test_name, "no labelled sequences to test on");

  const SampleFeatures F = all_sample_features(ds.hand, ds.sequences, spec, opt.threads);

  // Per-sample outputs of `test` from a model trained on `train`, with filter
  // parameters searched on `train` alone (inner CV) when asked.
  auto evaluate = [&](const std::vector<std::size_t>& train, const std::vector<std::size_t>& test, std::uint64_t seed,
                      int threads) {
    Evaluated ev;
    ev.mean = mean0;
    ev.exp = exp0;
    ModelChoice m = mc;
    m.seed = seed;
    auto model = fit_continuous(F, ds.sequences, train, m);
    ev.test = apply_continuous(*model, F, ds.sequences, test, threads);
    if (opt.search) {
      std::vector<int> y;
      for (std::size_t i : train) y.push_back(static_cast<int>(ds.sequences[i].label));
      const auto inner = learn::stratified_folds(y, std::min<int>(inner_folds, static_cast<int>(train.size())), seed ^ 0x5EA5C4);
      std::vector<SequenceOutputs> oof;
      for (int f = 0; f < *std::max_element(inner.begin(), inner.end()) + 1; ++f) {
        std::vector<std::size_t> tr, te;
        for (std::size_t k = 0; k < train.size(); ++k) (inner[k] == f ? te : tr).push_back(train[k]);
        auto mdl = fit_continuous(F, ds.sequences, tr, m);
        auto o = apply_continuous(*mdl, F, ds.sequences, te, threads);
        for (auto& x : o) oof.push_back(std::move(x));
      }
      ev.mean_search = search_filter(oof, mean0, grid, input);
      ev.exp_search = search_filter(oof, exp0, grid, input);
      ev.mean = ev.mean_search->best;
      ev.exp = ev.exp_search->best;
    }
    return ev;
  };

  std::vector<Evaluated> parts;
  nlohmann::json folds_json = nlohmann::json::array();
  if (!validation) {
    std::vector<int> y;
    for (std::size_t i : train_idx) y.push_back(static_cast<int>(ds.sequences[i].label));
    if (folds > static_cast<int>(train_idx.size()))
      throw UsageError("--folds " + std::to_string(folds) + " is more than the " + std::to_string(train_idx.size()) +
                       " labelled sequences");
    const auto fold_of = learn::stratified_folds(y, folds, mc.seed);
    parts.resize(static_cast<std::size_t>(folds));
    const unsigned nt = util::thread_count(opt.threads);
    util::parallel_for(
        static_cast<std::size_t>(folds),
        [&](std::size_t f) {
          std::vector<std::size_t> tr, te;
          for (std::size_t k = 0; k < train_idx.size(); ++k) (fold_of[k] == static_cast<int>(f) ? te : tr).push_back(train_idx[k]);
          parts[f] = evaluate(tr, te, mc.seed + f, 1);
        },
        static_cast<int>(nt));
  } else {
    parts.push_back(evaluate(train_idx, test_idx, mc.seed, opt.threads));
  }

  // Decisions of the four methods, over all test sequences of all parts.
  MethodResult last, none, mean, expo;
  last.method = "last";
  none.method = "none";
  mean.method = "mean";
  expo.method = "exponential";
  for (std::size_t p = 0; p < parts.size(); ++p) {
    for (const auto& o : parts[p].test) {
      last.add(o.truth, decide_last(o));
      none.add(o.truth, decide(o.input(input), none0));
      mean.add(o.truth, decide(o.input(input), parts[p].mean));
      expo.add(o.truth, decide(o.input(input), parts[p].exp));
    }
    nlohmann::json fj = {{"test_sequences", parts[p].test.size()},
                         {"mean", parts[p].mean.to_json()},
                         {"exponential", parts[p].exp.to_json()}};
    if (parts[p].mean_search) fj["mean"]["search_score"] = parts[p].mean_search->score;
    if (parts[p].exp_search) fj["exponential"]["search_score"] = parts[p].exp_search->score;
    folds_json.push_back(fj);
  }

  ContinuousReport rep;
  rep.json = {{"protocol", validation ? "validation" : "cross-validation"},
              {"train", train_name},
              {"test", test_name},
              {"train_sequences", train_idx.size()},
              {"test_sequences", validation ? test_idx.size() : train_idx.size()},
              {"folds", validation ? 0 : folds},
              {"classifier", {{"type", mc.type}, {"params", mc.params}, {"balance", mc.balance}}},
              {"features", F.spec},
              {"filter_input", input == FilterInput::Label ? "label" : "probability"},
              {"search", opt.search},
              {"seed", mc.seed},
              {"methods", {last.to_json(), none.to_json(), mean.to_json(), expo.to_json()}},
              {"parts", folds_json}};
  std::ostringstream md;
  md << "# Continuous grasp stability (thesis 4.5.4)\n\n";
  md << (validation ? "Validation: trained on " + train_name + ", tested on " + test_name
                    : std::to_string(folds) + "-fold cross-validation over sequences of " + train_name)
     << "; " << mc.type << " on " << F.names.size() << " features; "
     << (validation ? test_idx.size() : train_idx.size()) << " test sequences.\n\n";
  auto params_text = [&](const char* which) {
    if (!opt.search) {
      const FilterParams& p = std::string(which) == "mean" ? mean0 : exp0;
      return std::string(" (") + (p.kind == FilterKind::Mean ? "w = " + std::to_string(p.window) : "α = " + fmt(p.alpha, 3)) +
             ", thr = " + fmt(p.threshold) + ")";
    }
    return std::string(" (parameters searched on the training folds; see parts)");
  };
  md << "Last sample only (Table 4.11)\n\n" << confusion_table("", last.confusion) << "\n";
  md << "Mean filter" << params_text("mean") << " (Table 4.12)\n\n" << confusion_table("", mean.confusion) << "\n";
  md << "Exponential filter" << params_text("exp") << " (Table 4.13)\n\n" << confusion_table("", expo.confusion) << "\n";
  md << "No filter (Table 4.14)\n\n" << confusion_table("", none.confusion) << "\n";
  md << "Fraction of the sequence observed at a stable decision (Table 4.15)\n\n";
  md << "| | Mean filt. | Exp. filt. | No filt. |\n|---|---|---|---|\n";
  md << "| Time (all stable decisions) | " << fmt(100 * mean.mean_fraction(), 1) << "% | " << fmt(100 * expo.mean_fraction(), 1)
     << "% | " << fmt(100 * none.mean_fraction(), 1) << "% |\n";
  md << "| Time (true stable grasps) | " << fmt(100 * mean.mean_fraction_tp(), 1) << "% | "
     << fmt(100 * expo.mean_fraction_tp(), 1) << "% | " << fmt(100 * none.mean_fraction_tp(), 1) << "% |\n";
  if (opt.search) {
    md << "\nFilter parameters chosen on the training folds (balanced accuracy there)\n\n";
    md << "| part | w | thr | score | α | thr | score |\n|---|---|---|---|---|---|---|\n";
    for (std::size_t p = 0; p < parts.size(); ++p)
      md << "| " << p << " | " << parts[p].mean.window << " | " << fmt(parts[p].mean.threshold) << " | "
         << fmt(parts[p].mean_search->score, 3) << " | " << fmt(parts[p].exp.alpha, 3) << " | "
         << fmt(parts[p].exp.threshold) << " | " << fmt(parts[p].exp_search->score, 3) << " |\n";
  }
  rep.markdown = md.str();

  // Optional outputs, each written atomically.
  if (!opt.per_sample_csv.empty()) {
    std::ostringstream c;
    c << "sequence_id,truth,t,probability,label,mean,exponential\n";
    for (const auto& part : parts)
      for (const auto& o : part.test) {
        const auto ym = filter_sequence(o.input(input), part.mean);
        const auto ye = filter_sequence(o.input(input), part.exp);
        char b[160];
        for (std::size_t t = 0; t < o.label.size(); ++t) {
          std::snprintf(b, sizeof b, ",%d,%zu,%.9g,%d,%.9g,%.9g\n", o.truth, t, o.probability[t], int(o.label[t]), ym[t], ye[t]);
          c << o.id << b;
        }
      }
    util::write_text_atomic(opt.per_sample_csv, c.str());
  }
  if (!opt.plots_dir.empty()) {
    std::vector<std::pair<const SequenceOutputs*, const Evaluated*>> pick;
    auto find = [&](auto pred) -> std::pair<const SequenceOutputs*, const Evaluated*> {
      for (const auto& part : parts)
        for (const auto& o : part.test)
          if (pred(o)) return {&o, &part};
      return {nullptr, nullptr};
    };
    if (opt.plot_ids.empty()) {
      for (int truth : {1, 0}) {
        auto f = find([&](const SequenceOutputs& o) { return o.truth == truth; });
        if (f.first) pick.push_back(f);
      }
    } else {
      for (const auto& id : opt.plot_ids) {
        auto f = find([&](const SequenceOutputs& o) { return o.id == id; });
        if (!f.first) throw DataError(test_name, "no test sequence with id '" + id + "' to plot");
        pick.push_back(f);
      }
    }
    nlohmann::json plots = nlohmann::json::array();
    for (const auto& [o, part] : pick) {
      std::string safe = o->id;
      for (auto& ch : safe)
        if (!std::isalnum(static_cast<unsigned char>(ch)) && ch != '-' && ch != '_') ch = '_';
      const std::string path = (std::filesystem::path(opt.plots_dir) / ("continuous_" + safe + ".png")).string();
      util::write_text_atomic(path, render_continuous_png(*o, part->mean, part->exp, input));
      plots.push_back(path);
    }
    rep.json["plots"] = plots;
  }
  if (!opt.save_model.empty()) {
    learn::ModelBundle b;
    b.hand = ds.hand;
    b.extraction = F.spec;
    b.feature_names = F.names;
    b.model = fit_continuous(F, ds.sequences, train_idx, mc);
    b.training = {{"classifier", mc.type},
                  {"params", mc.params},
                  {"balance", mc.balance},
                  {"protocol", "continuous (thesis 4.3): first sample unstable + last sample by outcome"},
                  {"filters", {{"input", input == FilterInput::Label ? "label" : "probability"},
                               {"mean", (parts.size() == 1 ? parts[0].mean : mean0).to_json()},
                               {"exponential", (parts.size() == 1 ? parts[0].exp : exp0).to_json()}}}};
    const auto rows = continuous_training_rows(ds.sequences, train_idx);
    b.provenance = {{"training_data", train_name},
                    {"sequences", train_idx.size()},
                    {"samples_used", rows.size()},
                    {"seed", mc.seed},
                    {"tool_version", kToolVersion},
                    {"created", data::iso8601_now()}};
    learn::save_model_bundle(b, opt.save_model);
    rep.json["model"] = opt.save_model;
  }
  return rep;
}

}  // namespace graspml::temporal
