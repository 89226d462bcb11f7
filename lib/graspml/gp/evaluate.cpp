#include "graspml/gp/evaluate.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "graspml/util/atomic_file.hpp"
#include "graspml/util/error.hpp"
#include "graspml/util/rng.hpp"

namespace graspml::gp {

using Eigen::MatrixXd;
using Eigen::VectorXd;

namespace {

GridData subset(const GridData& g, const std::vector<Eigen::Index>& rows) {
  GridData s = g;
  const Eigen::Index n = static_cast<Eigen::Index>(rows.size());
  s.poses.resize(n, 3);
  s.measurements.resize(n, g.measurements.cols());
  if (g.stability.size()) s.stability.resize(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    s.poses.row(i) = g.poses.row(rows[static_cast<std::size_t>(i)]);
    s.measurements.row(i) = g.measurements.row(rows[static_cast<std::size_t>(i)]);
    if (g.stability.size()) s.stability(i) = g.stability(rows[static_cast<std::size_t>(i)]);
  }
  return s;
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

std::string fmt(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.9g", v);
  return b;
}

std::pair<double, double> error_range(const EvalResult& r) {
  double lo = 0, hi = 0;
  for (const auto& m : r.methods)
    for (std::size_t o = 0; o < r.measurement_outputs; ++o)
      for (double e : m.errors[o]) lo = std::min(lo, e), hi = std::max(hi, e);
  const double a = std::max(std::abs(lo), std::abs(hi));
  return {-a, a > 0 ? a : 1.0};
}

std::vector<int> histogram(const EvalMethod& m, std::size_t outputs, double lo, double hi, int bins) {
  std::vector<int> h(static_cast<std::size_t>(bins), 0);
  for (std::size_t o = 0; o < outputs; ++o)
    for (double e : m.errors[o]) {
      int b = static_cast<int>((e - lo) / (hi - lo) * bins);
      h[static_cast<std::size_t>(std::clamp(b, 0, bins - 1))]++;
    }
  return h;
}

}  // namespace

EvalResult evaluate_object_models(const GridData& grid, const EvalOptions& opt) {
  if (!(opt.holdout > 0 && opt.holdout < 1)) throw UsageError("--holdout must be in (0, 1)");
  const Eigen::Index n = grid.poses.rows();
  std::vector<Eigen::Index> idx(static_cast<std::size_t>(n));
  for (Eigen::Index i = 0; i < n; ++i) idx[static_cast<std::size_t>(i)] = i;
  util::Rng rng(opt.model.seed ^ 0xe7a1ull);
  rng.shuffle(idx);
  const std::size_t ntest = std::max<std::size_t>(1, static_cast<std::size_t>(std::lround(opt.holdout * n)));
  if (ntest >= static_cast<std::size_t>(n) - 2) throw UsageError("the held-out set leaves too few training points");
  std::vector<Eigen::Index> test(idx.begin(), idx.begin() + static_cast<std::ptrdiff_t>(ntest));
  std::vector<Eigen::Index> train(idx.begin() + static_cast<std::ptrdiff_t>(ntest), idx.end());
  std::sort(test.begin(), test.end());
  std::sort(train.begin(), train.end());
  const GridData tr = subset(grid, train), te = subset(grid, test);

  EvalResult r;
  r.outputs = grid.measurement_names;
  r.measurement_outputs = r.outputs.size();
  if (grid.stability.size()) r.outputs.push_back(grid.stability_name);
  r.train = train.size();
  r.test = test.size();

  struct Spec {
    std::string name;
    std::string inference;
    int inducing;
  };
  std::vector<Spec> specs;
  if (opt.exact) specs.push_back({"exact", "exact", 0});
  for (double f : opt.fractions) {
    const int m = std::max(1, static_cast<int>(std::lround(f * static_cast<double>(train.size()))));
    specs.push_back({"fitc" + std::to_string(static_cast<int>(std::lround(f * 100))), "fitc", m});
  }
  for (const auto& s : specs) {
    ObjectModelOptions mo = opt.model;
    mo.inference = s.inference;
    mo.inducing_count = s.inducing;
    EvalMethod em;
    em.method = s.name;
    em.inducing = s.inducing;
    auto t0 = std::chrono::steady_clock::now();
    const ObjectModel model = ObjectModel::fit(tr, mo);
    em.fit_seconds = seconds_since(t0);
    MatrixXd mean, var;
    VectorXd smean, svar;
    t0 = std::chrono::steady_clock::now();
    if (model.measurement_count() > 0) model.predict(te.poses, &mean, &var, mo.threads);
    if (model.has_stability()) model.predict_stability(te.poses, &smean, &svar, mo.threads);
    em.predict_seconds = seconds_since(t0);
    double sse = 0;
    for (std::size_t o = 0; o < r.outputs.size(); ++o) {
      const bool stab = o >= r.measurement_outputs;
      const VectorXd e = stab ? VectorXd(smean - te.stability)
                              : VectorXd(mean.col(static_cast<Eigen::Index>(o)) - te.measurements.col(static_cast<Eigen::Index>(o)));
      em.errors.emplace_back(e.data(), e.data() + e.size());
      em.rmse.push_back(std::sqrt(e.squaredNorm() / static_cast<double>(e.size())));
      if (!stab) sse += e.squaredNorm();
    }
    em.measurement_rmse =
        r.measurement_outputs ? std::sqrt(sse / static_cast<double>(r.measurement_outputs * r.test)) : 0.0;
    r.methods.push_back(std::move(em));
  }
  return r;
}

void write_eval_summary_csv(const EvalResult& r, const std::string& path) {
  std::string s = "method,inducing,output,rmse,fit_seconds,predict_seconds,train,test\n";
  for (const auto& m : r.methods) {
    for (std::size_t o = 0; o < r.outputs.size(); ++o)
      s += m.method + "," + std::to_string(m.inducing) + "," + r.outputs[o] + "," + fmt(m.rmse[o]) + "," +
           fmt(m.fit_seconds) + "," + fmt(m.predict_seconds) + "," + std::to_string(r.train) + "," +
           std::to_string(r.test) + "\n";
    if (r.measurement_outputs)
      s += m.method + "," + std::to_string(m.inducing) + ",all_measurements," + fmt(m.measurement_rmse) + "," +
           fmt(m.fit_seconds) + "," + fmt(m.predict_seconds) + "," + std::to_string(r.train) + "," +
           std::to_string(r.test) + "\n";
  }
  util::write_text_atomic(path, s);
}

void write_eval_histogram_csv(const EvalResult& r, const std::string& path, int bins) {
  const auto [lo, hi] = error_range(r);
  std::string s = "method,bin_low,bin_high,count\n";
  for (const auto& m : r.methods) {
    const auto h = histogram(m, r.measurement_outputs, lo, hi, bins);
    for (int b = 0; b < bins; ++b)
      s += m.method + "," + fmt(lo + (hi - lo) * b / bins) + "," + fmt(lo + (hi - lo) * (b + 1) / bins) + "," +
           std::to_string(h[static_cast<std::size_t>(b)]) + "\n";
  }
  util::write_text_atomic(path, s);
}

void write_eval_histogram_png(const EvalResult& r, const std::string& path, int bins) {
  if (r.methods.empty() || r.measurement_outputs == 0) throw UsageError("nothing to plot: no measurement outputs");
  const auto [lo, hi] = error_range(r);
  const int pw = 360, ph = 260, left = 50, top = 40, bottom = 45;
  const int W = static_cast<int>(r.methods.size()) * (pw + left) + 20, H = ph + top + bottom;
  cv::Mat img(H, W, CV_8UC3, cv::Scalar(255, 255, 255));
  int maxc = 1;
  std::vector<std::vector<int>> hs;
  for (const auto& m : r.methods) {
    hs.push_back(histogram(m, r.measurement_outputs, lo, hi, bins));
    maxc = std::max(maxc, *std::max_element(hs.back().begin(), hs.back().end()));
  }
  for (std::size_t k = 0; k < r.methods.size(); ++k) {
    const int x0 = left + static_cast<int>(k) * (pw + left), y0 = top;
    cv::rectangle(img, {x0, y0}, {x0 + pw, y0 + ph}, cv::Scalar(0, 0, 0), 1);
    for (int b = 0; b < bins; ++b) {
      const int bx0 = x0 + pw * b / bins, bx1 = x0 + pw * (b + 1) / bins;
      const int bh = static_cast<int>(std::lround(static_cast<double>(hs[k][static_cast<std::size_t>(b)]) / maxc * (ph - 10)));
      if (bh > 0) cv::rectangle(img, {bx0 + 1, y0 + ph - bh}, {bx1 - 1, y0 + ph - 1}, cv::Scalar(180, 110, 40), cv::FILLED);
    }
    const auto& m = r.methods[k];
    const char letter = static_cast<char>('a' + static_cast<int>(k));
    const std::string title = std::string("(") + letter + ") " + m.method +
                              (m.inducing ? " m=" + std::to_string(m.inducing) : std::string()) + "  RMSE " +
                              cv::format("%.3f", m.measurement_rmse);
    cv::putText(img, title, {x0, y0 - 12}, cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    cv::putText(img, cv::format("%.2f", lo), {x0 - 10, y0 + ph + 16}, cv::FONT_HERSHEY_SIMPLEX, 0.38, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    cv::putText(img, "0", {x0 + pw / 2 - 3, y0 + ph + 16}, cv::FONT_HERSHEY_SIMPLEX, 0.38, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    cv::putText(img, cv::format("%.2f", hi), {x0 + pw - 25, y0 + ph + 16}, cv::FONT_HERSHEY_SIMPLEX, 0.38, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    cv::putText(img, "prediction error (T|G,O)", {x0 + pw / 2 - 80, y0 + ph + 34}, cv::FONT_HERSHEY_SIMPLEX, 0.4,
                cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    cv::putText(img, std::to_string(maxc), {x0 - 40, y0 + 14}, cv::FONT_HERSHEY_SIMPLEX, 0.38, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  }
  util::AtomicOutput out(path);
  std::vector<uchar> buf;
  if (!cv::imencode(".png", img, buf)) throw IoError(path + ": cannot encode PNG");
  {
    std::FILE* f = std::fopen(out.temp_path().c_str(), "wb");
    if (!f) throw IoError(path + ": cannot write");
    const bool ok = std::fwrite(buf.data(), 1, buf.size(), f) == buf.size();
    if (std::fclose(f) != 0 || !ok) throw IoError(path + ": write failed");
  }
  out.commit();
}

}  // namespace graspml::gp
