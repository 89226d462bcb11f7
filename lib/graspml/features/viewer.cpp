#include "graspml/features/viewer.hpp"

#include <algorithm>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "graspml/util/atomic_file.hpp"
#include "graspml/util/config.hpp"
#include "graspml/util/error.hpp"

namespace graspml::features {

namespace {
int colormap_id(const std::string& name) {
  if (name == "viridis") return cv::COLORMAP_VIRIDIS;
  if (name == "jet") return cv::COLORMAP_JET;
  if (name == "hot") return cv::COLORMAP_HOT;
  if (name == "gray" || name == "grey") return -1;
  const std::string hint = util::did_you_mean(name, {"viridis", "jet", "hot", "gray"});
  throw UsageError("unknown colormap '" + name + "'" + (hint.empty() ? "" : " (did you mean '" + hint + "'?)") +
                   "; use viridis, jet, hot or gray");
}

cv::Mat colorize(const cv::Mat& gray8, int cmap) {
  cv::Mat out;
  if (cmap < 0) cv::cvtColor(gray8, out, cv::COLOR_GRAY2BGR);
  else cv::applyColorMap(gray8, out, cmap);
  return out;
}
}  // namespace

cv::Mat render_tactile(const data::HandSpec& hand, const data::GraspSequence& seq, std::size_t t, const ViewOptions& opt) {
  const int cmap = colormap_id(opt.colormap);
  if (t >= seq.length())
    throw UsageError("sequence '" + seq.id + "' has " + std::to_string(seq.length()) + " samples; --time " +
                     std::to_string(t) + " is out of range (0.." + std::to_string(seq.length() - 1) + " or 'last')");
  if (hand.sensors.empty()) throw UsageError("hand '" + hand.name + "' has no tactile sensors to show");
  const int px = std::clamp(opt.taxel_px, 2, 200);
  const int label_h = 22, pad = 12;

  // Colour scale per sensor.
  double frame_max = 0;
  for (std::size_t s = 0; s < hand.sensors.size(); ++s) {
    const auto f = seq.frame(hand, s, t);
    if (f.size()) frame_max = std::max(frame_max, static_cast<double>(f.maxCoeff()));
  }
  auto scale_of = [&](std::size_t s) {
    if (opt.max_value > 0) return opt.max_value;
    if (hand.sensors[s].full_scale > 0) return hand.sensors[s].full_scale;
    return frame_max > 0 ? frame_max : 1.0;
  };

  bool use_view = true;
  int grid_rows = 1, grid_cols = 0, max_r = 0, max_c = 0;
  for (const auto& s : hand.sensors) {
    use_view &= s.view_row >= 0 && s.view_col >= 0;
    max_r = std::max(max_r, s.rows);
    max_c = std::max(max_c, s.cols);
  }
  std::vector<std::pair<int, int>> cell(hand.sensors.size());
  for (std::size_t s = 0; s < hand.sensors.size(); ++s) {
    cell[s] = use_view ? std::make_pair(hand.sensors[s].view_row, hand.sensors[s].view_col)
                       : std::make_pair(0, static_cast<int>(s));
    grid_rows = std::max(grid_rows, cell[s].first + 1);
    grid_cols = std::max(grid_cols, cell[s].second + 1);
  }
  const int cell_w = std::max(max_c * px, 90) + pad, cell_h = max_r * px + label_h + pad;
  const int bar_w = 70, title_h = 30;
  const int bar_min = 80;
  const int W = grid_cols * cell_w + pad + bar_w,
            H = std::max(title_h + grid_rows * cell_h + pad, title_h + label_h + bar_min + pad + 10);
  cv::Mat img(H, W, CV_8UC3, cv::Scalar(255, 255, 255));

  for (std::size_t s = 0; s < hand.sensors.size(); ++s) {
    const auto& sen = hand.sensors[s];
    const auto f = seq.frame(hand, s, t);
    cv::Mat g(sen.rows, sen.cols, CV_8U);
    const double sc = scale_of(s);
    for (int r = 0; r < sen.rows; ++r)
      for (int c = 0; c < sen.cols; ++c)
        g.at<unsigned char>(r, c) = static_cast<unsigned char>(std::lround(std::clamp(f(r, c) / sc, 0.0, 1.0) * 255.0));
    cv::Mat big;
    cv::resize(g, big, cv::Size(sen.cols * px, sen.rows * px), 0, 0, cv::INTER_NEAREST);
    cv::Mat col = colorize(big, cmap);
    if (opt.grid && px >= 6) {
      for (int r = 1; r < sen.rows; ++r) cv::line(col, {0, r * px}, {sen.cols * px, r * px}, cv::Scalar(90, 90, 90), 1);
      for (int c = 1; c < sen.cols; ++c) cv::line(col, {c * px, 0}, {c * px, sen.rows * px}, cv::Scalar(90, 90, 90), 1);
    }
    const int x0 = pad + cell[s].second * cell_w + (cell_w - pad - sen.cols * px) / 2;
    const int y0 = title_h + cell[s].first * cell_h + label_h;
    col.copyTo(img(cv::Rect(x0, y0, col.cols, col.rows)));
    cv::rectangle(img, cv::Rect(x0 - 1, y0 - 1, col.cols + 2, col.rows + 2), cv::Scalar(0, 0, 0), 1);
    cv::putText(img, sen.name, {pad + cell[s].second * cell_w, y0 - 7}, cv::FONT_HERSHEY_SIMPLEX, 0.42,
                cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  }
  // Colour bar (0 .. scale of the first sensor; all sensors share it unless full scales differ).
  const int bx = W - bar_w + 8, by = title_h + label_h, bh = std::max(bar_min, H - by - pad - 10);
  cv::Mat ramp(bh, 1, CV_8U);
  for (int y = 0; y < bh; ++y) ramp.at<unsigned char>(y, 0) = static_cast<unsigned char>(255 - (255 * y) / std::max(bh - 1, 1));
  cv::Mat rampc = colorize(ramp, cmap), rampw;
  cv::resize(rampc, rampw, cv::Size(16, bh), 0, 0, cv::INTER_NEAREST);
  rampw.copyTo(img(cv::Rect(bx, by, 16, bh)));
  cv::putText(img, cv::format("%g", scale_of(0)), {bx, by - 6}, cv::FONT_HERSHEY_SIMPLEX, 0.38, cv::Scalar(0, 0, 0), 1,
              cv::LINE_AA);
  cv::putText(img, "0", {bx + 20, by + bh}, cv::FONT_HERSHEY_SIMPLEX, 0.38, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  const std::string title = seq.id + "  t=" + std::to_string(t) + "/" + std::to_string(seq.length() - 1) + "  " +
                            data::label_name(seq.label) + (seq.object.empty() ? "" : "  " + seq.object);
  cv::putText(img, title, {pad, 20}, cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  return img;
}

void write_png(const std::string& path, const cv::Mat& img) {
  std::vector<unsigned char> png;
  if (!cv::imencode(".png", img, png)) throw IoError("cannot encode PNG for " + path);
  util::write_text_atomic(path, std::string(png.begin(), png.end()));
}

}  // namespace graspml::features
