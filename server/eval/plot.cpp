#include "eval/plot.h"

#include <algorithm>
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
      const unsigned char c = v == OccupancyGrid::kFree ? 255 : v == OccupancyGrid::kUnknown ? 190 : 40;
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

}  // namespace semnav::eval
