// Test helpers shared by the follow tests: occupancy grids built cell by cell.
#pragma once

#include <Eigen/Core>
#include <cstddef>

#include "semnav/core/types.h"

namespace semnav::follow::testing {

// A free grid of cols x rows 5 cm cells, its lower-left corner at `origin`.
inline OccupancyGrid FreeMap(int cols, int rows, const Eigen::Vector2d& origin) {
  OccupancyGrid map;
  map.resolution = 0.05;
  map.width = cols;
  map.height = rows;
  map.origin = origin;
  map.cells.assign(static_cast<std::size_t>(cols) * rows, OccupancyGrid::kFree);
  return map;
}

// Marks occupied the cells whose centres lie in [x0, x1] x [y0, y1].
inline void Occupy(OccupancyGrid* map, double x0, double x1, double y0, double y1) {
  for (int row = 0; row < map->height; ++row)
    for (int col = 0; col < map->width; ++col) {
      const Eigen::Vector2d c = map->CellCenter(col, row);
      if (c.x() >= x0 && c.x() <= x1 && c.y() >= y0 && c.y() <= y1)
        map->cells[static_cast<std::size_t>(row) * map->width + col] = OccupancyGrid::kOccupied;
    }
}

}  // namespace semnav::follow::testing
