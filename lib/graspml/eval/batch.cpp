#include "graspml/eval/batch.hpp"

#include <algorithm>
#include <functional>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <mutex>
#include <opencv2/core/utility.hpp>
#include <set>
#include <unistd.h>

#include "graspml/data/grasp_store.hpp"
#include "graspml/eval/report.hpp"
#include "graspml/eval/splits.hpp"
#include "graspml/eval/stats.hpp"
#include "graspml/features/compensation.hpp"
#include "graspml/features/extract_file.hpp"
#include "graspml/features/spec.hpp"
#include "graspml/learn/blob.hpp"
#include "graspml/learn/classifier.hpp"
#include "graspml/learn/model_bundle.hpp"
#include "graspml/util/atomic_file.hpp"
#include "graspml/util/config.hpp"
#include "graspml/util/error.hpp"
#include "graspml/util/strings.hpp"
#include "graspml/util/parallel.hpp"
#include "graspml/util/progress.hpp"
#include "graspml/util/rng.hpp"
#include "graspml/version.hpp"

namespace graspml::eval {

using nlohmann::json;
namespace fs = std::filesystem;

namespace {

// ---------------------------------------------------------------- seeds

// Independent, documented seed streams: each random choice of the protocol has
// its own tag, so changing e.g. the fold count does not change the balancing.
enum : std::uint64_t { kTagBalance = 1, kTagFolds = 2, kTagFit = 3, kTagSample = 4, kTagGroup = 5 };
std::uint64_t derive_seed(std::uint64_t seed, std::uint64_t tag, std::uint64_t extra = 0) {
  std::uint64_t x = seed;
  std::uint64_t a = util::splitmix64(x) ^ (tag * 0x9E3779B97F4A7C15ull);
  std::uint64_t b = util::splitmix64(a) ^ (extra * 0xD1B54A32D192ED03ull);
  return util::splitmix64(b);
}
std::uint64_t string_hash(const std::string& s) {
  learn::Fnv1a64 h;
  h.add(s.data(), s.size());
  return h.h;
}

using util::split_list;

// ---------------------------------------------------------------- config

json build_config(const EvalOptions& opt) {
  json cfg = util::load_json_file(util::config_path("eval.json"));
  cfg.erase("_comment");
  json clf = learn::load_classifier_config();
  clf.erase("_comment");
  cfg["classifier_params"] = clf;
  json fs_ = features::ExtractSpec::default_json();
  fs_.erase("_comment");
  fs_.merge_patch(cfg.value("feature_spec", json::object()));
  cfg["feature_spec"] = fs_;
  // --set: classifier sections as train's (svm.C=1), features.* for the
  // extraction spec, everything else for configs/eval.json keys.
  std::vector<std::string> to_eval, to_clf, to_feat;
  for (const auto& s : opt.sets) {
    const std::string head = s.substr(0, s.find_first_of(".="));
    if (clf.contains(head))
      to_clf.push_back(s);
    else if (head == "features")
      to_feat.push_back(s.substr(9));
    else
      to_eval.push_back(s);
  }
  util::apply_overrides(cfg["classifier_params"], to_clf);
  util::apply_overrides(cfg["feature_spec"], to_feat);
  util::apply_overrides(cfg, to_eval);
  // Command-line options override the file.
  if (!opt.protocol.empty()) cfg["protocol"] = opt.protocol;
  EvalOptions o2 = opt;  // the cross-session shorthands expand into protocol options
  if (!opt.train_sessions.empty() || !opt.test_sessions.empty() || opt.leave_one_session_out) {
    if (!opt.train_sessions.empty() && opt.leave_one_session_out)
      throw UsageError("give either --train-sessions/--test-sessions or --leave-one-session-out, not both");
    if (opt.train_sessions.empty() && !opt.test_sessions.empty())
      throw UsageError("--test-sessions needs --train-sessions (the sessions to train on)");
    const std::string want = opt.leave_one_session_out ? "loo" : "train-test";
    if (!opt.protocol.empty() && opt.protocol != want)
      throw UsageError("--protocol " + opt.protocol + " conflicts with the cross-session option (protocol " + want + ")");
    if (!opt.group.empty() && opt.group != "session")
      throw UsageError("--group " + opt.group + " conflicts with the cross-session option (group session)");
    if (!opt.test_data.empty()) throw UsageError("--test FILES cannot be combined with the cross-session options");
    cfg["protocol"] = want;
    o2.group = "session";
    auto join = [](const std::vector<std::string>& v) {
      std::string s;
      for (const auto& x : v) s += (s.empty() ? "" : ",") + x;
      return s;
    };
    o2.train_on = join(opt.train_sessions);
    o2.test_on = join(opt.test_sessions);
  }
  for (const auto& c : opt.compensations) features::Compensation::parse_list(c, {});  // UsageError for a bad name
  if (opt.folds) cfg["folds"] = *opt.folds;
  if (opt.seed) cfg["seed"] = *opt.seed;
  if (!opt.features.empty()) cfg["features"] = opt.features;
  if (!opt.classifiers.empty()) cfg["classifiers"] = opt.classifiers;
  if (!opt.significance.empty()) cfg["significance"] = opt.significance;
  // Validate.
  const std::string proto = cfg["protocol"].get<std::string>();
  static const std::vector<std::string> protocols = {"kfold", "loo", "train-test", "curve", "hierarchy"};
  if (std::find(protocols.begin(), protocols.end(), proto) == protocols.end()) {
    const std::string hint = util::did_you_mean(proto, protocols);
    throw UsageError("protocol '" + proto + "'" + (hint.empty() ? "" : " (did you mean '" + hint + "'?)") +
                     "; expected kfold, loo, train-test, curve or hierarchy");
  }
  if (!cfg["folds"].is_number_integer() || cfg["folds"].get<int>() < 2)
    throw UsageError("folds must be an integer >= 2, got " + cfg["folds"].dump());
  if (!cfg["seed"].is_number_unsigned() && !(cfg["seed"].is_number_integer() && cfg["seed"].get<long long>() >= 0))
    throw UsageError("seed must be a non-negative integer, got " + cfg["seed"].dump());
  const std::string bal = cfg["balance"].get<std::string>();
  if (bal != "subsample" && bal != "none") throw UsageError("balance '" + bal + "': expected subsample or none");
  const double conf = cfg["confidence"].get<double>();
  if (!(conf > 0 && conf < 1)) throw UsageError("confidence must be in (0, 1), got " + cfg["confidence"].dump());
  parse_significance(cfg["significance"].get<std::string>());

  // Resolve the classifier list (thesis column order) and validate parameters.
  std::vector<std::string> clfs;
  const std::string cl = cfg["classifiers"].get<std::string>();
  if (cl == "all") {
    clfs = cfg["classifier_order"].get<std::vector<std::string>>();
  } else {
    for (const auto& c : split_list(cl)) {
      std::string t = c;
      std::transform(t.begin(), t.end(), t.begin(), [](unsigned char ch) { return std::tolower(ch); });
      if (t == "k-nn") t = "knn";
      if (std::find(clfs.begin(), clfs.end(), t) == clfs.end()) clfs.push_back(t);
    }
  }
  if (clfs.empty()) throw UsageError("no classifiers given (--classifiers all or e.g. svm,adaboost)");
  for (const auto& c : clfs) learn::make_classifier(c, cfg["classifier_params"].value(c, json::object()));
  cfg["classifier_list"] = clfs;
  cfg["balance"] = bal;

  // Protocol-specific options.
  json p = {{"name", proto}};
  if (!o2.group.empty()) p["group"] = o2.group;
  if (!o2.train_on.empty()) p["train_on"] = o2.train_on;
  if (!opt.test_on.empty() || !o2.test_on.empty()) p["test_on"] = o2.test_on.empty() ? opt.test_on : o2.test_on;
  if (!opt.sizes.empty()) p["sizes"] = opt.sizes;
  if (!opt.levels.empty()) p["levels"] = opt.levels;
  if (!opt.where.empty()) p["where"] = opt.where;
  if (opt.max_samples) p["max_samples"] = *opt.max_samples;
  if (proto == "loo" && o2.group.empty())
    throw UsageError("--protocol loo needs --group COLUMN (e.g. --group object: train on all other objects)");
  if (proto == "curve" && opt.sizes.empty())
    throw UsageError("--protocol curve needs --sizes, e.g. --sizes 50,100,150,200 (Table 4.6)");
  for (std::size_t s : opt.sizes)
    if (s < 2 || s % 2) throw UsageError("--sizes: each size must be even and >= 2 (balanced), got " + std::to_string(s));
  if (proto == "hierarchy" && opt.levels.empty())
    throw UsageError("--protocol hierarchy needs --level KEYS per level, e.g. --level root --level object_class "
                     "--level object_class,strategy (Table 4.9)");
  if (proto == "train-test") {
    if (opt.test_data.empty() && (o2.group.empty() || o2.train_on.empty()))
      throw UsageError("--protocol train-test needs --test FILES (train on --data, test on each), or --group COLUMN "
                       "--train-on VALUE (train on one group, test on each other)");
    if (!opt.test_data.empty() && opt.data.size() != 1)
      throw UsageError("--protocol train-test with --test takes exactly one training file in --data, got " +
                       std::to_string(opt.data.size()));
  } else if (!opt.test_data.empty()) {
    throw UsageError("--test is for --protocol train-test");
  }
  if (opt.max_samples && (*opt.max_samples < 2 || *opt.max_samples % 2))
    throw UsageError("--max-samples must be even and >= 2");
  for (const auto& w : opt.where)
    if (w.find('=') == std::string::npos || w.front() == '=')
      throw UsageError("--where '" + w + "': expected COLUMN=VALUE or COLUMN!=VALUE");
  cfg["protocol_options"] = p;
  return cfg;
}

// ---------------------------------------------------------------- data

std::string file_hash(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError(path + ": cannot open for reading");
  learn::Fnv1a64 h;
  std::vector<char> buf(1 << 20);
  while (in) {
    in.read(buf.data(), static_cast<std::streamsize>(buf.size()));
    h.add(buf.data(), static_cast<std::size_t>(in.gcount()));
  }
  return "fnv1a64:" + h.hex();
}

struct Loaded {
  std::string name, path, kind, hash;
  features::FeatureTable t;
  std::vector<int> y;  // label per row (-1 unlabelled)
  std::vector<std::pair<std::string, std::pair<std::size_t, std::size_t>>> parts;  // train-test files: row ranges
};

Loaded load_data(const std::string& path, const json& feature_spec, const std::vector<std::string>& reps, int threads) {
  Loaded d;
  d.path = path;
  const std::string fmt = data::hdf5_format_name(path);
  d.hash = file_hash(path);
  if (fmt == features::kFeatureFormatName) {
    d.kind = "features";
    d.t = features::read_feature_table(path);
  } else if (fmt == data::kGraspFormatName) {
    d.kind = "grasps";
    json spec = feature_spec;
    spec.erase("per_feature_rate");
    spec["representations"] = reps;
    features::ExtractFileOptions eo;
    eo.threads = threads;
    d.t = features::extract_file(path, features::ExtractSpec::from_json(spec), eo);
  } else {
    throw FormatError(path, "not a grasps.h5 or features.h5 (format attribute '" + fmt + "')");
  }
  d.y.resize(d.t.rows());
  for (std::size_t i = 0; i < d.t.rows(); ++i) d.y[i] = d.t.label[i];
  return d;
}

std::vector<std::string> reps_in(const features::FeatureTable& t) {
  std::vector<std::string> out;
  if (t.spec.contains("representations"))
    for (const auto& r : t.spec["representations"]) out.push_back(features::canonical_representation(r.get<std::string>()));
  return out;
}

// Column selection of one representation (+ the joint angles, thesis 4.5.2).
struct View {
  bool present = false;
  std::vector<std::string> names;
  json spec;
  learn::Matrix X;
};

View make_view(const Loaded& d, const std::string& rep) {
  View v;
  std::vector<int> cols;
  bool any = false;
  for (std::size_t j = 0; j < d.t.feature_names.size(); ++j) {
    const std::string& n = d.t.feature_names[j];
    const bool mine = n.rfind(rep + "/", 0) == 0;
    any |= mine;
    if (mine || n.rfind("joints/", 0) == 0) cols.push_back(static_cast<int>(j));
  }
  if (!any) return v;
  v.present = true;
  v.spec = d.t.spec;
  v.spec["representations"] = json::array({rep});
  v.X.resize(d.t.X.rows(), static_cast<Eigen::Index>(cols.size()));
  for (std::size_t j = 0; j < cols.size(); ++j) {
    v.names.push_back(d.t.feature_names[cols[j]]);
    v.X.col(static_cast<Eigen::Index>(j)) = d.t.X.col(cols[j]);
  }
  return v;
}

// Why a (classifier, feature, unit) cell is not run, or "" (configs/eval.json "skip").
std::string skip_reason(const json& cfg, const std::string& type, const View& v, const std::string& rep,
                        std::size_t samples) {
  if (!cfg.contains("skip") || !cfg["skip"].is_object() || !cfg["skip"].contains(type)) return "";
  const json& r = cfg["skip"][type];
  // Dimensions the classifier sees: PCA replaces the taxel columns by its components.
  std::size_t dims = v.names.size();
  if (rep == "pca" && v.spec.contains("pca") && v.spec["pca"].value("components", 0) > 0) {
    std::size_t other = 0;
    for (const auto& n : v.names) other += n.rfind("pca/", 0) != 0;
    dims = other + v.spec["pca"]["components"].get<std::size_t>();
  }
  if (r.contains("max_dims") && dims > r["max_dims"].get<std::size_t>())
    return type + " not run on " + std::to_string(dims) + " dimensions (skip." + type + ".max_dims = " +
           r["max_dims"].dump() + ", as thesis 4.5.2)";
  if (r.contains("min_samples") && samples < r["min_samples"].get<std::size_t>())
    return type + " not run on " + std::to_string(samples) + " samples (skip." + type + ".min_samples = " +
           r["min_samples"].dump() + ", as thesis 4.5.2)";
  return "";
}

// ---------------------------------------------------------------- units

struct Unit {
  UnitInfo info;
  std::size_t dataset = 0;
  std::vector<Split> splits;
  std::vector<std::size_t> eval_rows;  // ascending; per-sample results follow this order
  json key;                            // what determines the unit's rows and folds
  std::string unusable;                // why the unit cannot be evaluated (its cells are "-"), "" if it can
  std::string unusable_where, unusable_detail;
};

const std::vector<std::string>& group_column(const Loaded& d, const std::string& col) {
  auto it = d.t.groups.find(col);
  if (it == d.t.groups.end()) {
    std::string avail;
    std::vector<std::string> names;
    for (const auto& [k, v] : d.t.groups) {
      avail += (avail.empty() ? "" : ", ") + k;
      names.push_back(k);
    }
    const std::string hint = util::did_you_mean(col, names);
    throw DataError(d.path + ":/groups/" + col, "no group column '" + col + "'" +
                                                    (hint.empty() ? "" : " (did you mean '" + hint + "'?)") +
                                                    "; available: " + (avail.empty() ? "none" : avail));
  }
  return it->second;
}

std::vector<std::size_t> apply_where(const Loaded& d, std::vector<std::size_t> rows, const std::vector<std::string>& where) {
  for (const auto& w : where) {
    const bool neg = w.find("!=") != std::string::npos;
    const auto eq = w.find(neg ? "!=" : "=");
    const std::string col = w.substr(0, eq), val = w.substr(eq + (neg ? 2 : 1));
    rows = rows_where(group_column(d, col), rows, val, !neg);
  }
  if (rows.empty()) throw DataError(d.path, "no labelled samples left after --where filters");
  return rows;
}

std::string count_text(const std::vector<int>& y, const std::vector<std::size_t>& rows) {
  std::size_t c[2] = {0, 0};
  for (std::size_t r : rows) ++c[y[r]];
  return std::to_string(c[1]) + " stable, " + std::to_string(c[0]) + " unstable";
}

void finish_unit(Unit& u, const Loaded& d) {
  std::set<std::size_t> ev;
  for (const auto& s : u.splits) ev.insert(s.test.begin(), s.test.end());
  u.eval_rows.assign(ev.begin(), ev.end());
  u.info.truth.clear();
  for (std::size_t r : u.eval_rows) u.info.truth += d.y[r] ? '1' : '0';
  u.info.dataset = d.name;
  u.info.protocol = u.key;
  if (u.info.label.empty()) u.info.label = u.info.part.empty() ? d.name : d.name + " [" + u.info.part + "]";
  u.info.id = u.info.part.empty() ? d.name : d.name + "/" + u.info.part;
}

std::vector<std::size_t> maybe_balance(const Loaded& d, const std::vector<std::size_t>& rows, const json& cfg,
                                       std::uint64_t seed, const std::string& what) {
  std::vector<std::size_t> out = rows;
  if (cfg["balance"] == "subsample") out = balance_subsample(d.y, rows, seed);
  const json& p = cfg["protocol_options"];
  if (p.contains("max_samples") && out.size() > p["max_samples"].get<std::size_t>())
    out = balanced_sample(d.y, out, p["max_samples"].get<std::size_t>(), derive_seed(seed, kTagSample), d.path);
  if (out.empty())
    throw DataError(d.path, what + ": nothing to evaluate after balancing (" + count_text(d.y, rows) + ")");
  return out;
}

Unit kfold_unit(const Loaded& d, const std::vector<std::size_t>& rows, const json& cfg, const std::string& part,
                json key, const std::string& what) {
  const std::uint64_t seed = cfg["seed"].get<std::uint64_t>();
  const int k = cfg["folds"].get<int>();
  Unit u;
  u.info.part = part;
  const std::string where = d.path + (part.empty() ? "" : " [" + part + "]");
  const auto fold = stratified_kfold(d.y, rows, k, derive_seed(seed, kTagFolds), where);
  u.splits = folds_to_splits(rows, fold, k);
  key["folds"] = k;
  key["rows"] = rows.size();
  (void)what;
  u.key = key;
  return u;
}

std::vector<Unit> build_units(std::vector<Loaded>& ds, const json& cfg) {
  const json& p = cfg["protocol_options"];
  const std::string proto = p["name"];
  const std::uint64_t seed = cfg["seed"].get<std::uint64_t>();
  const std::vector<std::string> where = p.value("where", std::vector<std::string>{});
  std::vector<Unit> units;
  for (std::size_t di = 0; di < ds.size(); ++di) {
    Loaded& d = ds[di];
    std::vector<std::size_t> labelled;
    for (std::size_t i = 0; i < d.y.size(); ++i)
      if (d.y[i] == 0 || d.y[i] == 1) labelled.push_back(i);
    if (labelled.empty()) throw DataError(d.path + ":/label", "no labelled samples");
    json base = {{"protocol", proto}, {"balance", cfg["balance"]}, {"where", where}};
    auto add = [&](Unit u) {
      u.dataset = di;
      finish_unit(u, d);
      units.push_back(std::move(u));
    };
    // A unit that cannot be evaluated (one class only after balancing, too
    // few of a class for the folds: a grasp strategy that never holds, a
    // small hierarchy node) is a row of "-" with the reason, as the thesis
    // shows cells it could not fill. If no unit at all can be evaluated, the
    // first reason is the error (below).
    auto add_or_mark = [&](const json& key, const std::string& part, const std::function<Unit()>& make) {
      Unit u;
      try {
        u = make();
      } catch (const DataError& e) {
        u = Unit{};
        u.key = key;
        u.info.part = part;
        u.unusable = e.what();
        u.unusable_detail = e.detail();
        u.unusable_where = e.where();
      }
      add(std::move(u));
    };
    if (proto == "kfold") {
      add_or_mark(base, "", [&] {
        auto rows = maybe_balance(d, apply_where(d, labelled, where), cfg, derive_seed(seed, kTagBalance), d.name);
        return kfold_unit(d, rows, cfg, "", base, d.name);
      });
    } else if (proto == "curve") {
      auto all = maybe_balance(d, apply_where(d, labelled, where), cfg, derive_seed(seed, kTagBalance), d.name);
      for (std::size_t s : p["sizes"].get<std::vector<std::size_t>>()) {
        auto rows = balanced_sample(d.y, all, s, derive_seed(seed, kTagSample, s), d.path + " (--sizes " + std::to_string(s) + ")");
        json key = base;
        key["size"] = s;
        add_or_mark(key, "n=" + std::to_string(s), [&] { return kfold_unit(d, rows, cfg, "n=" + std::to_string(s), key, d.name); });
      }
    } else if (proto == "hierarchy") {
      auto rows0 = apply_where(d, labelled, where);
      for (const auto& level : p["levels"].get<std::vector<std::string>>()) {
        std::vector<std::string> keys = (level == "root" || level.empty()) ? std::vector<std::string>{} : split_list(level);
        std::vector<const std::vector<std::string>*> cols;
        for (const auto& k : keys) cols.push_back(&group_column(d, k));
        std::map<std::vector<std::string>, std::vector<std::size_t>> nodes;
        for (std::size_t r : rows0) {
          std::vector<std::string> v;
          for (auto* c : cols) v.push_back((*c)[r]);
          nodes[v].push_back(r);
        }
        for (const auto& node : nodes) {
          const std::vector<std::string>& vals = node.first;
          const std::vector<std::size_t>& rows = node.second;  // a named reference: lambdas cannot capture bindings (clang)
          std::string part;
          json key = base;
          key["level"] = keys;
          key["node"] = vals;
          for (std::size_t i = 0; i < keys.size(); ++i) part += (i ? ", " : "") + keys[i] + "=" + vals[i];
          if (keys.empty()) part = "root";
          add_or_mark(key, part, [&] {
            auto bal = maybe_balance(d, rows, cfg, derive_seed(seed, kTagBalance, string_hash(part)), part);
            return kfold_unit(d, bal, cfg, part, key, part);
          });
        }
      }
    } else if (proto == "loo" || (proto == "train-test" && d.parts.empty())) {
      const std::string gcol = p.at("group").get<std::string>();
      const auto& col = group_column(d, gcol);
      auto rows0 = apply_where(d, labelled, where);
      const auto values = group_values(col, rows0);
      if (values.size() < 2)
        throw DataError(d.path + ":/groups/" + gcol, "needs at least two values of '" + gcol + "' to hold one out, found " +
                                                         std::to_string(values.size()));
      std::map<std::string, std::vector<std::size_t>> bal;
      for (const auto& v : values)
        bal[v] = maybe_balance(d, rows_where(col, rows0, v), cfg, derive_seed(seed, kTagGroup, string_hash(v)),
                               gcol + "=" + v);
      if (proto == "loo") {
        for (const auto& v : values) {
          Unit u;
          Split s;
          for (const auto& w : values)
            if (w != v) s.train.insert(s.train.end(), bal[w].begin(), bal[w].end());
          std::sort(s.train.begin(), s.train.end());
          s.test = bal[v];
          u.splits = {s};
          u.info.part = "unknown " + gcol + "=" + v;
          json key = base;
          key["group"] = gcol;
          key["held_out"] = v;
          u.key = key;
          add(std::move(u));
        }
      } else {
        // One or more training values (comma-separated: e.g. sessions s1,s2).
        const std::string tr = p.at("train_on").get<std::string>();
        const std::vector<std::string> trv = split_list(tr);
        std::vector<std::size_t> train_rows;
        for (const auto& t : trv) {
          if (!bal.count(t))
            throw DataError(d.path + ":/groups/" + gcol, "no samples with " + gcol + "=" + t + " to train on (values: " +
                                                             util::join(values) + ")");
          train_rows.insert(train_rows.end(), bal[t].begin(), bal[t].end());
        }
        std::sort(train_rows.begin(), train_rows.end());
        std::vector<std::string> tests;
        if (p.contains("test_on") && !p["test_on"].get<std::string>().empty()) {
          tests = split_list(p["test_on"].get<std::string>());
          for (const auto& v : tests) {
            if (!bal.count(v))
              throw DataError(d.path + ":/groups/" + gcol, "no samples with " + gcol + "=" + v + " to test on");
            if (std::find(trv.begin(), trv.end(), v) != trv.end())
              throw UsageError(gcol + " '" + v + "' is both a training and a test value");
          }
        } else {
          for (const auto& v : values)
            if (std::find(trv.begin(), trv.end(), v) == trv.end()) tests.push_back(v);
        }
        if (tests.empty())
          throw DataError(d.path + ":/groups/" + gcol, "no " + gcol + " left to test on: every value is a training value (" +
                                                           tr + ")");
        for (const auto& v : tests) {
          Unit u;
          u.splits = {Split{train_rows, bal[v]}};
          u.info.part = gcol + "=" + tr + " -> " + v;
          json key = base;
          key["group"] = gcol;
          key["train_on"] = tr;
          key["test_on"] = v;
          u.key = key;
          add(std::move(u));
        }
      }
    } else {  // train-test by files: parts[0] is the training file
      std::vector<std::size_t> tr;
      auto range_rows = [&](std::size_t i) {
        std::vector<std::size_t> out;
        for (std::size_t r : labelled)
          if (r >= d.parts[i].second.first && r < d.parts[i].second.second) out.push_back(r);
        return out;
      };
      tr = maybe_balance(d, apply_where(d, range_rows(0), where), cfg, derive_seed(seed, kTagBalance), d.parts[0].first);
      for (std::size_t i = 1; i < d.parts.size(); ++i) {
        auto te = maybe_balance(d, apply_where(d, range_rows(i), where), cfg, derive_seed(seed, kTagBalance, i),
                                d.parts[i].first);
        Unit u;
        u.splits = {Split{tr, te}};
        u.info.part = "test " + d.parts[i].first;
        u.info.label = d.parts[0].first + " -> " + d.parts[i].first;
        json key = base;
        key["train_file"] = d.parts[0].first;
        key["test_file"] = d.parts[i].first;
        u.key = key;
        add(std::move(u));
      }
    }
  }
  std::set<std::string> ids;
  for (const auto& u : units)
    if (!ids.insert(u.info.id).second) throw UsageError("two evaluation units named '" + u.info.id + "': give --names");
  if (!units.empty() && std::all_of(units.begin(), units.end(), [](const Unit& u) { return !u.unusable.empty(); }))
    throw DataError(units.front().unusable_where, units.front().unusable_detail);
  return units;
}

// ---------------------------------------------------------------- cache

struct Cache {
  std::string dir;  // "" = disabled
  std::string path_of(const std::string& key_hash) const { return dir + "/" + key_hash + ".json"; }
};

std::string key_hash(const json& key) {
  const std::string s = key.dump();
  learn::Fnv1a64 h;
  h.add(s.data(), s.size());
  return h.hex();
}

// nullopt: no entry; throws DataError for a corrupt entry.
std::optional<CellResult> cache_load(const Cache& c, const std::string& kh, const json& key, std::size_t n) {
  const std::string p = c.path_of(kh);
  std::error_code ec;
  if (c.dir.empty() || !fs::exists(p, ec)) return std::nullopt;
  json j;
  try {
    j = json::parse(util::read_text(p));
  } catch (const json::exception& e) {
    throw DataError(p, std::string("not valid JSON (") + e.what() + ")");
  }
  if (!j.is_object() || j.value("format", std::string()) != "grasp-ml/eval-cell" || !j.contains("cell") ||
      !j.contains("key") || !j.contains("checksum"))
    throw DataError(p, "not an eval cache entry");
  if (j["key"] != key) throw DataError(p, "entry belongs to another cell (hash collision or edited file)");
  const std::string body = j["cell"].dump();
  learn::Fnv1a64 h;
  h.add(body.data(), body.size());
  if (j["checksum"] != h.hex()) throw DataError(p, "checksum mismatch");
  CellResult r = CellResult::from_json(j["cell"], p);
  if (r.ok && r.n != n) throw DataError(p, "holds " + std::to_string(r.n) + " samples, expected " + std::to_string(n));
  return r;
}

void cache_store(const Cache& c, const std::string& kh, const json& key, const CellResult& r) {
  if (c.dir.empty()) return;
  const json cell = r.to_json();
  const std::string body = cell.dump();
  learn::Fnv1a64 h;
  h.add(body.data(), body.size());
  const json j = {{"format", "grasp-ml/eval-cell"}, {"format_version", 1}, {"key", key}, {"checksum", h.hex()},
                  {"cell", cell}};
  util::write_text_atomic(c.path_of(kh), j.dump() + "\n");
}

// ---------------------------------------------------------------- helpers

std::string stem_of(const std::string& path) {
  if (path == "-") return "stdin";
  return fs::path(path).stem().string();
}

void check_folder(const std::string& dir, const char* what) {
  if (dir.empty()) return;
  std::error_code ec;
  if (fs::exists(dir, ec) && !fs::is_directory(dir, ec))
    throw UsageError(dir + ": " + what + " must be a folder, but a file of that name exists");
  const auto parent = fs::path(dir).parent_path();
  if (!parent.empty() && !fs::is_directory(parent, ec))
    throw IoError(dir + ": cannot create the " + std::string(what) + ": folder '" + parent.string() + "' does not exist");
}

// stdin ("-") is copied to a temporary file once: HDF5 and hashing need a file.
struct StdinCopy {
  std::string path;
  StdinCopy() = default;
  StdinCopy(StdinCopy&& o) noexcept : path(std::move(o.path)) { o.path.clear(); }
  StdinCopy(const StdinCopy&) = delete;
  ~StdinCopy() {
    if (!path.empty()) {
      std::error_code ec;
      fs::remove(path, ec);
    }
  }
};

std::string spec_diff(const json& a, const json& b) {
  for (auto it = a.begin(); it != a.end(); ++it) {
    if (it.key() == "representations") continue;
    if (!b.contains(it.key())) return "'" + it.key() + "' missing";
    if (b[it.key()] != it.value()) return "'" + it.key() + "': " + it.value().dump() + " vs " + b[it.key()].dump();
  }
  for (auto it = b.begin(); it != b.end(); ++it)
    if (it.key() != "representations" && !a.contains(it.key())) return "'" + it.key() + "' only in the test file";
  return "";
}

void append_table(Loaded& train, const Loaded& test, const std::string& test_name) {
  std::string diff;
  if (!train.t.hand.compatible_with(test.t.hand, &diff))
    throw DataError(test.path, "recorded with hand '" + test.t.hand.name + "' but the training data " + train.path +
                                   " with hand '" + train.t.hand.name + "': " + diff +
                                   " (train and test data must come from the same hand)");
  const std::string sd = spec_diff(train.t.spec, test.t.spec);
  if (!sd.empty())
    throw DataError(test.path, "feature spec differs from the training data " + train.path + ": " + sd +
                                   " (extract both with the same spec, e.g. extract --spec train.h5)");
  if (train.t.feature_names != test.t.feature_names)
    throw DataError(test.path, "feature columns differ from the training data " + train.path + " (" +
                                   std::to_string(test.t.cols()) + " vs " + std::to_string(train.t.cols()) + " columns)");
  const std::size_t n0 = train.t.rows(), n1 = test.t.rows();
  features::FeatureMatrix X(static_cast<Eigen::Index>(n0 + n1), train.t.X.cols());
  X.topRows(n0) = train.t.X;
  X.bottomRows(n1) = test.t.X;
  train.t.X = std::move(X);
  train.t.label.insert(train.t.label.end(), test.t.label.begin(), test.t.label.end());
  train.y.insert(train.y.end(), test.y.begin(), test.y.end());
  for (auto& [k, v] : train.t.groups) {
    auto it = test.t.groups.find(k);
    if (it != test.t.groups.end() && it->second.size() == n1)
      v.insert(v.end(), it->second.begin(), it->second.end());
    else
      v.resize(n0 + n1);
  }
  train.parts.push_back({test_name, {n0, n0 + n1}});
}

}  // namespace

// ---------------------------------------------------------------- run

json effective_config(const EvalOptions& opt) { return build_config(opt); }

namespace {

struct Prepared {
  json cfg;
  Cache cache;
  StdinCopy stdin_copy;
  std::vector<Loaded> ds;
  json data_j;
  std::vector<std::vector<View>> views;
  std::vector<Unit> units;
  std::vector<std::string> reps;
};

Prepared prepare(const EvalOptions& opt) {
  Prepared P;
  // Options and configuration first: usage errors before any data is read.
  json& cfg = P.cfg;
  cfg = build_config(opt);
  if (opt.data.empty()) throw UsageError("no data: give data files (--data D1.h5 D2.h5 ...)");
  if (!opt.names.empty() && opt.names.size() != opt.data.size())
    throw UsageError("--names has " + std::to_string(opt.names.size()) + " names for " + std::to_string(opt.data.size()) +
                     " data files");
  if (opt.shard_n > 0 && opt.output.empty())
    throw UsageError("--shard needs -o/--output FOLDER (the shard file goes there)");
  std::size_t stdin_uses = 0;
  for (const auto& p : opt.data) stdin_uses += p == "-";
  for (const auto& p : opt.test_data) stdin_uses += p == "-";
  if (stdin_uses > 1) throw UsageError("'-' (stdin) can be given only once");
  check_folder(opt.output, "output");
  Cache& cache = P.cache;
  if (!opt.no_cache && opt.cache != "none") cache.dir = !opt.cache.empty() ? opt.cache : (opt.output.empty() ? "" : opt.output + "/cache");
  if (!opt.cache.empty()) check_folder(cache.dir, "cache");

  // Requested representations.
  std::vector<std::string> reps;
  const std::string fl = cfg["features"].get<std::string>();
  const bool all_reps = fl == "all";
  if (!all_reps)
    for (const auto& r : split_list(fl)) {
      const std::string c = features::canonical_representation(r);
      if (std::find(reps.begin(), reps.end(), c) == reps.end()) reps.push_back(c);
    }
  const std::vector<std::string> extract_reps = all_reps ? features::representation_names() : reps;

  // Load every file (stdin copied to a temporary file first).
  StdinCopy& stdin_copy = P.stdin_copy;
  auto real_path = [&](const std::string& p) {
    if (p != "-") return p;
    stdin_copy.path = (fs::temp_directory_path() / ("grasp-ml-eval-stdin-" + std::to_string(::getpid()) + ".h5")).string();
    util::write_text_atomic(stdin_copy.path, util::read_text("-"));
    return stdin_copy.path;
  };
  std::vector<std::string> names = opt.names;
  if (names.empty())
    for (const auto& p : opt.data) names.push_back(stem_of(p));
  {
    std::set<std::string> s;
    for (const auto& n : names)
      if (!s.insert(n).second) throw UsageError("two data sets named '" + n + "': give distinct --names");
  }
  std::vector<Loaded>& ds = P.ds;
  json& data_j = P.data_j;
  data_j = json::array();
  // Compensation variants (issue #14): each data set once per compensation.
  std::vector<std::string> comps = opt.compensations;
  const bool variants = !comps.empty();
  if (!variants) comps = {""};
  std::string stdin_real;
  auto path_once = [&](const std::string& p) {
    if (p != "-") return p;
    if (stdin_real.empty()) stdin_real = real_path(p);
    return stdin_real;
  };
  for (const auto& cname : comps) {
    const features::Compensation base =
        features::Compensation::from_json(cfg["feature_spec"].value("compensation", json::object()));
    const features::Compensation comp = variants ? features::Compensation::parse_list(cname, base) : base;
    json fspec = cfg["feature_spec"];
    if (variants) {
      fspec["compensation"] = comp.to_json();
      fspec["compensation"]["session_standardize"] = false;  // applied to the table below
    }
    const std::string tag = comp.name() == "session" || comp.session_standardize
                                ? std::string(" (") + comp.name() + ", transductive)"
                                : " (" + comp.name() + ")";
    auto load_one = [&](const std::string& path) {
      Loaded d = load_data(path_once(path), fspec, extract_reps, opt.threads);
      if (variants) {
        const features::Compensation have = features::Compensation::from_json(d.t.spec.value("compensation", json()));
        if (d.kind == "features" && (have.baseline != comp.baseline || have.normalise != comp.normalise))
          throw UsageError(path + " is a features.h5: compensation '" + comp.name() +
                           "' changes the frames at extraction; give the grasps.h5 (or a features.h5 extracted "
                           "with that compensation)");
      }
      return d;
    };
    for (std::size_t i = 0; i < opt.data.size(); ++i) {
      Loaded d = load_one(opt.data[i]);
      d.name = names[i] + (variants ? tag : "");
      if (opt.data[i] == "-") d.path = "-";
      json dj = {{"name", d.name}, {"path", opt.data[i]}, {"kind", d.kind}, {"hash", d.hash}, {"rows", d.t.rows()}};
      if (variants) dj["compensation"] = comp.name();
      if (comp.session_standardize) dj["transductive"] = true;
      data_j.push_back(dj);
      if (!opt.test_data.empty()) {
        d.parts.push_back({d.name, {0, d.t.rows()}});
        for (const auto& tp : opt.test_data) {
          Loaded te = load_one(tp);
          te.path = tp;
          const std::string tn = stem_of(tp);
          json tj = {{"name", tn}, {"path", tp}, {"kind", te.kind}, {"hash", te.hash}, {"rows", te.t.rows()}, {"role", "test"}};
          if (variants) tj["compensation"] = comp.name();
          data_j.push_back(tj);
          append_table(d, te, tn);
        }
      }
      if (comp.session_standardize) {
        // Transductive: every session's tactile columns standardised on all of
        // that session's rows (labels unused), the same for every fold.
        std::vector<std::string> ses(d.t.rows());
        auto it = d.t.groups.find("session");
        if (it != d.t.groups.end() && it->second.size() == d.t.rows()) ses = it->second;
        features::SessionStandardizer st;
        d.t.X = st.fit_transform(d.t.X, d.t.feature_names, ses);
        d.t.spec["compensation"] = comp.to_json();
      }
      ds.push_back(std::move(d));
    }
  }
  // Feature list: "all" = every representation present in some input.
  if (all_reps) {
    for (const auto& r : features::representation_names())
      for (const auto& d : ds) {
        const auto have = reps_in(d.t);
        if (std::find(have.begin(), have.end(), r) != have.end()) {
          reps.push_back(r);
          break;
        }
      }
  } else {
    for (const auto& r : reps) {
      bool any = false;
      for (const auto& d : ds) {
        const auto have = reps_in(d.t);
        any |= std::find(have.begin(), have.end(), r) != have.end();
      }
      if (!any)
        throw UsageError("no input has '" + r + "' features (features.h5 files hold only what was extracted; "
                         "give grasps.h5 or extract " + r + ")");
    }
  }
  if (reps.empty()) throw DataError(opt.data[0], "no feature representations found in the inputs");
  cfg["feature_list"] = reps;

  std::vector<std::vector<View>>& views = P.views;
  views.resize(ds.size());
  for (std::size_t i = 0; i < ds.size(); ++i)
    for (const auto& r : reps) views[i].push_back(make_view(ds[i], r));

  P.units = build_units(ds, cfg);
  P.reps = reps;
  return P;
}

}  // namespace


Plan plan_eval(const EvalOptions& opt) {
  Prepared P = prepare(opt);
  Plan plan;
  plan.config = P.cfg;
  plan.features = P.reps;
  for (auto& u : P.units) plan.units.push_back({u.info, u.dataset, u.splits, u.eval_rows});
  for (auto& d : P.ds) {
    plan.labels.push_back(d.y);
    plan.groups.push_back(d.t.groups);
  }
  return plan;
}

EvalReport run_eval(const EvalOptions& opt) {
  const auto t0 = std::chrono::steady_clock::now();
  auto warn = opt.warn ? opt.warn : [](const std::string& m) { std::cerr << "grasp-ml eval: warning: " << m << "\n"; };
  Prepared P = prepare(opt);
  json& cfg = P.cfg;
  const Cache& cache = P.cache;
  const std::vector<Loaded>& ds = P.ds;
  const json& data_j = P.data_j;
  const std::vector<std::vector<View>>& views = P.views;
  const std::vector<Unit>& units = P.units;
  const std::vector<std::string>& reps = P.reps;

  Results res;
  res.features = reps;
  res.classifiers = cfg["classifier_list"].get<std::vector<std::string>>();
  for (const auto& u : units) {
    res.units.push_back(u.info);
    if (!u.unusable.empty()) warn(u.unusable + "; its row is \"-\"");
  }
  res.provenance = {{"tool", "grasp-ml"}, {"tool_version", kToolVersion}, {"seed", cfg["seed"]},
                    {"config", cfg}, {"data", data_j}};
  const double confidence = cfg["confidence"].get<double>();
  (void)confidence;

  // Cells of this shard: cached ones are loaded, the rest become fold tasks.
  const std::size_t U = units.size(), F = reps.size(), C = res.classifiers.size();
  const bool keep_prob = cfg.value("keep_probabilities", true);
  struct Pending {
    std::size_t cell, unit, feature, clf;
    json key;
    std::string kh;
    std::vector<std::int64_t> pos;  // table row -> position in eval_rows (-1 elsewhere)
    CellResult r;
    std::vector<std::string> errors;
    bool transient = false;  // failed for a reason that may not repeat: not cached
    std::atomic<int> remaining{0};
  };
  std::vector<std::unique_ptr<Pending>> pending;
  EvalReport rep;
  rep.cells_total = res.cell_count();
  for (std::size_t f = 0; f < F; ++f)
    for (std::size_t u = 0; u < U; ++u)
      for (std::size_t c = 0; c < C; ++c) {
        const std::size_t idx = res.cell_index(u, f, c);
        if (!in_shard(idx, opt.shard_k, opt.shard_n)) continue;
        ++rep.cells_in_shard;
        const Unit& un = units[u];
        const Loaded& d = ds[un.dataset];
        const std::string& type = res.classifiers[c];
        json hashes = json::array();
        hashes.push_back(d.hash);
        for (std::size_t i = 1; i < data_j.size(); ++i)
          if (data_j[i].value("role", "") == "test") hashes.push_back(data_j[i]["hash"]);
        const json key = {{"tool_version", kToolVersion},
                          {"data", hashes},
                          {"unit", un.key},
                          {"feature", reps[f]},
                          {"spec", views[un.dataset][f].spec},
                          {"classifier", type},
                          {"params", cfg["classifier_params"].value(type, json::object())},
                          {"seed", cfg["seed"]},
                          {"keep_probabilities", keep_prob}};
        const View& v = views[un.dataset][f];
        if (!un.unusable.empty()) {
          CellResult r;
          r.reason = un.unusable;
          res.cells[idx] = r;
          continue;
        }
        if (!v.present) {
          CellResult r;
          r.reason = d.name + " has no " + reps[f] + " columns";
          res.cells[idx] = r;
          continue;
        }
        // configs/eval.json "skip": combinations the thesis leaves out (4.5.2:
        // GMM on raw taxels and on the small real data sets) are shown as "-".
        if (const std::string why = skip_reason(cfg, type, v, reps[f], un.eval_rows.size()); !why.empty()) {
          CellResult r;
          r.reason = why;
          res.cells[idx] = r;
          continue;
        }
        const std::string kh = key_hash(key);
        try {
          if (auto hit = cache_load(cache, kh, key, un.eval_rows.size())) {
            res.cells[idx] = *hit;
            ++rep.from_cache;
            continue;
          }
        } catch (const DataError& e) {
          warn("cache entry " + std::string(e.what()) + "; recomputing the cell");
          ++rep.corrupt;
        }
        auto p = std::make_unique<Pending>();
        p->cell = idx;
        p->unit = u;
        p->feature = f;
        p->clf = c;
        p->key = key;
        p->kh = kh;
        p->pos.assign(d.t.rows(), -1);
        for (std::size_t i = 0; i < un.eval_rows.size(); ++i) p->pos[un.eval_rows[i]] = static_cast<std::int64_t>(i);
        p->r.pred.assign(un.eval_rows.size(), '?');
        if (keep_prob) p->r.prob.assign(un.eval_rows.size(), 0.f);
        p->r.fold_n.assign(un.splits.size(), 0);
        p->r.fold_correct.assign(un.splits.size(), 0);
        p->remaining = static_cast<int>(un.splits.size());
        pending.push_back(std::move(p));
      }

  if (!cache.dir.empty() && !pending.empty()) {
    std::error_code ec;
    fs::create_directories(cache.dir, ec);
    if (ec) throw IoError(cache.dir + ": cannot create the cache folder: " + ec.message());
  }
  // eval parallelises over folds itself; OpenCV's own worker threads inside
  // each AdaBoost fit only oversubscribe the cores (and OpenCV Boost was seen
  // to fail an internal assertion intermittently when nested in our threads).
  cv::setNumThreads(1);
  // Fold tasks, all cells of the shard interleaved, on all cores.
  std::vector<std::pair<std::size_t, std::size_t>> tasks;  // (pending, fold)
  for (std::size_t i = 0; i < pending.size(); ++i)
    for (std::size_t f = 0; f < units[pending[i]->unit].splits.size(); ++f) tasks.push_back({i, f});
  std::mutex mu;
  // Read-only copies for the workers (no concurrent access to the json tree).
  std::vector<json> params_of(C);
  for (std::size_t c = 0; c < C; ++c) params_of[c] = cfg["classifier_params"].value(res.classifiers[c], json::object());
  const std::uint64_t seed = cfg["seed"].get<std::uint64_t>();
  {
    util::Progress progress("eval", tasks.size());
    util::parallel_for(
        tasks.size(),
        [&](std::size_t ti) {
          Pending& p = *pending[tasks[ti].first];
          const std::size_t fold = tasks[ti].second;
          const Unit& un = units[p.unit];
          const Split& s = un.splits[fold];
          const View& v = views[un.dataset][p.feature];
          const std::vector<int>& y = ds[un.dataset].y;
          const std::string& type = res.classifiers[p.clf];
          bool failed;
          {
            std::lock_guard<std::mutex> lock(mu);
            failed = !p.errors.empty();
          }
          if (!failed) {
            try {
              learn::Matrix Xtr(static_cast<Eigen::Index>(s.train.size()), v.X.cols());
              std::vector<int> ytr(s.train.size());
              for (std::size_t i = 0; i < s.train.size(); ++i) {
                Xtr.row(static_cast<Eigen::Index>(i)) = v.X.row(static_cast<Eigen::Index>(s.train[i]));
                ytr[i] = y[s.train[i]];
              }
              learn::Pipeline model(v.names, v.spec, type, params_of[p.clf]);
              learn::FitOptions fo;
              fo.seed = derive_seed(seed, kTagFit, fold);
              model.fit(Xtr, ytr, fo);
              std::size_t ok = 0;
              for (std::size_t r : s.test) {
                const float* x = v.X.row(static_cast<Eigen::Index>(r)).data();
                const int pr = model.predict(x);
                const std::int64_t at = p.pos[r];
                p.r.pred[at] = pr ? '1' : '0';
                if (keep_prob) p.r.prob[at] = static_cast<float>(model.probability(x));
                ok += pr == y[r];
              }
              p.r.fold_n[fold] = s.test.size();
              p.r.fold_correct[fold] = ok;
              if (opt.keep_models) {
                std::lock_guard<std::mutex> lock(mu);
                auto& m = rep.models[p.cell];
                if (m.size() < un.splits.size()) m.resize(un.splits.size());
                m[fold] = {model.preprocessor().to_json(), s.train};
              }
            } catch (const UsageError&) {
              throw;
            } catch (const DataError& e) {
              std::lock_guard<std::mutex> lock(mu);
              p.errors.push_back("fold " + std::to_string(fold + 1) + ": " + e.detail());
            } catch (const std::bad_alloc&) {
              throw;
            } catch (const std::exception& e) {
              // A failure inside a classifier library (e.g. an OpenCV assertion):
              // the cell is shown as "-" with the reason, and not cached, so a
              // rerun tries it again.
              std::lock_guard<std::mutex> lock(mu);
              p.errors.push_back("fold " + std::to_string(fold + 1) + ": " + type + " failed: " + e.what());
              p.transient = true;
            }
          }
          if (--p.remaining == 0) {
            // Last fold of the cell: assemble and cache it (a killed run keeps it).
            CellResult& r = p.r;
            if (!p.errors.empty()) {
              CellResult skipped;
              skipped.reason = type + " cannot be trained on " + un.info.label + ": " + p.errors.front();
              r = skipped;
            } else {
              r.ok = true;
              const std::string& truth = un.info.truth;
              r.n = truth.size();
              for (std::size_t i = 0; i < truth.size(); ++i) {
                const int t = truth[i] - '0', q = r.pred[i] - '0';
                ++r.confusion[t][q];
                r.correct += t == q;
              }
            }
            if (p.transient) {
              std::lock_guard<std::mutex> lock(mu);
              warn(r.reason + " (not cached; a rerun tries again)");
            } else {
              cache_store(cache, p.kh, p.key, r);
            }
          }
          progress.advance();
        },
        opt.threads);
    progress.finish();
  }
  for (auto& p : pending) {
    res.cells[p->cell] = p->r;
    ++rep.computed;
  }
  res.shard_k = opt.shard_k;
  res.shard_n = opt.shard_n;
  rep.config = cfg;

  if (!opt.output.empty()) {
    std::error_code ec;
    fs::create_directories(opt.output, ec);
    if (ec) throw IoError(opt.output + ": cannot create folder: " + ec.message());
    if (opt.shard_n > 0) {
      const std::string p = opt.output + "/shard-" + std::to_string(opt.shard_k) + "-of-" + std::to_string(opt.shard_n) + ".json";
      util::write_text_atomic(p, results_text(res));
      rep.written.push_back(p);
    } else {
      rep.written = write_outputs(res, opt.output, opt.histograms);
    }
  }
  if (opt.shard_n == 0) rep.markdown = render_matrix_markdown(res);
  rep.results = std::move(res);
  rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return rep;
}

// ---------------------------------------------------------------- merge

EvalReport run_eval_merge(const MergeOptions& opt) {
  if (opt.inputs.empty()) throw UsageError("eval merge: give the shard files to merge");
  if (opt.output.empty()) throw UsageError("eval merge: -o/--output FOLDER is required");
  check_folder(opt.output, "output");
  EvalReport rep;
  Results all;
  json ident;
  std::vector<int> have_shards;
  for (std::size_t i = 0; i < opt.inputs.size(); ++i) {
    Results r = read_results(opt.inputs[i]);
    const json id = r.identity();
    if (i == 0) {
      all = r;
      all.cells.clear();
      ident = id;
    } else if (id != ident) {
      std::string what = "configuration";
      if (id["provenance"]["data"] != ident["provenance"]["data"]) what = "data (file hashes)";
      else if (id["provenance"]["tool_version"] != ident["provenance"]["tool_version"]) what = "tool version";
      else if (id["provenance"]["seed"] != ident["provenance"]["seed"]) what = "seed";
      else if (id["grid"] != ident["grid"]) what = "grid (units, features or classifiers)";
      throw DataError(opt.inputs[i], "belongs to another evaluation than " + opt.inputs[0] + ": its " + what +
                                         " differs; merge only shards of one run");
    }
    for (auto& [k, c] : r.cells) {
      auto it = all.cells.find(k);
      if (it != all.cells.end()) {
        if (it->second.to_json() != c.to_json())
          throw DataError(opt.inputs[i], "cell " + std::to_string(k) + " disagrees with another shard");
        continue;
      }
      all.cells[k] = std::move(c);
    }
    if (r.shard_n > 0) have_shards.push_back(r.shard_k);
  }
  if (all.cells.size() != all.cell_count()) {
    std::size_t missing = all.cell_count() - all.cells.size();
    std::string which;
    const int n = [&] {
      for (const auto& in : opt.inputs) {
        Results r = read_results(in);
        if (r.shard_n > 0) return r.shard_n;
      }
      return 0;
    }();
    if (n > 0)
      for (int k = 1; k <= n; ++k)
        if (std::find(have_shards.begin(), have_shards.end(), k) == have_shards.end())
          which += (which.empty() ? "" : ", ") + std::to_string(k) + "/" + std::to_string(n);
    throw DataError(opt.inputs[0], std::to_string(missing) + " of " + std::to_string(all.cell_count()) +
                                       " cells are missing" + (which.empty() ? "" : " (shards " + which + " not given)"));
  }
  all.shard_k = all.shard_n = 0;
  std::error_code ec;
  fs::create_directories(opt.output, ec);
  if (ec) throw IoError(opt.output + ": cannot create folder: " + ec.message());
  rep.written = write_outputs(all, opt.output, opt.histograms);
  rep.markdown = render_matrix_markdown(all);
  rep.cells_total = all.cell_count();
  rep.results = std::move(all);
  return rep;
}

std::vector<std::string> write_outputs(const Results& r, const std::string& folder, bool histograms) {
  std::vector<std::string> w;
  auto put = [&](const std::string& name, const std::string& text) {
    util::write_text_atomic(folder + "/" + name, text);
    w.push_back(folder + "/" + name);
  };
  put("results.json", results_text(r));
  put("matrix.md", render_matrix_markdown(r));
  put("matrix.csv", render_matrix_csv(r));
  put("summary.md", render_summary_markdown(r));
  put("confusion.md", render_confusion_markdown(r));
  if (histograms) {
    auto more = write_histograms(r, folder + "/histograms");
    w.insert(w.end(), more.begin(), more.end());
  }
  return w;
}

}  // namespace graspml::eval
