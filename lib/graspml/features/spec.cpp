#include "graspml/features/spec.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <set>

#include "graspml/features/extractors.hpp"
#include "graspml/features/feature_table.hpp"
#include "graspml/util/config.hpp"
#include "graspml/util/error.hpp"
#include "graspml/util/parallel.hpp"

namespace graspml::features {
using nlohmann::json;

const std::vector<std::string>& representation_names() {
  static const std::vector<std::string> names = {"raw", "pca", "moments", "histogram", "partition", "lbp", "rowcol"};
  return names;
}

std::string canonical_representation(const std::string& name) {
  std::string n;
  for (char c : name) n += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  static const std::vector<std::pair<std::string, std::string>> aliases = {
      {"raw", "raw"},           {"taxels", "raw"},         {"pca", "pca"},
      {"moments", "moments"},   {"moment", "moments"},     {"histogram", "histogram"},
      {"hist", "histogram"},    {"partition", "partition"}, {"part", "partition"},
      {"partitioning", "partition"}, {"lbp", "lbp"},      {"rowcol", "rowcol"},
      {"rc", "rowcol"},         {"r&c", "rowcol"},         {"sums", "rowcol"},
      {"rowcolsums", "rowcol"}, {"row_col", "rowcol"}};
  for (const auto& [a, c] : aliases)
    if (n == a) return c;
  std::vector<std::string> cands;
  for (const auto& [a, c] : aliases) cands.push_back(a);
  const std::string hint = util::did_you_mean(n, cands);
  std::string list;
  for (const auto& r : representation_names()) list += (list.empty() ? "" : ", ") + r;
  throw UsageError("unknown feature representation '" + name + "'" +
                   (hint.empty() ? "" : " (did you mean '" + canonical_representation(hint) + "'?)") +
                   "; known: " + list);
}

// ---------------------------------------------------------------- samples

SampleSelection SampleSelection::parse(const std::string& text) {
  std::string t;
  for (char c : text) t += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  SampleSelection s;
  if (t == "last") return s;
  if (t == "first_last" || t == "first-last" || t == "firstlast" || t == "first+last") {
    s.mode = SampleMode::FirstLast;
    return s;
  }
  if (t == "all") {
    s.mode = SampleMode::All;
    return s;
  }
  for (const char* prefix : {"every:", "every-", "every="}) {
    if (t.rfind(prefix, 0) == 0) {
      const std::string num = t.substr(std::string(prefix).size());
      std::size_t used = 0;
      int k = 0;
      try {
        k = std::stoi(num, &used);
      } catch (const std::exception&) {
        used = 0;
      }
      if (used != num.size() || num.empty() || k < 1)
        throw UsageError("sample selection '" + text + "': every:K needs an integer K >= 1");
      s.mode = SampleMode::Every;
      s.k = k;
      return s;
    }
  }
  throw UsageError("unknown sample selection '" + text + "'; use last, first_last, all or every:K");
}

std::string SampleSelection::to_string() const {
  switch (mode) {
    case SampleMode::Last: return "last";
    case SampleMode::FirstLast: return "first_last";
    case SampleMode::All: return "all";
    case SampleMode::Every: return "every:" + std::to_string(k);
  }
  return "last";
}

std::vector<SampleRef> select_samples(const data::GraspSequence& seq, const SampleSelection& sel) {
  const auto T = static_cast<std::int32_t>(seq.length());
  const auto lab = static_cast<std::int8_t>(seq.label);
  std::vector<SampleRef> out;
  if (T == 0) return out;
  switch (sel.mode) {
    case SampleMode::Last: out.push_back({T - 1, lab}); break;
    case SampleMode::FirstLast:
      if (T > 1) out.push_back({0, static_cast<std::int8_t>(data::Label::Unstable)});
      out.push_back({T - 1, lab});
      break;
    case SampleMode::All:
      for (std::int32_t t = 0; t < T; ++t) out.push_back({t, lab});
      break;
    case SampleMode::Every:
      for (std::int32_t t = 0; t < T; t += sel.k) out.push_back({t, lab});
      break;
  }
  return out;
}

// ---------------------------------------------------------------- spec

namespace {

void check_keys(const json& j, const std::vector<std::string>& allowed, const std::string& ctx) {
  for (auto it = j.begin(); it != j.end(); ++it) {
    if (!it.key().empty() && it.key()[0] == '_') continue;  // comments
    if (std::find(allowed.begin(), allowed.end(), it.key()) != allowed.end()) continue;
    const std::string hint = util::did_you_mean(it.key(), allowed);
    throw UsageError("features spec: unknown key '" + ctx + it.key() + "'" +
                     (hint.empty() ? "" : " (did you mean '" + ctx + hint + "'?)"));
  }
}

template <class T>
T get(const json& j, const char* key, const std::string& ctx, T fallback) {
  if (!j.contains(key)) return fallback;
  try {
    return j.at(key).get<T>();
  } catch (const json::exception&) {
    throw UsageError("features spec: '" + ctx + key + "' has the wrong type (" + j.at(key).type_name() + ")");
  }
}

const json& section(const json& j, const char* key) {
  static const json empty = json::object();
  if (!j.contains(key)) return empty;
  if (!j[key].is_object()) throw UsageError(std::string("features spec: '") + key + "' must be an object");
  return j[key];
}

}  // namespace

json ExtractSpec::default_json() { return util::load_json_file(util::config_path("features.json")); }

ExtractSpec ExtractSpec::from_json(const json& j) {
  if (!j.is_object()) throw UsageError("features spec must be a JSON object");
  check_keys(j, {"version", "representations", "joints", "sensors", "samples", "histogram", "partition", "lbp", "pca",
                 "normalise", "per_feature_rate", "compensation"},
             "");  // per_feature_rate: options of `extract --per-feature-rate`, not part of the spec
  const int version = get<int>(j, "version", "", kSpecVersion);
  if (version < 1 || version > kSpecVersion)
    throw FormatError("features spec", "version " + std::to_string(version) + " is newer than this tool (" +
                                           std::to_string(kSpecVersion) + ")");
  ExtractSpec s;
  if (j.contains("representations")) {
    std::vector<std::string> reps;
    if (j["representations"].is_string()) {
      std::string list = j["representations"].get<std::string>(), item;
      for (std::size_t i = 0; i <= list.size(); ++i) {
        if (i == list.size() || list[i] == ',') {
          if (!item.empty()) reps.push_back(item);
          item.clear();
        } else if (!std::isspace(static_cast<unsigned char>(list[i]))) {
          item += list[i];
        }
      }
    } else {
      reps = get<std::vector<std::string>>(j, "representations", "", {});
    }
    for (const auto& r : reps) {
      const std::string c = canonical_representation(r);
      if (std::find(s.representations.begin(), s.representations.end(), c) != s.representations.end())
        throw UsageError("feature representation '" + c + "' is requested twice");
      s.representations.push_back(c);
    }
  }
  s.joints = get<bool>(j, "joints", "", true);
  s.sensors = get<std::vector<std::string>>(j, "sensors", "", {});
  if (j.contains("samples")) {
    const json& js = j["samples"];
    if (js.is_string()) {
      s.samples = SampleSelection::parse(js.get<std::string>());
    } else if (js.is_object()) {
      check_keys(js, {"mode", "k"}, "samples.");
      std::string mode = get<std::string>(js, "mode", "samples.", "last");
      const int k = get<int>(js, "k", "samples.", 1);
      if (mode == "every" || mode == "every_k") mode = "every:" + std::to_string(k);
      s.samples = SampleSelection::parse(mode);
    } else {
      throw UsageError("features spec: 'samples' must be a string or an object");
    }
  }
  const json& h = section(j, "histogram");
  check_keys(h, {"bins", "full_scale"}, "histogram.");
  s.hist_bins = get<int>(h, "bins", "histogram.", 10);
  s.hist_full_scale = get<double>(h, "full_scale", "histogram.", 0.0);
  const json& p = section(j, "partition");
  check_keys(p, {"rows", "cols"}, "partition.");
  s.part_rows = get<int>(p, "rows", "partition.", 2);
  s.part_cols = get<int>(p, "cols", "partition.", 2);
  const json& l = section(j, "lbp");
  check_keys(l, {"points", "radius"}, "lbp.");
  s.lbp_points = get<int>(l, "points", "lbp.", 8);
  s.lbp_radius = get<double>(l, "radius", "lbp.", 1.0);
  const json& pc = section(j, "pca");
  check_keys(pc, {"components", "variance"}, "pca.");
  const int comps = get<int>(pc, "components", "pca.", 60);
  const double var = get<double>(pc, "variance", "pca.", 0.0);
  // A variance fraction, when given, takes precedence over the count.
  s.pca = var > 0 ? PcaSize::fraction(var) : PcaSize::count(comps);
  if (j.contains("normalise")) s.normalise = j["normalise"];
  if (j.contains("compensation")) s.compensation = Compensation::from_json(j["compensation"]);
  if (s.hist_bins < 1) throw UsageError("histogram.bins must be >= 1, got " + std::to_string(s.hist_bins));
  if (!(s.hist_full_scale >= 0)) throw UsageError("histogram.full_scale must be >= 0 (0 = from the hand spec)");
  if (s.part_rows < 1 || s.part_cols < 1) throw UsageError("partition.rows and partition.cols must be >= 1");
  if (s.pca.variance_fraction > 1) throw UsageError("pca.variance must be in (0, 1], got " + std::to_string(var));
  if (s.pca.variance_fraction <= 0 && s.pca.components < 1)
    throw UsageError("pca.components must be >= 1, got " + std::to_string(comps));
  if (s.lbp_points < 1 || s.lbp_points > 32) throw UsageError("lbp.points must be in 1..32");
  if (!(s.lbp_radius > 0)) throw UsageError("lbp.radius must be > 0");
  return s;
}

json ExtractSpec::to_json() const {
  json j;
  j["version"] = kSpecVersion;
  j["representations"] = representations;
  j["joints"] = joints;
  j["sensors"] = sensors;
  j["samples"] = {{"mode", samples.mode == SampleMode::Every ? "every" : samples.to_string()}, {"k", samples.k}};
  j["histogram"] = {{"bins", hist_bins}, {"full_scale", hist_full_scale}};
  j["partition"] = {{"rows", part_rows}, {"cols", part_cols}};
  j["lbp"] = {{"points", lbp_points}, {"radius", lbp_radius}};
  j["pca"] = {{"components", pca.components}, {"variance", pca.variance_fraction}};
  j["normalise"] = normalise;
  if (compensation.any()) j["compensation"] = compensation.to_json();
  return j;
}

bool ExtractSpec::uses(const std::string& r) const {
  return std::find(representations.begin(), representations.end(), r) != representations.end();
}

std::vector<std::size_t> ExtractSpec::sensor_indices(const data::HandSpec& hand) const {
  std::vector<std::size_t> idx;
  if (sensors.empty()) {
    for (std::size_t s = 0; s < hand.sensors.size(); ++s) idx.push_back(s);
    return idx;
  }
  std::set<std::size_t> chosen;
  for (const auto& n : sensors) {
    auto i = hand.sensor_index(n);
    if (!i) {
      const std::string hint = util::did_you_mean(n, hand.sensor_names());
      throw UsageError("hand '" + hand.name + "' has no sensor '" + n + "'" +
                       (hint.empty() ? "" : " (did you mean '" + hint + "'?)"));
    }
    chosen.insert(*i);
  }
  return {chosen.begin(), chosen.end()};  // hand-spec order
}

void ExtractSpec::validate(const data::HandSpec& hand) const {
  const auto idx = sensor_indices(hand);
  if (representations.empty() && !(joints && !hand.joints.empty()))
    throw UsageError("the features request gives no columns: no representation and no joints");
  if (!representations.empty() && idx.empty())
    throw UsageError("hand '" + hand.name + "' has no tactile sensors for the requested representations");
  for (std::size_t s : idx) {
    const auto& sen = hand.sensors[s];
    const std::string dims = std::to_string(sen.rows) + "x" + std::to_string(sen.cols);
    if (uses("lbp")) {
      const int need = 2 * static_cast<int>(std::ceil(lbp_radius)) + 1;
      if (sen.rows < need || sen.cols < need)
        throw UsageError("lbp (P=" + std::to_string(lbp_points) + ", R=" + std::to_string(lbp_radius).substr(0, 4) +
                         ") needs sensors of at least " + std::to_string(need) + "x" + std::to_string(need) +
                         " taxels; sensor '" + sen.name + "' of hand '" + hand.name + "' is " + dims +
                         " (leave it out with --sensors)");
    }
    if (uses("partition") && (sen.rows < part_rows || sen.cols < part_cols))
      throw UsageError("partition grid " + std::to_string(part_rows) + "x" + std::to_string(part_cols) +
                       " does not fit sensor '" + sen.name + "' of hand '" + hand.name + "' (" + dims + " taxels)");
    if (uses("histogram") && !(hist_full_scale > 0) && !(sen.full_scale > 0))
      throw UsageError("histogram needs the full scale of sensor '" + sen.name + "', but hand spec '" + hand.name +
                       "' gives none; add full_scale to the hand spec or pass --set histogram.full_scale=VALUE");
  }
  if (uses("pca")) {
    long taxels = 0;
    for (std::size_t s : idx) taxels += hand.sensors[s].taxel_count();
    if (pca.variance_fraction <= 0 && pca.components > taxels)
      throw UsageError("pca: " + std::to_string(pca.components) + " components requested but the selected sensors of hand '" +
                       hand.name + "' have only " + std::to_string(taxels) +
                       " taxels (dimensions); use --set pca.components=N with N <= " + std::to_string(taxels));
  }
}

std::vector<std::string> ExtractSpec::feature_names(const data::HandSpec& hand) const {
  std::vector<std::string> names;
  const auto idx = sensor_indices(hand);
  for (const auto& rep : representations) {
    if (rep == "lbp") {
      const int bins = lbp_points * (lbp_points - 1) + 3;
      for (int b = 0; b < bins; ++b) names.push_back("lbp/hand/b" + std::string(b < 10 ? "0" : "") + std::to_string(b));
      continue;
    }
    for (std::size_t s : idx) {
      const auto& sen = hand.sensors[s];
      const std::string pre = rep + "/" + sen.name + "/";
      if (rep == "raw" || rep == "pca") {
        for (int r = 0; r < sen.rows; ++r)
          for (int c = 0; c < sen.cols; ++c) names.push_back(pre + "r" + std::to_string(r) + "c" + std::to_string(c));
      } else if (rep == "moments") {
        for (const char* m : moment_names()) names.push_back(pre + m);
      } else if (rep == "histogram") {
        for (int b = 0; b < hist_bins; ++b) names.push_back(pre + "b" + std::to_string(b));
      } else if (rep == "partition") {
        for (int r = 0; r < part_rows; ++r)
          for (int c = 0; c < part_cols; ++c) names.push_back(pre + "p" + std::to_string(r) + std::to_string(c));
      } else if (rep == "rowcol") {
        for (int r = 0; r < sen.rows; ++r) names.push_back(pre + "r" + std::to_string(r));
        for (int c = 0; c < sen.cols; ++c) names.push_back(pre + "c" + std::to_string(c));
      }
    }
  }
  if (joints)
    for (const auto& jt : hand.joints) names.push_back("joints/" + jt.name);
  return names;
}

// ---------------------------------------------------------------- extraction

Extractor::Extractor(const data::HandSpec& hand, const ExtractSpec& spec)
    : hand_(hand), spec_(spec), sensors_(spec.sensor_indices(hand)), names_(spec.feature_names(hand)), size_(names_.size()) {
  if (spec_.uses("lbp")) {
    std::vector<std::pair<int, int>> sizes;
    for (std::size_t s : sensors_) sizes.emplace_back(hand.sensors[s].rows, hand.sensors[s].cols);
    lbp_.emplace(LbpOperator(spec_.lbp_points, spec_.lbp_radius), sizes);
  }
}

void Extractor::extract(const data::GraspSequence& seq, std::size_t t, float* out) const {
  extract(seq, t, out, nullptr);
}

void Extractor::extract(const data::GraspSequence& seq, std::size_t t, float* out, const BaselineTracker* baseline) const {
  float* p = out;
  // Drift compensation (tare, gain normalisation) changes the frames before
  // any representation sees them; sensors_[i] -> comp[i].
  const bool comp = spec_.compensation.frames();
  std::vector<std::vector<float>> cf;
  if (comp) compensate_frames(hand_, seq, t, sensors_, spec_.compensation, baseline, cf);
  auto frame_of = [&](std::size_t i) -> Frame {
    const std::size_t s = sensors_[i];
    if (!comp) return seq.frame(hand_, s, t);
    return Frame(cf[i].data(), hand_.sensors[s].rows, hand_.sensors[s].cols);
  };
  // Normalised images lie in [0, 1] (a share of the total): histogram over that.
  const bool unit_scale = spec_.compensation.normalise != GainNormalise::None;
  for (const auto& rep : spec_.representations) {
    if (rep == "lbp") {
      std::vector<Frame> frames;
      frames.reserve(sensors_.size());
      for (std::size_t i = 0; i < sensors_.size(); ++i) frames.push_back(frame_of(i));
      lbp_->histogram(frames, p);
      p += spec_.lbp_points * (spec_.lbp_points - 1) + 3;
      continue;
    }
    for (std::size_t i = 0; i < sensors_.size(); ++i) {
      const auto& sen = hand_.sensors[sensors_[i]];
      const Frame f = frame_of(i);
      if (rep == "raw" || rep == "pca") {
        std::copy(f.data(), f.data() + sen.taxel_count(), p);
        p += sen.taxel_count();
      } else if (rep == "moments") {
        moments(f, p);
        p += kMomentCount;
      } else if (rep == "histogram") {
        histogram(f, unit_scale ? 1.0 : spec_.hist_full_scale > 0 ? spec_.hist_full_scale : sen.full_scale, spec_.hist_bins, p);
        p += spec_.hist_bins;
      } else if (rep == "partition") {
        partition(f, spec_.part_rows, spec_.part_cols, p);
        p += spec_.part_rows * spec_.part_cols;
      } else if (rep == "rowcol") {
        row_col_sums(f, p);
        p += sen.rows + sen.cols;
      }
    }
  }
  if (spec_.joints) {
    const auto jv = seq.joint_vector(hand_.joints.size(), t);
    std::copy(jv.begin(), jv.end(), p);
  }
}

namespace {
void check_finite_sample(const data::HandSpec& hand, const ExtractSpec& spec, const std::vector<std::size_t>& sensors,
                         const data::GraspSequence& q, std::size_t t) {
  if (!spec.representations.empty())
    for (std::size_t s : sensors) {
      const std::size_t n = static_cast<std::size_t>(hand.sensors[s].taxel_count());
      const float* v = q.tactile[s].data() + t * n;
      for (std::size_t k = 0; k < n; ++k)
        if (!std::isfinite(v[k]))
          throw DataError("sequence '" + q.id + "' sample " + std::to_string(t),
                          "sensor '" + hand.sensors[s].name + "' taxel " + std::to_string(k) +
                              " is not finite (NaN or Inf); features would be undefined");
    }
  if (spec.joints) {
    const auto jv = q.joint_vector(hand.joints.size(), t);
    for (std::size_t j = 0; j < jv.size(); ++j)
      if (!std::isfinite(jv[j]))
        throw DataError("sequence '" + q.id + "' sample " + std::to_string(t),
                        "joint '" + hand.joints[j].name + "' is not finite (NaN or Inf)");
  }
}
}  // namespace

FeatureTable extract_features(const data::HandSpec& hand, const std::vector<data::GraspSequence>& seqs,
                              const ExtractSpec& spec, int threads, std::int64_t first_sequence_index) {
  spec.validate(hand);
  const Extractor ex(hand, spec);
  const std::vector<std::size_t> sensor_idx = spec.sensor_indices(hand);
  // Rows of each sequence first (cheap), so that workers write disjoint rows.
  std::vector<std::vector<SampleRef>> picks(seqs.size());
  std::vector<std::size_t> row0(seqs.size() + 1, 0);
  for (std::size_t i = 0; i < seqs.size(); ++i) {
    const auto& q = seqs[i];
    if (q.tactile.size() != hand.sensors.size() || q.joints.size() != q.length() * hand.joints.size())
      throw DataError("sequence '" + q.id + "'", "does not match hand '" + hand.name + "' (sensor or joint count)");
    for (std::size_t s = 0; s < hand.sensors.size(); ++s)
      if (q.tactile[s].size() != q.length() * static_cast<std::size_t>(hand.sensors[s].taxel_count()))
        throw DataError("sequence '" + q.id + "'", "sensor '" + hand.sensors[s].name + "' has the wrong number of taxel values");
    picks[i] = select_samples(q, spec.samples);
    row0[i + 1] = row0[i] + picks[i].size();
  }
  FeatureTable t;
  t.hand = hand;
  t.spec = spec.to_json();
  t.feature_names = ex.names();
  const std::size_t n = row0.back();
  t.X.resize(static_cast<Eigen::Index>(n), static_cast<Eigen::Index>(ex.size()));
  t.label.resize(n);
  t.sequence.resize(n);
  t.sequence_id.resize(n);
  t.time_index.resize(n);
  for (const char* g : {"object", "object_class", "strategy", "session"}) t.groups[g].resize(n);
  auto& g_obj = t.groups["object"];
  auto& g_cls = t.groups["object_class"];
  auto& g_str = t.groups["strategy"];
  auto& g_ses = t.groups["session"];

  // Blocks of sequences per task keep the scheduling overhead small.
  constexpr std::size_t kBlock = 64;
  util::parallel_for(
      (seqs.size() + kBlock - 1) / kBlock,
      [&](std::size_t b) {
        for (std::size_t i = b * kBlock; i < std::min(seqs.size(), (b + 1) * kBlock); ++i) {
          const auto& q = seqs[i];
          for (std::size_t k = 0; k < picks[i].size(); ++k) {
            const std::size_t row = row0[i] + k;
            float* out = t.X.data() + row * ex.size();
            // Histogram and LBP counts stay finite when a taxel is NaN, so check the
            // inputs themselves: NaN never reaches X silently.
            check_finite_sample(hand, spec, sensor_idx, q, static_cast<std::size_t>(picks[i][k].t));
            ex.extract(q, static_cast<std::size_t>(picks[i][k].t), out);
            for (std::size_t c = 0; c < ex.size(); ++c)
              if (!std::isfinite(out[c]))
                throw DataError("sequence '" + q.id + "' sample " + std::to_string(picks[i][k].t),
                                "feature '" + ex.names()[c] + "' is not finite (NaN or Inf in the raw data?)");
            t.label[row] = picks[i][k].label;
            t.sequence[row] = first_sequence_index + static_cast<std::int64_t>(i);
            t.sequence_id[row] = q.id;
            t.time_index[row] = picks[i][k].t;
            g_obj[row] = q.object;
            g_cls[row] = q.object_class;
            g_str[row] = q.strategy;
            g_ses[row] = q.session;
          }
        }
      },
      threads);
  return t;
}

FeatureTable extract_features(const data::HandSpec& hand, const std::vector<data::GraspSequence>& seqs,
                              const nlohmann::json& spec) {
  return extract_features(hand, seqs, ExtractSpec::from_json(spec), 0);
}

}  // namespace graspml::features
