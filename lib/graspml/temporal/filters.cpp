#include "graspml/temporal/filters.hpp"

#include <cctype>
#include <cmath>

#include "graspml/util/config.hpp"
#include "graspml/util/error.hpp"

namespace graspml::temporal {

namespace {
std::string lower(std::string s) {
  for (auto& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}
}  // namespace

FilterKind parse_filter_kind(const std::string& name) {
  const std::string n = lower(name);
  if (n == "none" || n == "no" || n == "no-filter" || n == "raw") return FilterKind::None;
  if (n == "mean" || n == "moving-average" || n == "window") return FilterKind::Mean;
  if (n == "exponential" || n == "exp" || n == "ema") return FilterKind::Exponential;
  const std::string hint = util::did_you_mean(n, {"none", "mean", "exponential"});
  throw UsageError("unknown filter '" + name + "' (expected none, mean or exponential" +
                   (hint.empty() ? "" : "; did you mean '" + hint + "'?") + ")");
}

std::string filter_name(FilterKind k) {
  switch (k) {
    case FilterKind::None: return "none";
    case FilterKind::Mean: return "mean";
    case FilterKind::Exponential: return "exponential";
  }
  return "?";
}

FilterInput parse_filter_input(const std::string& name) {
  const std::string n = lower(name);
  if (n == "label" || n == "binary") return FilterInput::Label;
  if (n == "probability" || n == "prob") return FilterInput::Probability;
  throw UsageError("filters.input must be 'label' (the thesis: 0/1 classifier outputs) or 'probability', not '" + name +
                   "'");
}

void FilterParams::validate() const {
  if (kind == FilterKind::Mean && window < 1)
    throw UsageError("mean filter window must be >= 1 (got " + std::to_string(window) + ")");
  if (kind == FilterKind::Exponential && !(alpha > 0 && alpha <= 1))
    throw UsageError("exponential filter alpha must be in (0, 1] (got " + std::to_string(alpha) + ")");
  if (kind == FilterKind::Exponential && !std::isfinite(initial))
    throw UsageError("exponential filter initial value must be finite");
  if (!std::isfinite(threshold)) throw UsageError("filter threshold must be finite");
}

nlohmann::json FilterParams::to_json() const {
  nlohmann::json j = {{"filter", filter_name(kind)}, {"threshold", threshold}};
  if (kind == FilterKind::Mean) j["window"] = window;
  if (kind == FilterKind::Exponential) {
    j["alpha"] = alpha;
    j["initial"] = initial;
  }
  return j;
}

FilterParams FilterParams::from_config(const nlohmann::json& filters, FilterKind kind) {
  FilterParams p;
  p.kind = kind;
  const std::string key = filter_name(kind);
  if (!filters.contains(key) || !filters[key].is_object())
    throw UsageError("configs/temporal.json: filters." + key + " is missing");
  const auto& f = filters[key];
  try {
    p.threshold = f.at("threshold").get<double>();
    if (kind == FilterKind::Mean) p.window = f.at("window").get<int>();
    if (kind == FilterKind::Exponential) {
      p.alpha = f.at("alpha").get<double>();
      p.initial = f.value("initial", 0.0);
    }
  } catch (const nlohmann::json::exception& e) {
    throw UsageError("configs/temporal.json: filters." + key + ": " + e.what());
  }
  p.validate();
  return p;
}

OnlineFilter::OnlineFilter(const FilterParams& p) : p_(p) {
  p_.validate();
  if (p_.kind == FilterKind::Mean) ring_.assign(static_cast<std::size_t>(p_.window), 0.0);
  reset();
}

void OnlineFilter::reset() {
  y_ = p_.kind == FilterKind::Exponential ? p_.initial : 0.0;
  std::fill(ring_.begin(), ring_.end(), 0.0);
  pos_ = 0;
  since_resum_ = 0;
  sum_ = 0;
}

double OnlineFilter::push(double x) {
  switch (p_.kind) {
    case FilterKind::None:
      y_ = x;
      break;
    case FilterKind::Exponential:
      y_ = (1.0 - p_.alpha) * y_ + p_.alpha * x;  // eq. 4.3
      break;
    case FilterKind::Mean: {
      sum_ += x - ring_[pos_];
      ring_[pos_] = x;
      pos_ = (pos_ + 1) % ring_.size();
      if (++since_resum_ >= ring_.size()) {  // exact sum once per window: no drift over long grasps
        since_resum_ = 0;
        double s = 0;
        for (double v : ring_) s += v;
        sum_ = s;
      }
      y_ = sum_ / static_cast<double>(ring_.size());
      break;
    }
  }
  return y_;
}

std::vector<double> filter_sequence(const std::vector<double>& x, const FilterParams& p) {
  OnlineFilter f(p);
  std::vector<double> y(x.size());
  for (std::size_t t = 0; t < x.size(); ++t) y[t] = f.push(x[t]);
  return y;
}

Decision decide(const std::vector<double>& x, const FilterParams& p, std::vector<double>* filtered) {
  OnlineFilter f(p);
  Decision d;
  d.length = x.size();
  if (filtered) filtered->resize(x.size());
  for (std::size_t t = 0; t < x.size(); ++t) {
    const double y = f.push(x[t]);
    if (filtered) (*filtered)[t] = y;
    if (d.label == 0 && y >= p.threshold) {
      d.label = 1;
      d.time = static_cast<std::int64_t>(t);
      if (!filtered) break;  // the decision is final: the grasp can stop here
    }
  }
  return d;
}

Decision decide(const std::vector<double>& x, const FilterParams& p) { return decide(x, p, nullptr); }

nlohmann::json load_temporal_config(const std::vector<std::string>& sets) {
  nlohmann::json cfg = util::load_json_file(util::config_path("temporal.json"));
  util::apply_overrides(cfg, sets);
  return cfg;
}

}  // namespace graspml::temporal
