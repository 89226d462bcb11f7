#include "graspml/eval/report.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "graspml/util/atomic_file.hpp"
#include "graspml/util/error.hpp"

namespace graspml::eval {

using nlohmann::json;

namespace {

std::string fmt(const char* f, double v) {
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

Significance sig_of(const Results& r) {
  const json& c = r.provenance.at("config");
  return parse_significance(c.value("significance", std::string("intervals")));
}
double conf_of(const Results& r) { return r.provenance.at("config").value("confidence", 0.95); }

std::vector<std::uint8_t> hits_of(const CellResult& c, const std::string& truth) {
  std::vector<std::uint8_t> h(truth.size());
  for (std::size_t i = 0; i < truth.size(); ++i) h[i] = c.pred[i] == truth[i];
  return h;
}

std::string md_escape(const std::string& s) {
  std::string o;
  for (char ch : s) {
    if (ch == '|') o += "\\|";
    else o += ch;
  }
  return o;
}

std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string o = "\"";
  for (char ch : s) o += ch == '"' ? std::string("\"\"") : std::string(1, ch);
  return o + "\"";
}

std::string pct(double x) { return fmt("%.1f%%", 100.0 * x); }

}  // namespace

std::string classifier_title(const std::string& t) {
  static const std::map<std::string, std::string> m = {{"svm", "SVM"}, {"gmm", "GMM"}, {"knn", "KNN"}, {"adaboost", "AdaBoost"}};
  auto it = m.find(t);
  return it == m.end() ? t : it->second;
}

std::string feature_title(const std::string& r) {
  static const std::map<std::string, std::string> m = {{"raw", "Raw"},          {"pca", "PCA"},
                                                       {"moments", "Moments"},  {"histogram", "Histogram"},
                                                       {"partition", "Partitions"}, {"lbp", "LBP"},
                                                       {"rowcol", "R&C Sums"}};
  auto it = m.find(r);
  return it == m.end() ? r : it->second;
}

std::vector<std::vector<std::vector<Mark>>> mark_results(const Results& r) {
  const Significance sig = sig_of(r);
  const double conf = conf_of(r);
  std::vector<std::vector<std::vector<Mark>>> out(r.features.size());
  for (std::size_t f = 0; f < r.features.size(); ++f)
    for (std::size_t u = 0; u < r.units.size(); ++u) {
      std::vector<std::vector<std::uint8_t>> hits(r.classifiers.size());
      std::vector<RowEntry> row(r.classifiers.size());
      for (std::size_t c = 0; c < r.classifiers.size(); ++c) {
        const CellResult* cell = r.cell(u, f, c);
        if (!cell || !cell->ok) continue;
        row[c].present = true;
        row[c].correct = cell->correct;
        row[c].n = cell->n;
        if (sig == Significance::McNemar) {
          hits[c] = hits_of(*cell, r.units[u].truth);
          row[c].hits = &hits[c];
        }
      }
      out[f].push_back(mark_row(row, sig, conf));
    }
  return out;
}

std::vector<MeanRow> mean_rows(const Results& r) {
  const double conf = conf_of(r);
  std::vector<MeanRow> out(r.features.size());
  for (std::size_t f = 0; f < r.features.size(); ++f) {
    MeanRow& m = out[f];
    m.mean.assign(r.classifiers.size(), -1);
    m.pooled.assign(r.classifiers.size(), {});
    for (std::size_t c = 0; c < r.classifiers.size(); ++c) {
      double sum = 0;
      std::size_t cnt = 0;
      for (std::size_t u = 0; u < r.units.size(); ++u) {
        const CellResult* cell = r.cell(u, f, c);
        if (!cell || !cell->ok) continue;
        sum += cell->rate();
        ++cnt;
        m.pooled[c].present = true;
        m.pooled[c].correct += cell->correct;
        m.pooled[c].n += cell->n;
      }
      if (cnt) m.mean[c] = sum / static_cast<double>(cnt);
    }
    m.marks = mark_row(m.pooled, Significance::Intervals, conf);
  }
  return out;
}

std::string render_matrix_markdown(const Results& r) {
  const auto marks = mark_results(r);
  const auto means = mean_rows(r);
  const double conf = conf_of(r);
  std::string s = "| Data, Feature |";
  std::string sep = "|---|";
  for (const auto& c : r.classifiers) {
    s += " " + classifier_title(c) + " |";
    sep += "---|";
  }
  s += "\n" + sep + "\n";
  for (std::size_t f = 0; f < r.features.size(); ++f) {
    for (std::size_t u = 0; u < r.units.size(); ++u) {
      s += "| " + md_escape(r.units[u].label) + ", " + feature_title(r.features[f]) + " |";
      for (std::size_t c = 0; c < r.classifiers.size(); ++c) {
        const CellResult* cell = r.cell(u, f, c);
        if (!cell || !cell->ok) {
          s += " - |";
          continue;
        }
        const Interval iv = agresti_coull_interval(cell->correct, cell->n, conf);
        std::string v = pct(cell->rate());
        const Mark m = marks[f][u][c];
        if (m == Mark::Best) v = "**" + v + "**";
        if (m == Mark::Worst) v = "*" + v + "*";
        s += " " + v + " [" + fmt("%.1f", 100 * iv.lo) + ", " + fmt("%.1f", 100 * iv.hi) + "] |";
      }
      s += "\n";
    }
    // Mean row (thesis Tables 4.4/4.5): the unweighted mean of the rates,
    // marked by the row rule on the pooled counts (mean_rows).
    if (r.units.size() > 1) {
      const MeanRow& m = means[f];
      s += "| Mean, " + feature_title(r.features[f]) + " |";
      for (std::size_t c = 0; c < r.classifiers.size(); ++c) {
        if (m.mean[c] < 0) {
          s += " - |";
          continue;
        }
        std::string v = pct(m.mean[c]);
        if (m.marks[c] == Mark::Best) v = "**" + v + "**";
        if (m.marks[c] == Mark::Worst) v = "*" + v + "*";
        s += " " + v + " |";
      }
      s += "\n";
    }
  }
  s += "\nRate [" + fmt("%g", 100 * conf) + "% Agresti-Coull interval]; **best** / *worst* per row where the difference is "
       "significant (" +
       (sig_of(r) == Significance::McNemar ? std::string("exact McNemar test on the same samples")
                                           : std::string("non-overlapping intervals")) +
       "); Mean rows: unweighted mean of the rates, marked by non-overlapping intervals of the pooled counts "
       "(total correct / total tested over the data sets); - = not trained (see results.json for the reason).\n";
  return s;
}

std::string render_matrix_csv(const Results& r) {
  const auto marks = mark_results(r);
  const double conf = conf_of(r);
  std::string s =
      "feature,data,part,classifier,status,n,correct,rate,ci_low,ci_high,mark,unstable_as_unstable,unstable_as_stable,"
      "stable_as_unstable,stable_as_stable,unstable_rate,stable_rate\n";
  for (std::size_t f = 0; f < r.features.size(); ++f)
    for (std::size_t u = 0; u < r.units.size(); ++u)
      for (std::size_t c = 0; c < r.classifiers.size(); ++c) {
        const CellResult* cell = r.cell(u, f, c);
        s += r.features[f] + "," + csv_field(r.units[u].dataset) + "," + csv_field(r.units[u].part) + "," +
             r.classifiers[c] + ",";
        if (!cell || !cell->ok) {
          s += "skipped,,,,,,,,,,,,\n";
          continue;
        }
        const Interval iv = agresti_coull_interval(cell->correct, cell->n, conf);
        const Mark m = marks[f][u][c];
        const auto& k = cell->confusion;
        const double n0 = static_cast<double>(k[0][0] + k[0][1]), n1 = static_cast<double>(k[1][0] + k[1][1]);
        s += "ok," + std::to_string(cell->n) + "," + std::to_string(cell->correct) + "," + fmt("%.6f", cell->rate()) + "," +
             fmt("%.6f", iv.lo) + "," + fmt("%.6f", iv.hi) + "," +
             (m == Mark::Best ? "best" : m == Mark::Worst ? "worst" : "") + "," + std::to_string(k[0][0]) + "," +
             std::to_string(k[0][1]) + "," + std::to_string(k[1][0]) + "," + std::to_string(k[1][1]) + "," +
             (n0 ? fmt("%.6f", k[0][0] / n0) : "") + "," + (n1 ? fmt("%.6f", k[1][1] / n1) : "") + "\n";
      }
  return s;
}

std::string render_summary_markdown(const Results& r) {
  std::string s = "| Data set | Sample size | Max. classification rate | Class.+Feat. |\n|---|---|---|---|\n";
  for (std::size_t u = 0; u < r.units.size(); ++u) {
    const CellResult* best = nullptr;
    for (std::size_t f = 0; f < r.features.size(); ++f)
      for (std::size_t c = 0; c < r.classifiers.size(); ++c) {
        const CellResult* cell = r.cell(u, f, c);
        if (cell && cell->ok && (!best || cell->correct * best->n > best->correct * cell->n)) best = cell;
      }
    s += "| " + md_escape(r.units[u].label) + " | " + std::to_string(r.units[u].truth.size()) + " | ";
    if (!best) {
      s += "- | - |\n";
      continue;
    }
    std::string who;
    for (std::size_t f = 0; f < r.features.size(); ++f)
      for (std::size_t c = 0; c < r.classifiers.size(); ++c) {
        const CellResult* cell = r.cell(u, f, c);
        if (cell && cell->ok && cell->correct * best->n == best->correct * cell->n)
          who += (who.empty() ? "" : " / ") + classifier_title(r.classifiers[c]) + "+" + feature_title(r.features[f]);
      }
    s += pct(best->rate()) + " | " + md_escape(who) + " |\n";
  }
  return s;
}

std::string render_confusion_markdown(const Results& r) {
  std::string s = "# Confusion matrices (row-normalised: rows are the true class)\n";
  for (std::size_t f = 0; f < r.features.size(); ++f)
    for (std::size_t u = 0; u < r.units.size(); ++u)
      for (std::size_t c = 0; c < r.classifiers.size(); ++c) {
        const CellResult* cell = r.cell(u, f, c);
        if (!cell || !cell->ok) continue;
        s += "\n## " + md_escape(r.units[u].label) + ", " + feature_title(r.features[f]) + ", " +
             classifier_title(r.classifiers[c]) + "\n\n| true \\ predicted | Unstable | Stable | samples |\n|---|---|---|---|\n";
        const char* names[2] = {"Unstable", "Stable"};
        for (int t = 0; t < 2; ++t) {
          const double n = static_cast<double>(cell->confusion[t][0] + cell->confusion[t][1]);
          s += std::string("| ") + names[t] + " | " + (n ? pct(cell->confusion[t][0] / n) : "-") + " | " +
               (n ? pct(cell->confusion[t][1] / n) : "-") + " | " + std::to_string(static_cast<std::size_t>(n)) + " |\n";
        }
      }
  return s;
}

LogRatioHistogram log_ratio_histogram(const std::string& truth, const std::string& pred, const std::vector<float>& prob,
                                      int bins, double clip) {
  if (bins < 2 || bins % 2) throw UsageError("histogram.bins must be even and >= 2");
  if (prob.size() != truth.size() || pred.size() != truth.size())
    throw DataError("", "histogram: probabilities and labels differ in length");
  std::vector<double> x(prob.size());
  double m = 0;
  for (std::size_t i = 0; i < prob.size(); ++i) {
    const double p = std::clamp(static_cast<double>(prob[i]), clip, 1.0 - clip);
    x[i] = std::log((1.0 - p) / p);
    m = std::max(m, std::abs(x[i]));
  }
  if (m == 0) m = 1;
  LogRatioHistogram h;
  for (int i = 0; i <= bins; ++i) h.edges.push_back(-m + 2.0 * m * i / bins);
  h.stable.assign(bins, 0);
  h.unstable.assign(bins, 0);
  h.stable_err.assign(bins, 0);
  h.unstable_err.assign(bins, 0);
  for (std::size_t i = 0; i < x.size(); ++i) {
    int b = static_cast<int>(std::floor((x[i] + m) / (2.0 * m) * bins));
    b = std::clamp(b, 0, bins - 1);
    const bool err = pred[i] != truth[i];
    if (truth[i] == '1') {
      ++h.stable[b];
      h.stable_err[b] += err;
    } else {
      ++h.unstable[b];
      h.unstable_err[b] += err;
    }
  }
  return h;
}

void write_histogram_png(const std::string& path, const LogRatioHistogram& h, const std::string& title) {
  const int W = 720, H = 420, left = 60, right = 20, top = 50, bottom = 60;
  const int pw = W - left - right, ph = H - top - bottom;
  cv::Mat img(H, W, CV_8UC3, cv::Scalar(255, 255, 255));
  const int bins = static_cast<int>(h.stable.size());
  std::size_t ymax = 1;
  for (int b = 0; b < bins; ++b) ymax = std::max({ymax, h.stable[b], h.unstable[b]});
  auto X = [&](int b) { return left + pw * b / bins; };
  auto Y = [&](std::size_t v) { return top + ph - static_cast<int>(static_cast<double>(ph) * v / ymax); };
  const cv::Scalar blue(230, 190, 120), red(40, 40, 220);  // BGR: light blue (stable), red (unstable)
  // Filled error areas first, outlines on top (Fig. 4.15).
  for (int b = 0; b < bins; ++b) {
    if (h.stable_err[b]) cv::rectangle(img, {X(b), Y(h.stable_err[b])}, {X(b + 1), Y(0)}, blue, cv::FILLED);
    if (h.unstable_err[b]) {
      cv::Mat roi = img(cv::Rect(cv::Point(X(b), Y(h.unstable_err[b])), cv::Point(X(b + 1), Y(0) + 1)));
      cv::Mat over(roi.size(), roi.type(), cv::Scalar(140, 140, 245));
      cv::addWeighted(roi, 0.4, over, 0.6, 0, roi);
    }
  }
  auto outline = [&](const std::vector<std::size_t>& v, const cv::Scalar& col) {
    for (int b = 0; b < bins; ++b) {
      cv::line(img, {X(b), Y(v[b])}, {X(b + 1), Y(v[b])}, col, 2);
      if (b + 1 < bins) cv::line(img, {X(b + 1), Y(v[b])}, {X(b + 1), Y(v[b + 1])}, col, 2);
    }
  };
  outline(h.stable, blue);
  outline(h.unstable, red);
  cv::line(img, {left, top + ph}, {left + pw, top + ph}, cv::Scalar(0, 0, 0), 1);
  cv::line(img, {left, top}, {left, top + ph}, cv::Scalar(0, 0, 0), 1);
  const int x0 = X(bins / 2);
  for (int y = top; y < top + ph; y += 8) cv::line(img, {x0, y}, {x0, y + 4}, cv::Scalar(80, 80, 80), 1);
  for (int i = 0; i <= 4; ++i) {
    const int b = bins * i / 4;
    cv::putText(img, cv::format("%.1f", h.edges[b]), {X(b) - 14, top + ph + 18}, cv::FONT_HERSHEY_SIMPLEX, 0.4,
                cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  }
  cv::putText(img, cv::format("%zu", ymax), {8, top + 4}, cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  cv::putText(img, "0", {20, top + ph}, cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  cv::putText(img, "log((1 - P(S)) / P(S))", {W / 2 - 80, H - 22}, cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0), 1,
              cv::LINE_AA);
  cv::putText(img, title, {left, 22}, cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  cv::putText(img, "stable", {W - 160, 40}, cv::FONT_HERSHEY_SIMPLEX, 0.45, blue, 2, cv::LINE_AA);
  cv::putText(img, "unstable", {W - 95, 40}, cv::FONT_HERSHEY_SIMPLEX, 0.45, red, 1, cv::LINE_AA);
  std::vector<unsigned char> png;
  if (!cv::imencode(".png", img, png)) throw IoError("cannot encode PNG for " + path);
  util::write_text_atomic(path, std::string(png.begin(), png.end()));
}

std::vector<std::string> write_histograms(const Results& r, const std::string& folder) {
  const json& cfg = r.provenance.at("config");
  const json hc = cfg.value("histogram", json::object());
  const auto which = hc.value("classifiers", std::vector<std::string>{"svm", "gmm"});
  const int bins = hc.value("bins", 40);
  const double clip = hc.value("clip", 1e-6);
  std::vector<std::string> out;
  std::error_code ec;
  for (std::size_t f = 0; f < r.features.size(); ++f)
    for (std::size_t u = 0; u < r.units.size(); ++u)
      for (std::size_t c = 0; c < r.classifiers.size(); ++c) {
        if (std::find(which.begin(), which.end(), r.classifiers[c]) == which.end()) continue;
        const CellResult* cell = r.cell(u, f, c);
        if (!cell || !cell->ok || cell->prob.empty()) continue;
        std::filesystem::create_directories(folder, ec);
        std::string id = r.units[u].id;
        for (char& ch : id)
          if (!std::isalnum(static_cast<unsigned char>(ch)) && ch != '-' && ch != '.') ch = '_';
        const std::string p = folder + "/" + id + "_" + r.features[f] + "_" + r.classifiers[c] + ".png";
        const auto h = log_ratio_histogram(r.units[u].truth, cell->pred, cell->prob, bins, clip);
        write_histogram_png(p, h,
                            r.units[u].label + ", " + feature_title(r.features[f]) + ", " +
                                classifier_title(r.classifiers[c]) + ": " + pct(cell->rate()));
        out.push_back(p);
      }
  return out;
}

}  // namespace graspml::eval
