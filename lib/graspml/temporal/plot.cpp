#include "graspml/temporal/plot.hpp"

#include <algorithm>
#include <cstdio>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "graspml/util/error.hpp"

namespace graspml::temporal {

namespace {

constexpr int kLeft = 60, kRight = 20, kTop = 28, kBottom = 30;

struct Panel {
  cv::Mat img;
  int w, h;
  std::size_t T;
  cv::Point at(double t, double v) const {
    const double x = kLeft + (T > 1 ? t / double(T - 1) : 0.0) * (w - kLeft - kRight);
    const double y = kTop + (1.0 - std::clamp(v, 0.0, 1.0)) * (h - kTop - kBottom);
    return {static_cast<int>(x + 0.5), static_cast<int>(y + 0.5)};
  }
};

Panel make_panel(int w, int h, std::size_t T, const std::string& title) {
  Panel p{cv::Mat(h, w, CV_8UC3, cv::Scalar(255, 255, 255)), w, h, T};
  const cv::Scalar axis(0, 0, 0), grid(220, 220, 220);
  for (double v : {0.0, 0.5, 1.0}) {
    cv::line(p.img, p.at(0, v), p.at(double(T ? T - 1 : 0), v), grid, 1);
    char b[8];
    std::snprintf(b, sizeof b, "%.1f", v);
    cv::putText(p.img, b, {8, p.at(0, v).y + 5}, cv::FONT_HERSHEY_SIMPLEX, 0.45, axis, 1, cv::LINE_AA);
  }
  cv::rectangle(p.img, p.at(0, 1), p.at(double(T ? T - 1 : 0), 0), axis, 1);
  cv::putText(p.img, title, {kLeft, 18}, cv::FONT_HERSHEY_SIMPLEX, 0.5, axis, 1, cv::LINE_AA);
  // Time axis: sample index ticks at 0, T/4, ... T-1.
  for (int k = 0; k <= 4; ++k) {
    const double t = k * double(T ? T - 1 : 0) / 4.0;
    const cv::Point q = p.at(t, 0);
    cv::line(p.img, q, {q.x, q.y + 4}, axis, 1);
    char b[24];
    std::snprintf(b, sizeof b, "%.0f", t);
    cv::putText(p.img, b, {q.x - 10, q.y + 18}, cv::FONT_HERSHEY_SIMPLEX, 0.4, axis, 1, cv::LINE_AA);
  }
  return p;
}

void polyline(Panel& p, const std::vector<double>& y, const cv::Scalar& colour, int thick) {
  std::vector<cv::Point> pts;
  pts.reserve(y.size());
  for (std::size_t t = 0; t < y.size(); ++t) pts.push_back(p.at(double(t), y[t]));
  if (pts.size() == 1) pts.push_back(pts[0]);
  cv::polylines(p.img, pts, false, colour, thick, cv::LINE_AA);
}

void threshold_and_decision(Panel& p, const std::vector<double>& x, const FilterParams& fp) {
  std::vector<double> y;
  const Decision d = decide(x, fp, &y);
  polyline(p, y, cv::Scalar(180, 90, 0), 2);  // filter output, blue
  // Threshold: dashed red line.
  const double T1 = double(p.T ? p.T - 1 : 0);
  for (double t = 0; t < T1; t += T1 / 60.0 + 1e-9) cv::line(p.img, p.at(t, fp.threshold), p.at(std::min(T1, t + T1 / 120.0), fp.threshold), cv::Scalar(0, 0, 220), 1);
  if (d.label == 1) {
    cv::line(p.img, p.at(double(d.time), 0), p.at(double(d.time), 1), cv::Scalar(0, 160, 0), 2);
    char b[64];
    std::snprintf(b, sizeof b, "stable at t=%lld (%.0f%%)", static_cast<long long>(d.time), 100 * d.fraction());
    cv::putText(p.img, b, {p.w - 260, 18}, cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 130, 0), 1, cv::LINE_AA);
  } else {
    cv::putText(p.img, "unstable at T", {p.w - 260, 18}, cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 200), 1, cv::LINE_AA);
  }
}

}  // namespace

std::string render_continuous_png(const SequenceOutputs& o, const FilterParams& mean, const FilterParams& exp,
                                  FilterInput input, int width, int panel_height) {
  const std::size_t T = o.label.size();
  const std::string truth = o.truth == 1 ? "stable" : o.truth == 0 ? "unstable" : "unlabelled";
  Panel a = make_panel(width, panel_height, T, "(a) " + o.id + " (" + truth + "): classifier output per sample");
  polyline(a, o.probability, cv::Scalar(160, 160, 160), 1);
  for (std::size_t t = 0; t < T; ++t) cv::circle(a.img, a.at(double(t), o.label[t]), 2, cv::Scalar(0, 0, 0), cv::FILLED);
  char tb[96];
  std::snprintf(tb, sizeof tb, "(b) mean filter, w=%d, thr=%.2f", mean.window, mean.threshold);
  Panel b = make_panel(width, panel_height, T, tb);
  threshold_and_decision(b, o.input(input), mean);
  std::snprintf(tb, sizeof tb, "(c) exponential filter (eq. 4.3), alpha=%.3f, thr=%.2f", exp.alpha, exp.threshold);
  Panel c = make_panel(width, panel_height, T, tb);
  threshold_and_decision(c, o.input(input), exp);
  cv::Mat all;
  cv::vconcat(std::vector<cv::Mat>{a.img, b.img, c.img}, all);
  std::vector<unsigned char> buf;
  if (!cv::imencode(".png", all, buf)) throw IoError("cannot encode PNG");
  return std::string(buf.begin(), buf.end());
}

}  // namespace graspml::temporal
