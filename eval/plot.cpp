#include "eval/plot.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace semnav::eval {

Status PlotPathsOnGrid(const OccupancyGrid& grid, const std::vector<PlotSeries>& series,
                       const std::string& title, const std::string& path,
                       const std::vector<PlotPolygon>& polygons) {
  if (grid.width <= 0 || grid.height <= 0)
    return MakeError(ErrorCode::kInvalidArgument, "empty occupancy grid");
  // Scale so the longer side is ~1000 px.
  const double scale = std::max(1.0, 1000.0 / std::max(grid.width, grid.height));
  const int margin_top = 66;  // title on the first line, legend on the second
  const int w = static_cast<int>(grid.width * scale);
  const int h = static_cast<int>(grid.height * scale);
  // The grid at one pixel per cell (row 0 is the lowest y: flip so y points up), scaled up.
  cv::Mat cells(grid.height, grid.width, CV_8UC3);
  for (int row = 0; row < grid.height; ++row) {
    for (int col = 0; col < grid.width; ++col) {
      const auto v = grid.At(col, row);
      const unsigned char c = v == OccupancyGrid::kFree      ? 255
                              : v == OccupancyGrid::kUnknown ? 190
                                                             : 40;
      cells.at<cv::Vec3b>(grid.height - 1 - row, col) = cv::Vec3b(c, c, c);
    }
  }
  cv::Mat img(h + margin_top, w, CV_8UC3, cv::Scalar(255, 255, 255));
  cv::resize(cells, img(cv::Rect(0, margin_top, w, h)), cv::Size(w, h), 0, 0, cv::INTER_NEAREST);
  auto to_px = [&](double x, double y) {
    const double cx = (x - grid.origin.x()) / grid.resolution * scale;
    const double cy = (y - grid.origin.y()) / grid.resolution * scale;
    return cv::Point(static_cast<int>(cx), margin_top + static_cast<int>(h - cy));
  };
  for (const auto& poly : polygons) {
    std::vector<cv::Point> pts;
    for (const auto& p : poly.points) pts.push_back(to_px(p.x(), p.y()));
    if (!pts.empty())
      cv::polylines(img, pts, poly.closed, cv::Scalar(poly.b, poly.g, poly.r), 2, cv::LINE_AA);
  }
  int legend_x = 10;
  for (const auto& s : series) {
    const cv::Scalar colour(s.b, s.g, s.r);
    for (size_t i = 1; i < s.poses.size(); ++i)
      cv::line(img, to_px(s.poses[i - 1].x, s.poses[i - 1].y), to_px(s.poses[i].x, s.poses[i].y),
               colour, 2, cv::LINE_AA);
    if (!s.poses.empty()) cv::circle(img, to_px(s.poses.back().x, s.poses.back().y), 5, colour, 2);
    // Legend entries side by side on the line below the title.
    cv::line(img, cv::Point(legend_x, 49), cv::Point(legend_x + 30, 49), colour, 3);
    cv::putText(img, s.label, cv::Point(legend_x + 38, 54), cv::FONT_HERSHEY_SIMPLEX, 0.55,
                cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    legend_x += 160;
  }
  cv::putText(img, title, cv::Point(10, 27), cv::FONT_HERSHEY_SIMPLEX, 0.7, cv::Scalar(0, 0, 0), 2,
              cv::LINE_AA);
  if (!cv::imwrite(path, img)) return MakeError(ErrorCode::kIo, "cannot write " + path);
  return OkStatus();
}

namespace {

// A "nice" tick step (1, 2 or 5 x 10^k) giving about `target` ticks over `range`.
double NiceStep(double range, int target) {
  const double raw = range / std::max(1, target);
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 5.0, 10.0})
    if (raw <= m * mag) return m * mag;
  return 10.0 * mag;
}

void DashedLine(cv::Mat& img, cv::Point2d a, cv::Point2d b, const cv::Scalar& c, int thickness,
                double dash, double gap) {
  const double len = std::hypot(b.x - a.x, b.y - a.y);
  if (len < 1e-9) return;
  const cv::Point2d u((b.x - a.x) / len, (b.y - a.y) / len);
  for (double s = 0; s < len; s += dash + gap) {
    const double e = std::min(len, s + dash);
    cv::line(img, cv::Point(a + u * s), cv::Point(a + u * e), c, thickness, cv::LINE_AA);
  }
}

}  // namespace

Status PlotLines(const std::vector<LineSeries>& series, const LinePlotOptions& o,
                 const std::string& path) {
  double x0 = INFINITY, x1 = -INFINITY, y1 = -INFINITY;
  for (const auto& s : series) {
    if (s.x.size() != s.y.size())
      return MakeError(ErrorCode::kInvalidArgument, "line series '" + s.label + "': x/y sizes");
    for (size_t i = 0; i < s.x.size(); ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) continue;
      x0 = std::min(x0, s.x[i]), x1 = std::max(x1, s.x[i]), y1 = std::max(y1, s.y[i]);
    }
  }
  for (double r : o.y_refs) y1 = std::max(y1, r);
  if (!(x1 > x0) || !(y1 > o.y_min) || o.width < 200 || o.height < 150)
    return MakeError(ErrorCode::kInvalidArgument, "line plot: no data range");
  y1 = o.y_min + 1.05 * (y1 - o.y_min);
  const int left = 70, right = 20, top = 66, bottom = 55;
  const int pw = o.width - left - right, ph = o.height - top - bottom;
  cv::Mat img(o.height, o.width, CV_8UC3, cv::Scalar(255, 255, 255));
  auto px = [&](double x, double y) {
    return cv::Point2d(left + (x - x0) / (x1 - x0) * pw,
                       top + ph - (y - o.y_min) / (y1 - o.y_min) * ph);
  };
  const cv::Scalar black(0, 0, 0), grey(150, 150, 150), light(225, 225, 225);
  char buf[32];
  const double xs = NiceStep(x1 - x0, 10), ys = NiceStep(y1 - o.y_min, 8);
  for (double x = std::ceil(x0 / xs) * xs; x <= x1 + 1e-9; x += xs) {
    cv::line(img, cv::Point(px(x, o.y_min)), cv::Point(px(x, y1)), light, 1);
    std::snprintf(buf, sizeof buf, "%g", x);
    cv::putText(img, buf, cv::Point(px(x, o.y_min)) + cv::Point(-8, 20), cv::FONT_HERSHEY_SIMPLEX,
                0.45, black, 1, cv::LINE_AA);
  }
  for (double y = std::ceil(o.y_min / ys) * ys; y <= y1 + 1e-9; y += ys) {
    cv::line(img, cv::Point(px(x0, y)), cv::Point(px(x1, y)), light, 1);
    std::snprintf(buf, sizeof buf, "%g", y);
    cv::putText(img, buf, cv::Point(px(x0, y)) + cv::Point(-40, 5), cv::FONT_HERSHEY_SIMPLEX, 0.45,
                black, 1, cv::LINE_AA);
  }
  cv::rectangle(img, cv::Point(left, top), cv::Point(left + pw, top + ph), black, 1);
  for (double r : o.y_refs) DashedLine(img, px(x0, r), px(x1, r), grey, 1, 3, 4);
  int legend_x = 10;
  for (const auto& s : series) {
    const cv::Scalar c(s.b, s.g, s.r);
    for (size_t i = 1; i < s.x.size(); ++i) {
      if (s.dashed)
        DashedLine(img, px(s.x[i - 1], s.y[i - 1]), px(s.x[i], s.y[i]), c, 2, 9, 6);
      else
        cv::line(img, cv::Point(px(s.x[i - 1], s.y[i - 1])), cv::Point(px(s.x[i], s.y[i])), c, 2,
                 cv::LINE_AA);
    }
    if (s.markers)
      for (size_t i = 0; i < s.x.size(); ++i)
        cv::circle(img, cv::Point(px(s.x[i], s.y[i])), 3, c, 1, cv::LINE_AA);
    if (s.label.empty()) continue;  // no legend entry
    if (s.dashed)
      DashedLine(img, cv::Point2d(legend_x, 49), cv::Point2d(legend_x + 30, 49), c, 3, 9, 6);
    else
      cv::line(img, cv::Point(legend_x, 49), cv::Point(legend_x + 30, 49), c, 3);
    cv::putText(img, s.label, cv::Point(legend_x + 38, 54), cv::FONT_HERSHEY_SIMPLEX, 0.5, black, 1,
                cv::LINE_AA);
    legend_x += 38 + 9 * static_cast<int>(s.label.size()) + 20;
  }
  cv::putText(img, o.title, cv::Point(10, 27), cv::FONT_HERSHEY_SIMPLEX, 0.7, black, 2,
              cv::LINE_AA);
  cv::putText(img, o.x_label, cv::Point(left + pw / 2 - 60, o.height - 12),
              cv::FONT_HERSHEY_SIMPLEX, 0.55, black, 1, cv::LINE_AA);
  cv::Mat ylab(24, ph, CV_8UC3, cv::Scalar(255, 255, 255));
  cv::putText(ylab, o.y_label, cv::Point(ph / 2 - 50, 18), cv::FONT_HERSHEY_SIMPLEX, 0.55, black, 1,
              cv::LINE_AA);
  cv::rotate(ylab, ylab, cv::ROTATE_90_COUNTERCLOCKWISE);
  ylab.copyTo(img(cv::Rect(2, top, 24, ph)));
  if (!cv::imwrite(path, img)) return MakeError(ErrorCode::kIo, "cannot write " + path);
  return OkStatus();
}

Status PlotScans(const std::vector<ScanPanel>& panels, const ScanPlotOptions& o,
                 const std::string& path) {
  if (panels.empty()) return MakeError(ErrorCode::kInvalidArgument, "no scan panels");
  const int w = o.panel_px, top = 40;
  cv::Mat img(w + top, w * static_cast<int>(panels.size()), CV_8UC3, cv::Scalar(255, 255, 255));
  const cv::Scalar palette[] = {{180, 119, 31}, {14, 127, 255},  {44, 160, 44},  {189, 103, 148},
                                {75, 86, 140},  {194, 119, 227}, {207, 190, 23}, {34, 189, 188}};
  const double scale = 0.5 * w / o.half_width;  // px per m
  for (size_t k = 0; k < panels.size(); ++k) {
    const ScanPanel& p = panels[k];
    // Each panel draws into its own region, so what lies beyond half_width is clipped.
    cv::Mat panel = img(cv::Rect(w * static_cast<int>(k), top, w, w));
    const cv::Point2d c(0.5 * w, 0.5 * w + o.center_x * scale);  // the sensor
    auto px = [&](const Eigen::Vector2d& q) {
      return cv::Point2d(c.x - q.y() * scale, c.y - q.x() * scale);
    };
    for (int r = 1; r <= static_cast<int>(o.half_width + std::abs(o.center_x)); ++r)
      cv::circle(panel, c, static_cast<int>(r * scale), cv::Scalar(225, 225, 225), 1, cv::LINE_AA);
    cv::rectangle(panel, cv::Point(0, 0), cv::Point(w - 1, w - 1), cv::Scalar(200, 200, 200));
    for (const auto& q : p.returns) cv::circle(panel, px(q), 1, cv::Scalar(150, 150, 150), -1);
    for (size_t j = 0; j < p.clusters.size(); ++j)
      for (const auto& q : p.clusters[j])
        cv::circle(panel, px(q), 2, palette[j % 8], -1, cv::LINE_AA);
    for (const auto& q : p.labels)
      cv::circle(panel, px(q), std::max(3, static_cast<int>(o.match_radius * scale)),
                 cv::Scalar(0, 0, 230), 2, cv::LINE_AA);
    for (const auto& q : p.accepted) {
      const cv::Point2d a = px(q);
      cv::line(panel, a + cv::Point2d(-7, -7), a + cv::Point2d(7, 7), cv::Scalar(0, 170, 0), 2);
      cv::line(panel, a + cv::Point2d(-7, 7), a + cv::Point2d(7, -7), cv::Scalar(0, 170, 0), 2);
    }
    cv::circle(panel, c, 4, cv::Scalar(0, 0, 0), -1);
    cv::putText(panel, p.title, cv::Point(8, 18), cv::FONT_HERSHEY_SIMPLEX, 0.45,
                cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  }
  cv::putText(img, o.title, cv::Point(10, 27), cv::FONT_HERSHEY_SIMPLEX, 0.6, cv::Scalar(0, 0, 0),
              1, cv::LINE_AA);
  if (!cv::imwrite(path, img)) return MakeError(ErrorCode::kIo, "cannot write " + path);
  return OkStatus();
}

Status PlotStrips(const std::vector<StripPanel>& panels, const StripPlotOptions& o,
                  const std::string& path) {
  double x0 = INFINITY, x1 = -INFINITY;
  for (const auto& p : panels) {
    if (!(p.y_max > p.y_min)) return MakeError(ErrorCode::kInvalidArgument, "strip: y range");
    for (const auto& s : p.series) {
      if (s.x.size() != s.y.size())
        return MakeError(ErrorCode::kInvalidArgument, "strip series '" + s.label + "': x/y sizes");
      for (double x : s.x)
        if (std::isfinite(x)) x0 = std::min(x0, x), x1 = std::max(x1, x);
    }
  }
  if (panels.empty() || !(x1 > x0) || o.width < 300 || o.panel_height < 80)
    return MakeError(ErrorCode::kInvalidArgument, "strip plot: no data range");
  const int left = 70, right = 20, top = 40, gap = 34, bottom = 45;
  const int pw = o.width - left - right, ph = o.panel_height - gap;
  const int height = top + static_cast<int>(panels.size()) * o.panel_height + bottom;
  cv::Mat img(height, o.width, CV_8UC3, cv::Scalar(255, 255, 255));
  const cv::Scalar black(0, 0, 0), grey(150, 150, 150), light(225, 225, 225);
  const double xs = NiceStep(x1 - x0, 12);
  char buf[32];
  for (size_t k = 0; k < panels.size(); ++k) {
    const StripPanel& p = panels[k];
    const int y_top = top + static_cast<int>(k) * o.panel_height + gap;
    auto px = [&](double x, double y) {
      const double yc = std::clamp(y, p.y_min, p.y_max);
      return cv::Point2d(left + (x - x0) / (x1 - x0) * pw,
                         y_top + ph - (yc - p.y_min) / (p.y_max - p.y_min) * ph);
    };
    for (double x = std::ceil(x0 / xs) * xs; x <= x1 + 1e-9; x += xs) {
      cv::line(img, cv::Point(px(x, p.y_min)), cv::Point(px(x, p.y_max)), light, 1);
      if (k + 1 == panels.size()) {
        std::snprintf(buf, sizeof buf, "%g", x);
        cv::putText(img, buf, cv::Point(px(x, p.y_min)) + cv::Point(-12, 18),
                    cv::FONT_HERSHEY_SIMPLEX, 0.42, black, 1, cv::LINE_AA);
      }
    }
    const double ys = NiceStep(p.y_max - p.y_min, 4);
    for (double y = std::ceil(p.y_min / ys) * ys; y <= p.y_max + 1e-9; y += ys) {
      cv::line(img, cv::Point(px(x0, y)), cv::Point(px(x1, y)), light, 1);
      std::snprintf(buf, sizeof buf, "%g", y);
      cv::putText(img, buf, cv::Point(px(x0, y)) + cv::Point(-40, 5), cv::FONT_HERSHEY_SIMPLEX,
                  0.42, black, 1, cv::LINE_AA);
    }
    for (double r : p.y_refs) DashedLine(img, px(x0, r), px(x1, r), grey, 1, 3, 4);
    cv::rectangle(img, cv::Point(left, y_top), cv::Point(left + pw, y_top + ph), black, 1);
    // Panel title (its y label) and legend on the line above the panel.
    cv::putText(img, p.y_label, cv::Point(left, y_top - 10), cv::FONT_HERSHEY_SIMPLEX, 0.5, black,
                1, cv::LINE_AA);
    int legend_x = left + 16 + 9 * static_cast<int>(p.y_label.size());
    for (const auto& s : p.series) {
      const cv::Scalar c(s.b, s.g, s.r);
      for (size_t i = 0; i < s.x.size(); ++i)
        if (std::isfinite(s.x[i]) && std::isfinite(s.y[i]))
          cv::circle(img, cv::Point(px(s.x[i], s.y[i])), s.radius, c, -1);
      cv::circle(img, cv::Point(legend_x, y_top - 14), 4, c, -1);
      cv::putText(img, s.label, cv::Point(legend_x + 9, y_top - 10), cv::FONT_HERSHEY_SIMPLEX, 0.45,
                  black, 1, cv::LINE_AA);
      legend_x += 9 + 8 * static_cast<int>(s.label.size()) + 22;
    }
  }
  cv::putText(img, o.title, cv::Point(10, 24), cv::FONT_HERSHEY_SIMPLEX, 0.6, black, 1,
              cv::LINE_AA);
  cv::putText(img, o.x_label, cv::Point(left + pw / 2 - 60, height - 8), cv::FONT_HERSHEY_SIMPLEX,
              0.5, black, 1, cv::LINE_AA);
  if (!cv::imwrite(path, img)) return MakeError(ErrorCode::kIo, "cannot write " + path);
  return OkStatus();
}

}  // namespace semnav::eval
