#include "graspml/plan/plot.hpp"

#include <cmath>
#include <cstdio>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "graspml/util/error.hpp"

namespace graspml::plan {
namespace {
constexpr double kDeg = 3.14159265358979323846 / 180.0;

struct Frame {
  PlotView v;
  cv::Rect area;  // plotting area in pixels
  cv::Point to_px(double x, double y) const {
    const double fx = (x - v.x_min) / (v.x_max - v.x_min), fy = (y - v.y_min) / (v.y_max - v.y_min);
    return {area.x + static_cast<int>(std::lround(fx * area.width)),
            area.y + area.height - static_cast<int>(std::lround(fy * area.height))};
  }
};

double nice_step(double range) {
  const double raw = range / 6.0;
  const double p = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 5.0, 10.0})
    if (m * p >= raw) return m * p;
  return 10 * p;
}

void draw_panel(cv::Mat& img, const cv::Rect& box, const PoseMatrix& particles, const PlotView& view,
                const PlotItems& items) {
  const int margin_l = 46, margin_b = 30, margin_t = 26, margin_r = 10;
  Frame f{view, cv::Rect(box.x + margin_l, box.y + margin_t, box.width - margin_l - margin_r,
                         box.height - margin_t - margin_b)};
  const cv::Scalar black(0, 0, 0), grey(200, 200, 200), green(0, 160, 0), blue(200, 60, 0), red(0, 0, 230);
  cv::rectangle(img, f.area, black, 1);
  // Ticks and grid.
  const double sx = nice_step(view.x_max - view.x_min), sy = nice_step(view.y_max - view.y_min);
  for (double x = std::ceil(view.x_min / sx) * sx; x <= view.x_max + 1e-9; x += sx) {
    const cv::Point p = f.to_px(x, view.y_min);
    cv::line(img, {p.x, f.area.y}, {p.x, f.area.y + f.area.height}, grey, 1);
    char b[32];
    std::snprintf(b, sizeof b, "%g", std::abs(x) < 1e-12 ? 0.0 : x);
    cv::putText(img, b, {p.x - 12, p.y + 16}, cv::FONT_HERSHEY_SIMPLEX, 0.4, black, 1, cv::LINE_AA);
  }
  for (double y = std::ceil(view.y_min / sy) * sy; y <= view.y_max + 1e-9; y += sy) {
    const cv::Point p = f.to_px(view.x_min, y);
    cv::line(img, {f.area.x, p.y}, {f.area.x + f.area.width, p.y}, grey, 1);
    char b[32];
    std::snprintf(b, sizeof b, "%g", std::abs(y) < 1e-12 ? 0.0 : y);
    cv::putText(img, b, {box.x + 4, p.y + 4}, cv::FONT_HERSHEY_SIMPLEX, 0.4, black, 1, cv::LINE_AA);
  }
  cv::putText(img, "x", {f.area.x + f.area.width - 10, box.y + box.height - 6}, cv::FONT_HERSHEY_SIMPLEX, 0.45,
              black, 1, cv::LINE_AA);
  cv::putText(img, "y", {box.x + 4, box.y + margin_t - 8}, cv::FONT_HERSHEY_SIMPLEX, 0.45, black, 1, cv::LINE_AA);
  cv::putText(img, items.title, {f.area.x, box.y + 17}, cv::FONT_HERSHEY_SIMPLEX, 0.45, black, 1, cv::LINE_AA);

  auto inside = [&](const cv::Point& p) { return f.area.contains(p); };
  // Orientation lines for a quarter of the particles (as in Fig. 5.5), then dots.
  for (Eigen::Index i = 0; i < particles.rows(); i += 4) {
    const double x = particles(i, 0), y = particles(i, 1), t = particles(i, 2) * kDeg;
    const double h = 0.5 * items.orientation_length;
    cv::Point a = f.to_px(x - h * std::cos(t), y - h * std::sin(t)), b = f.to_px(x + h * std::cos(t), y + h * std::sin(t));
    if (cv::clipLine(f.area, a, b)) cv::line(img, a, b, blue, 1, cv::LINE_AA);
  }
  for (Eigen::Index i = 0; i < particles.rows(); ++i) {
    const cv::Point p = f.to_px(particles(i, 0), particles(i, 1));
    if (inside(p)) cv::circle(img, p, 2, green, cv::FILLED, cv::LINE_AA);
  }
  if (items.grasp) {
    // The executed grasp: its centre and a short piece of the closing axis
    // (the jaws themselves are a full object width away, outside this view).
    const Pose& g = *items.grasp;
    const double t = g[2] * kDeg;
    const double nx = -std::sin(t), ny = std::cos(t);
    cv::Point a = f.to_px(g[0] - 0.35 * nx, g[1] - 0.35 * ny), b = f.to_px(g[0] + 0.35 * nx, g[1] + 0.35 * ny);
    if (cv::clipLine(f.area, a, b)) cv::line(img, a, b, black, 2, cv::LINE_AA);
    const cv::Point c = f.to_px(g[0], g[1]);
    if (inside(c)) cv::circle(img, c, 5, black, 1, cv::LINE_AA);
  }
  if (items.true_pose) {
    const cv::Point p = f.to_px((*items.true_pose)[0], (*items.true_pose)[1]);
    if (inside(p)) cv::drawMarker(img, p, red, cv::MARKER_CROSS, 16, 2, cv::LINE_AA);
  }
}

std::string encode(const cv::Mat& img) {
  std::vector<unsigned char> buf;
  if (!cv::imencode(".png", img, buf)) throw IoError("cannot encode PNG");
  return std::string(buf.begin(), buf.end());
}
}  // namespace

std::string particles_csv(const PoseMatrix& particles) {
  std::string out = "x,y,theta\n";
  char buf[96];
  for (Eigen::Index i = 0; i < particles.rows(); ++i) {
    std::snprintf(buf, sizeof buf, "%.9g,%.9g,%.9g\n", particles(i, 0), particles(i, 1), particles(i, 2));
    out += buf;
  }
  return out;
}

PlotView PlotView::around(const Pose& center, double half) {
  return {center[0] - half, center[0] + half, center[1] - half, center[1] + half};
}

std::string render_particles_png(const PoseMatrix& particles, const PlotView& view, const PlotItems& items, int width,
                                 int height) {
  cv::Mat img(height, width, CV_8UC3, cv::Scalar(255, 255, 255));
  draw_panel(img, cv::Rect(0, 0, width, height), particles, view, items);
  return encode(img);
}

std::string render_panels_png(const std::vector<PoseMatrix>& particles, const std::vector<PlotItems>& items,
                              const PlotView& view, int panel) {
  const int n = static_cast<int>(particles.size());
  cv::Mat img(panel, panel * std::max(1, n), CV_8UC3, cv::Scalar(255, 255, 255));
  for (int i = 0; i < n; ++i)
    draw_panel(img, cv::Rect(i * panel, 0, panel, panel), particles[static_cast<std::size_t>(i)], view,
               items[static_cast<std::size_t>(i)]);
  return encode(img);
}

}  // namespace graspml::plan
