#include "graspml/features/compensation.hpp"

#include <algorithm>
#include <cmath>
#include <optional>

#include "graspml/util/config.hpp"
#include "graspml/util/error.hpp"

namespace graspml::features {
using nlohmann::json;

namespace {

template <class T>
T get(const json& j, const char* key, const std::string& ctx, T fallback) {
  if (!j.contains(key)) return fallback;
  try {
    return j.at(key).get<T>();
  } catch (const json::exception&) {
    throw UsageError("features spec: '" + ctx + key + "' has the wrong type (" + j.at(key).type_name() + ")");
  }
}

void check_keys(const json& j, const std::vector<std::string>& allowed, const std::string& ctx) {
  for (auto it = j.begin(); it != j.end(); ++it) {
    if (!it.key().empty() && it.key()[0] == '_') continue;
    if (std::find(allowed.begin(), allowed.end(), it.key()) != allowed.end()) continue;
    const std::string hint = util::did_you_mean(it.key(), allowed);
    throw UsageError("features spec: unknown key '" + ctx + it.key() + "'" +
                     (hint.empty() ? "" : " (did you mean '" + ctx + hint + "'?)"));
  }
}

double scale_of(const data::TactileSensorSpec& s) { return s.full_scale > 0 ? s.full_scale : 1.0; }

}  // namespace

// ---------------------------------------------------------------- settings

ContactParams ContactParams::from_json(const json& j, const std::string& ctx) {
  if (!j.is_object()) throw UsageError("features spec: '" + ctx + "' must be an object");
  check_keys(j, {"threshold", "max_samples"}, ctx + ".");
  ContactParams p;
  p.threshold = get<double>(j, "threshold", ctx + ".", p.threshold);
  p.max_samples = get<int>(j, "max_samples", ctx + ".", p.max_samples);
  if (!(p.threshold > 0) || !std::isfinite(p.threshold))
    throw UsageError(ctx + ".threshold must be > 0 (a fraction of the sensor's full scale)");
  if (p.max_samples < 1) throw UsageError(ctx + ".max_samples must be >= 1");
  return p;
}

json ContactParams::to_json() const { return {{"threshold", threshold}, {"max_samples", max_samples}}; }

GainNormalise parse_gain_normalise(const std::string& s) {
  if (s == "none") return GainNormalise::None;
  if (s == "sensor") return GainNormalise::Sensor;
  if (s == "hand") return GainNormalise::Hand;
  throw UsageError("compensation.normalise '" + s + "': expected none, sensor or hand");
}

std::string to_string(GainNormalise g) {
  switch (g) {
    case GainNormalise::None: return "none";
    case GainNormalise::Sensor: return "sensor";
    case GainNormalise::Hand: return "hand";
  }
  return "none";
}

Compensation Compensation::from_json(const json& j) {
  Compensation c;
  if (j.is_null()) return c;
  if (!j.is_object()) throw UsageError("features spec: 'compensation' must be an object");
  check_keys(j, {"baseline", "normalise", "session_standardize", "contact", "min_total"}, "compensation.");
  c.baseline = get<bool>(j, "baseline", "compensation.", false);
  c.normalise = parse_gain_normalise(get<std::string>(j, "normalise", "compensation.", "none"));
  c.session_standardize = get<bool>(j, "session_standardize", "compensation.", false);
  if (j.contains("contact")) c.contact = ContactParams::from_json(j["contact"], "compensation.contact");
  c.min_total = get<double>(j, "min_total", "compensation.", c.min_total);
  if (!(c.min_total >= 0) || !std::isfinite(c.min_total)) throw UsageError("compensation.min_total must be >= 0");
  return c;
}

json Compensation::to_json() const {
  return {{"baseline", baseline},
          {"normalise", to_string(normalise)},
          {"session_standardize", session_standardize},
          {"contact", contact.to_json()},
          {"min_total", min_total}};
}

Compensation Compensation::parse_list(const std::string& text, Compensation base) {
  base.baseline = false;
  base.normalise = GainNormalise::None;
  base.session_standardize = false;
  std::string item;
  for (std::size_t i = 0; i <= text.size(); ++i) {
    if (i < text.size() && text[i] != '+') {
      if (text[i] != ' ') item += text[i];
      continue;
    }
    if (item == "none" || item.empty()) {
    } else if (item == "baseline" || item == "tare") {
      base.baseline = true;
    } else if (item == "robust" || item == "robust-hand") {
      base.normalise = GainNormalise::Hand;
    } else if (item == "robust-sensor") {
      base.normalise = GainNormalise::Sensor;
    } else if (item == "session") {
      base.session_standardize = true;
    } else {
      const std::string hint = util::did_you_mean(item, {"none", "baseline", "robust", "robust-sensor", "session"});
      throw UsageError("unknown compensation '" + item + "'" + (hint.empty() ? "" : " (did you mean '" + hint + "'?)") +
                       "; known: none, baseline, robust, robust-sensor, session (combine with +)");
    }
    item.clear();
  }
  return base;
}

std::string Compensation::name() const {
  std::string n;
  auto add = [&](const char* s) { n += (n.empty() ? "" : "+") + std::string(s); };
  if (baseline) add("baseline");
  if (normalise == GainNormalise::Hand) add("robust");
  if (normalise == GainNormalise::Sensor) add("robust-sensor");
  if (session_standardize) add("session");
  return n.empty() ? "none" : n;
}

// ---------------------------------------------------------------- baseline

BaselineTracker::BaselineTracker(const data::HandSpec& hand, ContactParams p) : hand_(hand), p_(p) { reset(); }

void BaselineTracker::reset() {
  sum_.assign(hand_.sensors.size(), {});
  mean_.assign(hand_.sensors.size(), {});
  first_.assign(hand_.sensors.size(), {});
  for (std::size_t s = 0; s < hand_.sensors.size(); ++s) {
    const auto n = static_cast<std::size_t>(hand_.sensors[s].taxel_count());
    sum_[s].assign(n, 0.0);
    mean_[s].assign(n, 0.0);
    first_[s].assign(n, 0.0);
  }
  n_ = seen_ = 0;
  contact_ = false;
}

void BaselineTracker::push(const std::vector<const float*>& frames) {
  const std::size_t t = seen_++;
  if (contact_ || n_ >= static_cast<std::size_t>(p_.max_samples)) return;
  if (t == 0) {
    for (std::size_t s = 0; s < sum_.size(); ++s)
      for (std::size_t k = 0; k < sum_[s].size(); ++k) first_[s][k] = frames[s][k];
  } else {
    // Contact: some taxel rose by more than threshold x full scale over sample 0.
    for (std::size_t s = 0; s < sum_.size() && !contact_; ++s) {
      const double thr = p_.threshold * scale_of(hand_.sensors[s]);
      for (std::size_t k = 0; k < sum_[s].size(); ++k)
        if (static_cast<double>(frames[s][k]) - first_[s][k] > thr) {
          contact_ = true;
          break;
        }
    }
    if (contact_) return;
  }
  ++n_;
  for (std::size_t s = 0; s < sum_.size(); ++s)
    for (std::size_t k = 0; k < sum_[s].size(); ++k) {
      sum_[s][k] += static_cast<double>(frames[s][k]);
      mean_[s][k] = sum_[s][k] / static_cast<double>(n_);
    }
}

namespace {
std::vector<const float*> frames_at(const data::HandSpec& hand, const data::GraspSequence& seq, std::size_t t) {
  std::vector<const float*> f(hand.sensors.size());
  for (std::size_t s = 0; s < f.size(); ++s)
    f[s] = seq.tactile[s].data() + t * static_cast<std::size_t>(hand.sensors[s].taxel_count());
  return f;
}
}  // namespace

BaselineTracker baseline_at(const data::HandSpec& hand, const data::GraspSequence& seq, std::size_t t,
                            const ContactParams& p) {
  BaselineTracker b(hand, p);
  const std::size_t last = std::min({t, seq.length() ? seq.length() - 1 : 0, static_cast<std::size_t>(p.max_samples)});
  for (std::size_t u = 0; u <= last && u < seq.length(); ++u) {
    b.push(frames_at(hand, seq, u));
    if (b.contact()) break;
  }
  return b;
}

std::size_t contact_index(const data::HandSpec& hand, const data::GraspSequence& seq, const ContactParams& p) {
  const std::size_t T = seq.length();
  if (T == 0) return 0;
  std::vector<const float*> f0 = frames_at(hand, seq, 0);
  for (std::size_t t = 1; t < T; ++t) {
    const auto f = frames_at(hand, seq, t);
    for (std::size_t s = 0; s < f.size(); ++s) {
      const double thr = p.threshold * scale_of(hand.sensors[s]);
      for (int k = 0; k < hand.sensors[s].taxel_count(); ++k)
        if (static_cast<double>(f[s][k]) - static_cast<double>(f0[s][k]) > thr) return t;
    }
  }
  return T;
}

void compensate_frames(const data::HandSpec& hand, const data::GraspSequence& seq, std::size_t t,
                       const std::vector<std::size_t>& sensors, const Compensation& c, const BaselineTracker* baseline,
                       std::vector<std::vector<float>>& out) {
  out.resize(sensors.size());
  std::optional<BaselineTracker> own;
  if (c.baseline && !baseline) {
    own.emplace(baseline_at(hand, seq, t, c.contact));
    baseline = &*own;
  }
  const auto raw = frames_at(hand, seq, t);
  std::vector<double> totals(sensors.size(), 0.0);
  std::vector<std::vector<double>> v(sensors.size());
  for (std::size_t i = 0; i < sensors.size(); ++i) {
    const std::size_t s = sensors[i];
    const auto n = static_cast<std::size_t>(hand.sensors[s].taxel_count());
    v[i].resize(n);
    for (std::size_t k = 0; k < n; ++k) {
      double x = static_cast<double>(raw[s][k]);
      if (c.baseline) x -= baseline->baseline()[s][k];
      v[i][k] = x;
      totals[i] += x;
    }
  }
  double hand_total = 0;
  for (double x : totals) hand_total += x;
  for (std::size_t i = 0; i < sensors.size(); ++i) {
    out[i].resize(v[i].size());
    double div = 1;
    bool zero = false;
    if (c.normalise == GainNormalise::Sensor) div = totals[i];
    if (c.normalise == GainNormalise::Hand) div = hand_total;
    if (c.normalise != GainNormalise::None && !(div > c.min_total)) zero = true;
    for (std::size_t k = 0; k < v[i].size(); ++k) out[i][k] = zero ? 0.f : static_cast<float>(v[i][k] / div);
  }
}

// ---------------------------------------------------------------- session standardizer

void SessionStandardizer::fit(const FeatureMatrix& X, const std::vector<std::string>& names,
                              const std::vector<std::string>& session) {
  if (static_cast<std::size_t>(X.cols()) != names.size())
    throw DataError("session standardizer", "has " + std::to_string(names.size()) + " column names for " +
                                                std::to_string(X.cols()) + " columns");
  if (static_cast<std::size_t>(X.rows()) != session.size())
    throw DataError("session standardizer", "needs one session name per row (" + std::to_string(session.size()) +
                                                " for " + std::to_string(X.rows()) + " rows)");
  cols_.clear();
  stats_.clear();
  width_ = static_cast<int>(X.cols());
  for (std::size_t j = 0; j < names.size(); ++j)
    if (names[j].rfind("joints/", 0) != 0) cols_.push_back(static_cast<int>(j));
  std::map<std::string, std::vector<Eigen::Index>> rows;
  for (std::size_t r = 0; r < session.size(); ++r) rows[session[r]].push_back(static_cast<Eigen::Index>(r));
  for (const auto& [name, rs] : rows) {
    Stats st;
    st.rows = rs.size();
    st.mean.assign(cols_.size(), 0.0);
    st.scale.assign(cols_.size(), 1.0);
    for (std::size_t i = 0; i < cols_.size(); ++i) {
      double m = 0;
      for (auto r : rs) {
        const double x = X(r, cols_[i]);
        if (!std::isfinite(x))
          throw DataError("session standardizer", "row " + std::to_string(r) + " column " + names[cols_[i]] +
                                                      " is not finite");
        m += x;
      }
      m /= static_cast<double>(rs.size());
      double var = 0;
      for (auto r : rs) var += (X(r, cols_[i]) - m) * (X(r, cols_[i]) - m);
      const double sd = std::sqrt(var / static_cast<double>(rs.size()));
      st.mean[i] = m;
      // A constant column (as Standardizer) keeps scale 1: it maps to 0.
      st.scale[i] = sd > 1e-12 * std::max(1.0, std::abs(m)) ? sd : 1.0;
    }
    stats_[name] = std::move(st);
  }
}

FeatureMatrix SessionStandardizer::transform(const FeatureMatrix& X, const std::vector<std::string>& session) const {
  if (X.cols() != width_)
    throw DataError("session standardizer", "input has " + std::to_string(X.cols()) + " columns, fitted on " +
                                                std::to_string(width_));
  if (static_cast<std::size_t>(X.rows()) != session.size())
    throw DataError("session standardizer", "needs one session name per row");
  FeatureMatrix out = X;
  for (Eigen::Index r = 0; r < X.rows(); ++r) {
    auto it = stats_.find(session[r]);
    if (it == stats_.end())
      throw DataError("session standardizer", "session '" + session[r] +
                                                  "' was not fitted (per-session standardisation is transductive: "
                                                  "fit it on that session's unlabelled rows)");
    for (std::size_t i = 0; i < cols_.size(); ++i)
      out(r, cols_[i]) = static_cast<float>((static_cast<double>(X(r, cols_[i])) - it->second.mean[i]) / it->second.scale[i]);
  }
  return out;
}

FeatureMatrix SessionStandardizer::fit_transform(const FeatureMatrix& X, const std::vector<std::string>& names,
                                                 const std::vector<std::string>& session) {
  fit(X, names, session);
  return transform(X, session);
}

std::vector<std::string> SessionStandardizer::sessions() const {
  std::vector<std::string> s;
  for (const auto& [k, v] : stats_) s.push_back(k);
  return s;
}

json SessionStandardizer::to_json() const {
  json ses = json::object();
  for (const auto& [k, st] : stats_) ses[k] = {{"rows", st.rows}, {"mean", st.mean}, {"scale", st.scale}};
  return {{"type", "session_standardizer"}, {"version", 1}, {"transductive", true},
          {"width", width_}, {"columns", cols_}, {"sessions", ses}};
}

SessionStandardizer SessionStandardizer::from_json(const json& j) {
  if (!j.is_object() || !j.contains("type") || j["type"] != "session_standardizer")
    throw FormatError("session standardizer", "not a 'session_standardizer' stage");
  if (!j.contains("version") || !j["version"].is_number_integer() || j["version"].get<long long>() != 1)
    throw FormatError("session standardizer", "version is not 1 (this tool reads version 1)");
  SessionStandardizer s;
  try {
    s.width_ = j.at("width").get<int>();
    s.cols_ = j.at("columns").get<std::vector<int>>();
    for (auto it = j.at("sessions").begin(); it != j.at("sessions").end(); ++it) {
      Stats st;
      st.rows = it.value().at("rows").get<std::size_t>();
      st.mean = it.value().at("mean").get<std::vector<double>>();
      st.scale = it.value().at("scale").get<std::vector<double>>();
      if (st.mean.size() != s.cols_.size() || st.scale.size() != s.cols_.size())
        throw FormatError("session standardizer", "session '" + it.key() + "' has the wrong number of columns");
      for (double v : st.scale)
        if (!(v > 0)) throw FormatError("session standardizer", "non-positive scale in session '" + it.key() + "'");
      s.stats_[it.key()] = std::move(st);
    }
  } catch (const json::exception& e) {
    throw FormatError("session standardizer", std::string("malformed: ") + e.what());
  }
  for (int c : s.cols_)
    if (c < 0 || c >= s.width_) throw FormatError("session standardizer", "column index out of range");
  return s;
}

}  // namespace graspml::features
