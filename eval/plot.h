// PNG plots for semnav-eval (OpenCV drawing): paths over the occupancy grid.
#pragma once

#include <string>
#include <vector>

#include "semnav/core/status.h"
#include "semnav/core/types.h"

namespace semnav::eval {

struct PlotSeries {
  std::string label;
  std::vector<Pose2> poses;           // map frame
  unsigned char b = 0, g = 0, r = 0;  // line colour
};

// A closed polygon (or a segment / polyline when closed = false) drawn under the paths.
struct PlotPolygon {
  std::vector<Eigen::Vector2d> points;  // map frame
  unsigned char b = 0, g = 0, r = 0;
  bool closed = true;
};

// Draws the grid (free white, occupied black, unknown grey) with the series on top, a legend and
// a title, and writes it as PNG.
Status PlotPathsOnGrid(const OccupancyGrid& grid, const std::vector<PlotSeries>& series,
                       const std::string& title, const std::string& path,
                       const std::vector<PlotPolygon>& polygons = {});

// A line plot (x/y axes with ticks): one polyline per series, optionally dashed, with a
// legend; horizontal reference lines (dotted grey) at y_refs.
struct LineSeries {
  std::string label;         // empty: no legend entry
  std::vector<double> x, y;  // same size
  unsigned char b = 0, g = 0, r = 0;
  bool dashed = false;
  bool markers = true;  // small circles at the data points
};

struct LinePlotOptions {
  std::string title, x_label, y_label;
  std::vector<double> y_refs;
  double y_min = 0.0;             // y axis lower bound; the upper bound is the data maximum (+5%)
  int width = 900, height = 620;  // px
};

Status PlotLines(const std::vector<LineSeries>& series, const LinePlotOptions& options,
                 const std::string& path);

// Laser scans seen from above, one panel each (sensor at the centre, x forward = up, y left =
// left): every return (grey dots), the clusters (one colour each), labelled points (red rings
// of `match_radius`) and accepted detections (green crosses); panels side by side.
struct ScanPanel {
  std::string title;
  std::vector<Eigen::Vector2d> returns;                // m, sensor frame
  std::vector<std::vector<Eigen::Vector2d>> clusters;  // m, sensor frame
  std::vector<Eigen::Vector2d> labels;                 // m
  std::vector<Eigen::Vector2d> accepted;               // m
};
struct ScanPlotOptions {
  std::string title;
  double half_width = 5.0;     // m shown either side of the panel centre
  double center_x = 0.0;       // m, sensor-frame x (forward) at the panel centre
  double match_radius = 0.15;  // m, radius of the label rings
  int panel_px = 560;          // px, side of one panel
};
Status PlotScans(const std::vector<ScanPanel>& panels, const ScanPlotOptions& options,
                 const std::string& path);

// Panels stacked over one shared x axis (e.g. scan index), each a scatter of point series with
// its own y range: for long recordings where a line per object would be unreadable.
struct StripSeries {
  std::string label;
  std::vector<double> x, y;  // same size; non-finite points are skipped
  unsigned char b = 0, g = 0, r = 0;
  int radius = 1;  // px, dot radius
};
struct StripPanel {
  std::string y_label;
  double y_min = 0.0, y_max = 1.0;  // the panel's y range (points outside are clipped)
  std::vector<StripSeries> series;
  std::vector<double> y_refs;  // dotted grey horizontal lines
};
struct StripPlotOptions {
  std::string title, x_label;
  int width = 1400;        // px
  int panel_height = 230;  // px per panel
};
Status PlotStrips(const std::vector<StripPanel>& panels, const StripPlotOptions& options,
                  const std::string& path);

}  // namespace semnav::eval
