// Moving AI Lab grid benchmark files (https://movingai.com/benchmarks/formats.html), used as
// external ground truth for the grid planner. .map: header lines `type`, `height H`, `width W`,
// `map`, then H rows of W characters ('.' and 'G' passable, everything else blocked). .scen:
// `version 1`, then tab-separated `bucket map width height start_x start_y goal_x goal_y
// optimal_length` with x the column and y the row from the top. CRLF line endings accepted.
#pragma once

#include <Eigen/Core>
#include <string>
#include <string_view>
#include <vector>

#include "semnav/core/nav/grid_astar.h"
#include "semnav/core/status.h"

namespace semnav::nav {

struct MovingAiProblem {
  int bucket = 0;
  std::string map;          // map file named by the scenario
  int map_width = 0;        // cells
  int map_height = 0;       // cells
  Eigen::Vector2i start{0, 0};  // (col, row from top)
  Eigen::Vector2i goal{0, 0};
  double optimal_length = 0.0;  // cells, 8-connected, diagonal sqrt(2), no corner cutting
};

// Row r of the grid is row r of the file (top first); resolution 1, empty cost layer.
Result<TraversabilityGrid> ParseMovingAiMap(std::string_view text);
Result<std::vector<MovingAiProblem>> ParseMovingAiScenario(std::string_view text);
// File wrappers: kIo when the file cannot be read, then as the parsers (kCorrupt on bad content).
Result<TraversabilityGrid> LoadMovingAiMap(const std::string& path);
Result<std::vector<MovingAiProblem>> LoadMovingAiScenario(const std::string& path);

}  // namespace semnav::nav
