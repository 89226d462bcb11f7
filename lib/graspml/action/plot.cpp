// Fig. 3.14-style plot with OpenCV drawing.
#include "graspml/action/plot.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "graspml/util/atomic_file.hpp"
#include "graspml/util/error.hpp"

namespace graspml::action {

void write_force_plot(const RunReport& run, const std::string& path, const std::string& title) {
  const auto it = std::find(run.trace_names.begin(), run.trace_names.end(), "tactile_total_force");
  if (it == run.trace_names.end() || run.trace_time.empty())
    throw DataError(path, "the run has no tactile_total_force trace to plot");
  const std::size_t k = static_cast<std::size_t>(it - run.trace_names.begin());
  std::vector<double> f;
  for (const auto& row : run.trace_values) f.push_back(row[k].empty() ? 0.0 : row[k][0]);
  const double t1 = std::max(run.trace_time.back(), 1e-6);
  const double fmax = std::max(1.0, *std::max_element(f.begin(), f.end()) * 1.15);

  const int W = 900, H = 420, L = 70, R = 20, T = 40, B = 60;
  cv::Mat img(H, W, CV_8UC3, cv::Scalar(255, 255, 255));
  const cv::Scalar black(0, 0, 0), grey(150, 150, 150), blue(180, 80, 20), red(40, 40, 200);
  auto px = [&](double t) { return L + static_cast<int>(std::lround(t / t1 * (W - L - R))); };
  auto py = [&](double v) { return H - B - static_cast<int>(std::lround(v / fmax * (H - T - B))); };
  cv::rectangle(img, {L, T}, {W - R, H - B}, black, 1);
  char buf[64];
  for (int i = 0; i <= 5; ++i) {  // axis ticks
    const double v = fmax * i / 5, t = t1 * i / 5;
    std::snprintf(buf, sizeof buf, "%.1f", v);
    cv::putText(img, buf, {8, py(v) + 4}, cv::FONT_HERSHEY_SIMPLEX, 0.4, black, 1, cv::LINE_AA);
    std::snprintf(buf, sizeof buf, "%.2f", t);
    cv::putText(img, buf, {px(t) - (i == 5 ? 30 : 10), H - B + 18}, cv::FONT_HERSHEY_SIMPLEX, 0.4, black, 1, cv::LINE_AA);
  }
  cv::putText(img, "time [s]", {W / 2 - 30, H - 15}, cv::FONT_HERSHEY_SIMPLEX, 0.45, black, 1, cv::LINE_AA);
  cv::putText(img, "total tactile force [N]", {L, T - 8}, cv::FONT_HERSHEY_SIMPLEX, 0.45, black, 1, cv::LINE_AA);
  cv::putText(img, title, {L + 220, T - 8}, cv::FONT_HERSHEY_SIMPLEX, 0.45, black, 1, cv::LINE_AA);
  // State changes as vertical lines (as in Fig. 3.14), labelled with the state entered.
  int label_row = 0;
  for (const auto& v : run.visits) {
    const int x = px(v.enter);
    cv::line(img, {x, T}, {x, H - B}, v.state == run.end_state && run.outcome == "failure" ? red : grey, 1);
    int baseline = 0;
    const int tw = cv::getTextSize(v.state, cv::FONT_HERSHEY_SIMPLEX, 0.35, 1, &baseline).width;
    const int tx = x + 3 + tw > W - R ? x - 3 - tw : x + 3;  // keep labels inside the frame
    cv::putText(img, v.state, {tx, T + 14 + 13 * (label_row++ % 8)}, cv::FONT_HERSHEY_SIMPLEX, 0.35,
                v.state == run.end_state && run.outcome == "failure" ? red : black, 1, cv::LINE_AA);
  }
  std::vector<cv::Point> pts;
  for (std::size_t i = 0; i < f.size(); ++i) pts.push_back({px(run.trace_time[i]), py(f[i])});
  cv::polylines(img, pts, false, blue, 2, cv::LINE_AA);

  util::AtomicOutput out(path);
  std::vector<uchar> png;
  if (!cv::imencode(".png", img, png)) throw IoError(path + ": PNG encoding failed");
  {
    std::FILE* fp = std::fopen(out.temp_path().c_str(), "wb");
    if (!fp) throw IoError(path + ": cannot write");
    const bool ok = std::fwrite(png.data(), 1, png.size(), fp) == png.size();
    if (std::fclose(fp) != 0 || !ok) throw IoError(path + ": write failed");
  }
  out.commit();
}

}  // namespace graspml::action
