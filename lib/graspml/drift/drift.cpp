#include "graspml/drift/drift.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <set>
#include <sstream>

#include "graspml/data/grasp_store.hpp"
#include "graspml/drift/stats.hpp"
#include "graspml/util/atomic_file.hpp"
#include "graspml/util/config.hpp"
#include "graspml/util/error.hpp"

namespace graspml::drift {
using nlohmann::json;
namespace fs = std::filesystem;

// ---------------------------------------------------------------- config

DriftConfig DriftConfig::load(const std::vector<std::string>& sets) {
  json j = util::load_json_file(util::config_path("drift.json"));
  util::apply_overrides(j, sets);
  DriftConfig c;
  if (j.contains("contact")) c.contact = features::ContactParams::from_json(j["contact"], "contact");
  try {
    c.alpha = j.value("alpha", c.alpha);
    if (j.contains("heatmap")) {
      c.cell_px = j["heatmap"].value("cell_px", c.cell_px);
      c.clip = j["heatmap"].value("clip", c.clip);
    }
  } catch (const json::exception& e) {
    throw UsageError(std::string("configs/drift.json: a value has the wrong type (") + e.what() + ")");
  }
  if (!(c.alpha > 0 && c.alpha < 1)) throw UsageError("drift: alpha must be in (0, 1)");
  if (c.cell_px < 2 || c.cell_px > 200) throw UsageError("drift: heatmap.cell_px must be in 2..200");
  if (!(c.clip > 0)) throw UsageError("drift: heatmap.clip must be > 0");
  return c;
}

json DriftConfig::to_json() const {
  return {{"contact", contact.to_json()}, {"alpha", alpha}, {"heatmap", {{"cell_px", cell_px}, {"clip", clip}}}};
}

// ---------------------------------------------------------------- measurement

namespace {

// Per sequence and taxel: baseline (a) and in-contact level (b, when in contact).
struct Summary {
  std::vector<std::vector<std::vector<double>>> base, cont;  // [sensor][taxel][sequence]
  std::size_t with_contact = 0;
};

Summary summarise(const data::HandSpec& hand, const std::vector<data::GraspSequence>& seqs,
                  const features::ContactParams& cp) {
  Summary s;
  s.base.resize(hand.sensors.size());
  s.cont.resize(hand.sensors.size());
  for (std::size_t k = 0; k < hand.sensors.size(); ++k) {
    s.base[k].resize(static_cast<std::size_t>(hand.sensors[k].taxel_count()));
    s.cont[k].resize(static_cast<std::size_t>(hand.sensors[k].taxel_count()));
  }
  for (const auto& q : seqs) {
    if (q.length() == 0) continue;
    const std::size_t c = features::contact_index(hand, q, cp);
    const features::BaselineTracker b = features::baseline_at(hand, q, q.length() - 1, cp);
    const bool touched = c < q.length();
    s.with_contact += touched;
    for (std::size_t k = 0; k < hand.sensors.size(); ++k) {
      const auto n = static_cast<std::size_t>(hand.sensors[k].taxel_count());
      for (std::size_t x = 0; x < n; ++x) {
        s.base[k][x].push_back(b.baseline()[k][x]);
        if (!touched) continue;
        double sum = 0;
        for (std::size_t t = c; t < q.length(); ++t) sum += q.tactile[k][t * n + x];
        s.cont[k][x].push_back(sum / static_cast<double>(q.length() - c));
      }
    }
  }
  return s;
}

bool constant_equal(const std::vector<double>& a, const std::vector<double>& b) {
  if (a.empty() && b.empty()) return true;
  const double v = !a.empty() ? a.front() : b.front();
  for (double x : a)
    if (x != v) return false;
  for (double x : b)
    if (x != v) return false;
  return true;
}

TaxelShift shift(const std::vector<double>& a, const std::vector<double>& b) {
  TaxelShift t;
  t.mean_a = mean_of(a);
  t.mean_b = mean_of(b);
  t.active = !constant_equal(a, b) && !a.empty() && !b.empty();
  if (!t.active) return t;
  const KsResult ks = ks_two_sample(a, b);
  t.ks_d = ks.d;
  t.p = ks.p;
  t.smd = standardized_mean_difference(a, b);
  return t;
}

}  // namespace

DriftReport measure_drift(const data::HandSpec& hand, const std::vector<data::GraspSequence>& a,
                          const std::vector<data::GraspSequence>& b, const DriftConfig& cfg, const std::string& a_name,
                          const std::string& b_name) {
  if (a.empty()) throw DataError(a_name, "no sequences in the first session");
  if (b.empty()) throw DataError(b_name, "no sequences in the second session");
  DriftReport r;
  r.a_name = a_name;
  r.b_name = b_name;
  r.config = cfg;
  r.sequences_a = a.size();
  r.sequences_b = b.size();
  const Summary sa = summarise(hand, a, cfg.contact), sb = summarise(hand, b, cfg.contact);
  r.contact_a = sa.with_contact;
  r.contact_b = sb.with_contact;
  std::vector<double> pb, pc;  // all taxels of the hand, for Benjamini–Hochberg
  for (std::size_t k = 0; k < hand.sensors.size(); ++k) {
    SensorDrift sd;
    sd.name = hand.sensors[k].name;
    sd.rows = hand.sensors[k].rows;
    sd.cols = hand.sensors[k].cols;
    const std::size_t n = sa.base[k].size();
    double num = 0, den = 0;
    for (std::size_t x = 0; x < n; ++x) {
      sd.baseline.push_back(shift(sa.base[k][x], sb.base[k][x]));
      sd.contact.push_back(shift(sa.cont[k][x], sb.cont[k][x]));
      pb.push_back(sd.baseline.back().p);
      pc.push_back(sd.contact.back().p);
      if (!sa.cont[k][x].empty() && !sb.cont[k][x].empty()) {
        num += sd.contact[x].mean_b - sd.baseline[x].mean_b;
        den += sd.contact[x].mean_a - sd.baseline[x].mean_a;
      }
    }
    const double scale = hand.sensors[k].full_scale > 0 ? hand.sensors[k].full_scale : 1.0;
    if (std::abs(den) > 1e-9 * scale) sd.gain = num / den;
    const double g = sd.gain.value_or(1.0);
    double off = 0;
    for (std::size_t x = 0; x < n; ++x) off += sd.baseline[x].mean_b - g * sd.baseline[x].mean_a;
    sd.offset = n ? off / static_cast<double>(n) : 0;
    r.sensors.push_back(std::move(sd));
  }
  const auto qb = benjamini_hochberg(pb), qc = benjamini_hochberg(pc);
  std::size_t i = 0;
  double total_d = 0;
  std::size_t total_n = 0;
  for (auto& sd : r.sensors) {
    double sum = 0;
    std::size_t cnt = 0;
    for (std::size_t x = 0; x < sd.baseline.size(); ++x, ++i) {
      sd.baseline[x].q = qb[i];
      sd.contact[x].q = qc[i];
      for (const TaxelShift* t : {&sd.baseline[x], &sd.contact[x]})
        if (t->active) {
          sum += t->ks_d;
          ++cnt;
        }
      sd.active += sd.baseline[x].active || sd.contact[x].active;
      sd.significant_baseline += sd.baseline[x].active && qb[i] < cfg.alpha;
      sd.significant_contact += sd.contact[x].active && qc[i] < cfg.alpha;
    }
    sd.score = cnt ? sum / static_cast<double>(cnt) : 0;
    total_d += sum;
    total_n += cnt;
  }
  r.score = total_n ? total_d / static_cast<double>(total_n) : 0;
  return r;
}

// ---------------------------------------------------------------- report

json DriftReport::to_json() const {
  json sensors_j = json::array();
  auto taxels = [](const std::vector<TaxelShift>& v) {
    json a = json::array();
    for (const auto& t : v)
      a.push_back({{"ks_d", t.ks_d}, {"p", t.p}, {"q", t.q}, {"smd", t.smd}, {"mean_a", t.mean_a}, {"mean_b", t.mean_b},
                   {"active", t.active}});
    return a;
  };
  for (const auto& s : sensors)
    sensors_j.push_back({{"name", s.name},
                         {"rows", s.rows},
                         {"cols", s.cols},
                         {"score", s.score},
                         {"gain", s.gain ? json(*s.gain) : json(nullptr)},
                         {"offset", s.offset},
                         {"active_taxels", s.active},
                         {"significant_baseline", s.significant_baseline},
                         {"significant_contact", s.significant_contact},
                         {"baseline", taxels(s.baseline)},
                         {"contact", taxels(s.contact)}});
  return {{"format", "grasp-ml/drift"},
          {"format_version", 1},
          {"a", {{"name", a_name}, {"sequences", sequences_a}, {"with_contact", contact_a}}},
          {"b", {{"name", b_name}, {"sequences", sequences_b}, {"with_contact", contact_b}}},
          {"score", score},
          {"config", config.to_json()},
          {"taxel_order", "r*cols + c"},
          {"sensors", sensors_j}};
}

std::string DriftReport::markdown() const {
  std::ostringstream o;
  char buf[256];
  o << "# Sensor drift: " << a_name << " -> " << b_name << "\n\n";
  o << "Sequences: " << sequences_a << " (" << contact_a << " with contact) vs " << sequences_b << " ("
    << contact_b << " with contact). Per taxel one value per sequence: (a) pre-contact baseline, "
    << "(b) mean in-contact reading; two-sample Kolmogorov-Smirnov with Benjamini-Hochberg q over the hand's "
    << "taxels (alpha " << config.alpha << ").\n\n";
  std::snprintf(buf, sizeof buf, "**Drift score: %.4f** (mean KS D over active taxels; 0 = no drift)\n\n", score);
  o << buf;
  o << "| sensor | taxels active | score | gain g | offset o | significant (a) baseline | significant (b) contact |\n";
  o << "|---|---|---|---|---|---|---|\n";
  for (const auto& s : sensors) {
    std::string g = s.gain ? [&] {
      char b2[32];
      std::snprintf(b2, sizeof b2, "%.4f", *s.gain);
      return std::string(b2);
    }()
                           : std::string("-");
    std::snprintf(buf, sizeof buf, "| %s | %zu/%d | %.4f | %s | %.3f | %zu | %zu |\n", s.name.c_str(), s.active,
                  s.rows * s.cols, s.score, g.c_str(), s.offset, s.significant_baseline, s.significant_contact);
    o << buf;
  }
  o << "\nModel x_B = g x_A + o per sensor (g from the tared in-contact levels, o from the baselines).\n";
  return o.str();
}

namespace {
cv::Vec3b diverging(double v, double clip) {
  // Blue (negative) - white - red (positive), BGR.
  const double t = std::clamp(v / clip, -1.0, 1.0);
  const auto c = [](double x) { return static_cast<unsigned char>(std::lround(255 * x)); };
  if (t >= 0) return {c(1 - t), c(1 - t), 255};
  return {255, c(1 + t), c(1 + t)};
}
}  // namespace

std::string render_heatmap_png(const DriftReport& r, std::size_t sensor) {
  const SensorDrift& s = r.sensors.at(sensor);
  const int px = r.config.cell_px, pad = 10, title = 44, gap = 20;
  const int pw = s.cols * px, ph = s.rows * px;
  const int W = std::max(2 * pw + gap + 2 * pad, 430), H = title + ph + pad + 18;
  cv::Mat img(H, W, CV_8UC3, cv::Scalar(255, 255, 255));
  const std::vector<TaxelShift>* panels[2] = {&s.baseline, &s.contact};
  const char* names[2] = {"(a) baseline", "(b) in contact"};
  for (int p = 0; p < 2; ++p) {
    const int x0 = pad + p * (pw + gap), y0 = title;
    for (int rr = 0; rr < s.rows; ++rr)
      for (int cc = 0; cc < s.cols; ++cc) {
        const TaxelShift& t = (*panels[p])[static_cast<std::size_t>(rr * s.cols + cc)];
        const cv::Vec3b col = t.active ? diverging(t.smd, r.config.clip) : cv::Vec3b(220, 220, 220);
        cv::rectangle(img, cv::Rect(x0 + cc * px, y0 + rr * px, px, px), cv::Scalar(col[0], col[1], col[2]), cv::FILLED);
        if (t.active && t.q < r.config.alpha && px >= 8)  // significant: a dot
          cv::circle(img, {x0 + cc * px + px / 2, y0 + rr * px + px / 2}, std::max(1, px / 8), cv::Scalar(0, 0, 0),
                     cv::FILLED);
      }
    cv::rectangle(img, cv::Rect(x0, y0, pw, ph), cv::Scalar(0, 0, 0), 1);
    cv::putText(img, names[p], {x0, y0 + ph + 14}, cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  }
  char buf[200];
  std::snprintf(buf, sizeof buf, "%s: %s -> %s  score %.3f", s.name.c_str(), r.a_name.c_str(), r.b_name.c_str(), s.score);
  cv::putText(img, buf, {pad, 16}, cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  std::snprintf(buf, sizeof buf, "mean difference / pooled sd, +-%.1f full colour; dot: q < %.2f", r.config.clip,
                r.config.alpha);
  cv::putText(img, buf, {pad, 34}, cv::FONT_HERSHEY_SIMPLEX, 0.35, cv::Scalar(60, 60, 60), 1, cv::LINE_AA);
  std::vector<unsigned char> png;
  if (!cv::imencode(".png", img, png)) throw IoError("cannot encode the heat map of sensor " + s.name);
  return std::string(png.begin(), png.end());
}

// ---------------------------------------------------------------- command

DriftReport run_drift(const DriftOptions& opt, std::vector<std::string>* written) {
  const DriftConfig cfg = DriftConfig::load(opt.sets);
  if (opt.inputs.empty() || opt.inputs.size() > 2)
    throw UsageError("give two grasps.h5 files (A.h5 B.h5), or one file with --sessions S1,S2");
  if (!opt.sessions.empty() && opt.sessions.size() != 2)
    throw UsageError("--sessions takes exactly two session names, e.g. --sessions s1,s2");
  if (opt.sessions.size() == 2 && opt.sessions[0] == opt.sessions[1])
    throw UsageError("--sessions: the two sessions must differ");
  if (!opt.output.empty()) {
    std::error_code ec;
    if (fs::exists(opt.output, ec) && !fs::is_directory(opt.output, ec))
      throw UsageError(opt.output + ": the output must be a folder, but a file of that name exists");
  }
  std::vector<data::Dataset> ds;
  for (const auto& p : opt.inputs) ds.push_back(data::read_dataset(p));
  std::string diff;
  if (ds.size() == 2 && !ds[0].hand.compatible_with(ds[1].hand, &diff))
    throw DataError(opt.inputs[1], "recorded with another hand than " + opt.inputs[0] + ": " + diff);
  std::vector<data::GraspSequence> a, b;
  std::string an, bn;
  auto sessions_of = [](const data::Dataset& d) {
    std::set<std::string> s;
    for (const auto& q : d.sequences) s.insert(q.session);
    return s;
  };
  auto known = [](const std::set<std::string>& s) {
    std::string k;
    for (const auto& x : s) k += (k.empty() ? "" : ", ") + (x.empty() ? std::string("(none)") : x);
    return k;
  };
  std::vector<std::string> pick = opt.sessions;
  if (ds.size() == 1 && pick.empty()) {
    const auto s = sessions_of(ds[0]);
    if (s.size() != 2)
      throw UsageError(opt.inputs[0] + " has " + std::to_string(s.size()) + " sessions (" + known(s) +
                       "): say which two to compare with --sessions S1,S2");
    pick.assign(s.begin(), s.end());
  }
  if (!pick.empty()) {
    for (std::size_t side = 0; side < 2; ++side) {
      const data::Dataset& d = ds[ds.size() == 2 ? side : 0];
      auto& out = side == 0 ? a : b;
      for (const auto& q : d.sequences)
        if (q.session == pick[side]) out.push_back(q);
      if (out.empty())
        throw DataError(opt.inputs[ds.size() == 2 ? side : 0],
                        "no sequences of session '" + pick[side] + "' (sessions: " + known(sessions_of(d)) + ")");
    }
    an = pick[0];
    bn = pick[1];
    if (ds.size() == 2) {
      an = fs::path(opt.inputs[0]).stem().string() + ":" + an;
      bn = fs::path(opt.inputs[1]).stem().string() + ":" + bn;
    }
  } else {
    a = std::move(ds[0].sequences);
    b = std::move(ds[1].sequences);
    an = fs::path(opt.inputs[0]).stem().string();
    bn = fs::path(opt.inputs[1]).stem().string();
    if (a.empty()) throw DataError(opt.inputs[0], "no sequences");
    if (b.empty()) throw DataError(opt.inputs[1], "no sequences");
  }
  DriftReport r = measure_drift(ds[0].hand, a, b, cfg, an, bn);
  if (!opt.output.empty()) {
    std::error_code ec;
    fs::create_directories(opt.output, ec);
    if (ec) throw IoError(opt.output + ": cannot create the folder: " + ec.message());
    // Render everything first, then write: an encoding failure leaves no files.
    std::vector<std::pair<std::string, std::string>> files = {{"drift.json", r.to_json().dump(2) + "\n"},
                                                              {"drift.md", r.markdown()}};
    for (std::size_t s = 0; s < r.sensors.size(); ++s)
      files.push_back({"heatmap_" + r.sensors[s].name + ".png", render_heatmap_png(r, s)});
    for (const auto& [name, text] : files) {
      util::write_text_atomic(opt.output + "/" + name, text);
      if (written) written->push_back(opt.output + "/" + name);
    }
  }
  return r;
}

}  // namespace graspml::drift
