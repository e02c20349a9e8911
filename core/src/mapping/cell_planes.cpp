// The cell segmenter of plane_extraction.h (kCells): plane fits on square image cells, region
// growing over planar cells, per-pixel boundary refinement. Pure Eigen.
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "plane_fit_internal.h"

namespace semnav::mapping::internal {

namespace {

// Sums of a point set: count, sum and sum of outer products (sensor frame).
struct Moments {
  double n = 0.0;
  Eigen::Vector3d s = Eigen::Vector3d::Zero();
  Eigen::Matrix3d ss = Eigen::Matrix3d::Zero();

  void Add(const Moments& o) {
    n += o.n;
    s += o.s;
    ss += o.ss;
  }
};

// A least-squares plane n . p + d = 0 (normal towards the sensor origin), the point centroid and
// the mean squared residual along the normal.
struct CellPlane {
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
  double d = 0.0;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  double mse = 0.0;     // m^2
  double spread = 0.0;  // m^2, the middle eigenvalue (smaller in-plane variance)
  bool ok = false;
};

CellPlane FitMoments(const Moments& m) {
  CellPlane p;
  if (m.n < 3) return p;
  p.centroid = m.s / m.n;
  const Eigen::Matrix3d cov = m.ss / m.n - p.centroid * p.centroid.transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es;
  es.computeDirect(cov);
  const Eigen::Vector3d l = es.eigenvalues();  // ascending
  if (!(l[1] > 1e-12)) return p;               // collinear or a single point
  p.normal = es.eigenvectors().col(0).normalized();
  if (p.normal.dot(p.centroid) > 0) p.normal = -p.normal;  // sensor (origin) on the + side
  p.d = -p.normal.dot(p.centroid);
  p.mse = std::max(l[0], 0.0);
  p.spread = l[1];
  p.ok = p.normal.allFinite();
  return p;
}

double SigmaZ(const PlaneExtractionOptions& o, double z) {
  return o.range_sigma0 + o.range_sigma2 * z * z;
}

// Mean squared distance of a point set (moments m, centroid c) to the plane n . p + d = 0.
double PlaneMse(const Moments& m, const Eigen::Vector3d& c, const Eigen::Vector3d& n, double d) {
  const Eigen::Matrix3d cov = m.ss / m.n - c * c.transpose();
  const double off = n.dot(c) + d;
  return std::max(0.0, n.dot(cov * n)) + off * off;
}

// True when the fit's normal is determined: its points spread wider than the noise.
bool NormalCounts(const CellPlane& p, const PlaneExtractionOptions& o) {
  const double s = o.cell_min_extent_factor * SigmaZ(o, std::abs(p.centroid.z()));
  return p.spread >= s * s;
}

// The cell grid: cols x rows cells of side `size` px (the last row / column may be partial).
struct Grid {
  int size = 1, cols = 0, rows = 0, width = 0, height = 0;
  int Cells() const { return cols * rows; }
  int PixelsIn(int cell) const {
    const int cx = cell % cols, cy = cell / cols;
    return (std::min(width, (cx + 1) * size) - cx * size) *
           (std::min(height, (cy + 1) * size) - cy * size);
  }
};

std::vector<Moments> CellMoments(const Grid& g, const std::vector<Eigen::Vector3f>& points) {
  std::vector<Moments> cells(static_cast<size_t>(g.Cells()));
  for (int v = 0; v < g.height; ++v) {
    const Eigen::Vector3f* row = points.data() + static_cast<size_t>(v) * g.width;
    Moments* cell_row = cells.data() + static_cast<size_t>(v / g.size) * g.cols;
    for (int u0 = 0; u0 < g.width; u0 += g.size) {
      // One cell's span of this row, summed in registers first.
      const int u1 = std::min(g.width, u0 + g.size);
      double n = 0, sx = 0, sy = 0, sz = 0, xx = 0, xy = 0, xz = 0, yy = 0, yz = 0, zz = 0;
      for (int u = u0; u < u1; ++u) {
        const Eigen::Vector3f& p = row[u];
        if (!(std::isfinite(p.x()) && std::isfinite(p.y()) && std::isfinite(p.z()))) continue;
        const double x = p.x(), y = p.y(), z = p.z();
        n += 1;
        sx += x, sy += y, sz += z;
        xx += x * x, xy += x * y, xz += x * z, yy += y * y, yz += y * z, zz += z * z;
      }
      if (n == 0) continue;
      Moments& m = cell_row[u0 / g.size];
      m.n += n;
      m.s += Eigen::Vector3d(sx, sy, sz);
      Eigen::Matrix3d o;
      o << xx, xy, xz, xy, yy, yz, xz, yz, zz;
      m.ss += o;
    }
  }
  return cells;
}

// The plane a region grown from `c` starts with: the cell's own when its normal counts, else
// the fit of the planar cells in the smallest block around it (3 x 3, 5 x 5, 7 x 7 cells) whose
// normal counts, if that block is planar.
CellPlane SeedPlane(const Grid& g, int c, const std::vector<Moments>& moments,
                    const std::vector<CellPlane>& planes, const PlaneExtractionOptions& o) {
  const CellPlane& own = planes[static_cast<size_t>(c)];
  if (NormalCounts(own, o)) return own;
  const int cx = c % g.cols, cy = c / g.cols;
  for (int radius = 1; radius <= 3; ++radius) {
    Moments block;
    for (int y = std::max(0, cy - radius); y <= std::min(g.rows - 1, cy + radius); ++y)
      for (int x = std::max(0, cx - radius); x <= std::min(g.cols - 1, cx + radius); ++x)
        if (planes[static_cast<size_t>(y * g.cols + x)].ok)
          block.Add(moments[static_cast<size_t>(y * g.cols + x)]);
    CellPlane p = FitMoments(block);
    const double limit = o.cell_planarity_factor * SigmaZ(o, std::abs(p.centroid.z()));
    if (!p.ok || p.mse > limit * limit) break;  // the block spans more than one surface
    if (NormalCounts(p, o)) return p;
  }
  return CellPlane{};
}

// Grows regions over the planar cells, flattest seeds first; region index per cell (-1: none).
// A cell reached from a cell of the region joins when its normal (if it counts) is within
// cell_angle_threshold and its points' RMS distance within cell_planarity_factor * sigma_z of
// the plane of that cell (both normals count) or of the region (refitted as it grows).
std::vector<int> GrowRegions(const Grid& g, const std::vector<Moments>& moments,
                             const std::vector<CellPlane>& planes, const PlaneExtractionOptions& o,
                             int* region_count) {
  const int n = g.Cells();
  std::vector<int> seeds;
  std::vector<double> flatness(static_cast<size_t>(n), 0.0);
  for (int c = 0; c < n; ++c) {
    const auto& p = planes[static_cast<size_t>(c)];
    if (!p.ok) continue;
    seeds.push_back(c);
    const double s = SigmaZ(o, std::abs(p.centroid.z()));
    flatness[static_cast<size_t>(c)] = p.mse / (s * s);  // relative to the depth noise
  }
  std::sort(seeds.begin(), seeds.end(), [&](int a, int b) {
    const double fa = flatness[static_cast<size_t>(a)], fb = flatness[static_cast<size_t>(b)];
    return fa < fb || (fa == fb && a < b);
  });
  const double cos_angle = std::cos(o.cell_angle_threshold);
  const double f2 = o.cell_planarity_factor * o.cell_planarity_factor;
  std::vector<int> label(static_cast<size_t>(n), -1);
  std::vector<int> queue;
  *region_count = 0;
  for (const int seed : seeds) {
    if (label[static_cast<size_t>(seed)] >= 0) continue;
    CellPlane region = SeedPlane(g, seed, moments, planes, o);
    if (!region.ok) continue;
    const int r = (*region_count)++;
    Moments sum = moments[static_cast<size_t>(seed)];
    label[static_cast<size_t>(seed)] = r;
    queue.assign(1, seed);
    for (size_t qi = 0; qi < queue.size(); ++qi) {
      const int c = queue[qi];
      const int cx = c % g.cols, cy = c / g.cols;
      const int nbrs[4][2] = {{cx - 1, cy}, {cx + 1, cy}, {cx, cy - 1}, {cx, cy + 1}};
      for (const auto& nb : nbrs) {
        if (nb[0] < 0 || nb[1] < 0 || nb[0] >= g.cols || nb[1] >= g.rows) continue;
        const int j = nb[1] * g.cols + nb[0];
        const CellPlane& p = planes[static_cast<size_t>(j)];
        if (!p.ok || label[static_cast<size_t>(j)] >= 0) continue;
        // Compared with the cell it is reached from when both normals count (so a slightly
        // warped surface grows on, as with per-pixel comparisons), else with the region.
        const CellPlane& from = planes[static_cast<size_t>(c)];
        const bool local = NormalCounts(p, o) && NormalCounts(from, o);
        const CellPlane& ref = local ? from : region;
        if (NormalCounts(p, o) && p.normal.dot(ref.normal) < cos_angle) continue;
        const double s = SigmaZ(o, std::abs(p.centroid.z()));
        if (PlaneMse(moments[static_cast<size_t>(j)], p.centroid, ref.normal, ref.d) > f2 * s * s)
          continue;
        label[static_cast<size_t>(j)] = r;
        sum.Add(moments[static_cast<size_t>(j)]);
        if (const CellPlane refit = FitMoments(sum); refit.ok && NormalCounts(refit, o))
          region = refit;
        queue.push_back(j);
      }
    }
  }
  return label;
}

// Merges regions of one plane that growing left apart (split by a seam of non-planar cells or
// by the order of the seeds): two regions whose cells come within two cells of each other,
// with normals within cell_angle_threshold and each one's centroid within
// cell_planarity_factor * sigma_z of the other's plane. Relabels `label` (regions renumbered).
void MergeRegions(const Grid& g, const std::vector<Moments>& moments,
                  const PlaneExtractionOptions& o, std::vector<int>* label, int* count) {
  std::vector<Moments> sums(static_cast<size_t>(*count));
  for (int c = 0; c < g.Cells(); ++c)
    if (const int r = (*label)[static_cast<size_t>(c)]; r >= 0)
      sums[static_cast<size_t>(r)].Add(moments[static_cast<size_t>(c)]);
  std::vector<CellPlane> planes(sums.size());
  for (size_t r = 0; r < sums.size(); ++r) planes[r] = FitMoments(sums[r]);
  std::vector<int> parent(sums.size());
  for (size_t r = 0; r < parent.size(); ++r) parent[r] = static_cast<int>(r);
  auto find = [&](int r) {
    while (parent[static_cast<size_t>(r)] != r)
      r = parent[static_cast<size_t>(r)] =
          parent[static_cast<size_t>(parent[static_cast<size_t>(r)])];
    return r;
  };
  const double cos_angle = std::cos(o.cell_angle_threshold);
  auto coplanar = [&](const CellPlane& a, const CellPlane& b) {
    if (!a.ok || !b.ok || a.normal.dot(b.normal) < cos_angle) return false;
    const double fa = o.cell_planarity_factor * SigmaZ(o, std::abs(a.centroid.z()));
    const double fb = o.cell_planarity_factor * SigmaZ(o, std::abs(b.centroid.z()));
    return std::abs(b.normal.dot(a.centroid) + b.d) <= fa &&
           std::abs(a.normal.dot(b.centroid) + a.d) <= fb;
  };
  for (int c = 0; c < g.Cells(); ++c) {
    const int a = (*label)[static_cast<size_t>(c)];
    if (a < 0) continue;
    const int cx = c % g.cols, cy = c / g.cols;
    for (int y = cy; y <= std::min(g.rows - 1, cy + 2); ++y)
      for (int x = std::max(0, cx - 2); x <= std::min(g.cols - 1, cx + 2); ++x) {
        const int b = (*label)[static_cast<size_t>(y * g.cols + x)];
        if (b < 0 || b == a) continue;
        const int ra = find(a), rb = find(b);
        if (ra != rb && coplanar(planes[static_cast<size_t>(a)], planes[static_cast<size_t>(b)]))
          parent[static_cast<size_t>(std::max(ra, rb))] = std::min(ra, rb);
      }
  }
  std::vector<int> renumber(sums.size(), -1);
  int next = 0;
  for (size_t r = 0; r < sums.size(); ++r)
    if (find(static_cast<int>(r)) == static_cast<int>(r)) renumber[r] = next++;
  for (int& l : *label)
    if (l >= 0) l = renumber[static_cast<size_t>(find(l))];
  *count = next;
}

}  // namespace

std::vector<std::vector<int>> SegmentCells(int width, int height,
                                           const std::vector<Eigen::Vector3f>& points,
                                           const PlaneExtractionOptions& o) {
  Grid g;
  g.size = o.cell_size;
  g.width = width;
  g.height = height;
  g.cols = (width + g.size - 1) / g.size;
  g.rows = (height + g.size - 1) / g.size;
  const std::vector<Moments> moments = CellMoments(g, points);

  // Planar cells: enough depth, a non-degenerate fit within the noise at their depth.
  std::vector<CellPlane> planes(moments.size());
  for (int c = 0; c < g.Cells(); ++c) {
    const Moments& m = moments[static_cast<size_t>(c)];
    if (m.n < 3 || m.n < o.cell_min_valid_fraction * g.PixelsIn(c)) continue;
    CellPlane p = FitMoments(m);
    if (!p.ok) continue;
    const double limit = o.cell_planarity_factor * SigmaZ(o, std::abs(p.centroid.z()));
    if (p.mse <= limit * limit) planes[static_cast<size_t>(c)] = p;
  }
  int count = 0;
  std::vector<int> label = GrowRegions(g, moments, planes, o, &count);
  MergeRegions(g, moments, o, &label, &count);

  // Each region's plane from its cells' summed moments, and its cells dilated by
  // refine_reach_cells.
  std::vector<Moments> sums(static_cast<size_t>(count));
  std::vector<std::vector<int>> cells(static_cast<size_t>(count));
  for (int c = 0; c < g.Cells(); ++c)
    if (const int r = label[static_cast<size_t>(c)]; r >= 0) {
      sums[static_cast<size_t>(r)].Add(moments[static_cast<size_t>(c)]);
      cells[static_cast<size_t>(r)].push_back(c);
    }
  std::vector<int> stamp(static_cast<size_t>(g.Cells()), -1);
  std::vector<int> pixel_label(points.size(), -1);
  std::vector<float> pixel_dist(points.size(), std::numeric_limits<float>::infinity());
  for (int r = 0; r < count; ++r) {
    const Moments& sum = sums[static_cast<size_t>(r)];
    // Too few points even before refinement can add a border of one cell: not a plane.
    if (sum.n * 9 < o.min_inliers) continue;
    const CellPlane plane = FitMoments(sum);
    if (!plane.ok) continue;
    const Eigen::Vector3f n = plane.normal.cast<float>();
    const float d = static_cast<float>(plane.d);
    const float s0 = static_cast<float>(o.range_sigma0), s2 = static_cast<float>(o.range_sigma2);
    const float f = static_cast<float>(o.refine_distance_factor);
    for (const int c : cells[static_cast<size_t>(r)]) {
      const int cx = c % g.cols, cy = c / g.cols;
      const int reach = o.refine_reach_cells;
      for (int y = std::max(0, cy - reach); y <= std::min(g.rows - 1, cy + reach); ++y)
        for (int x = std::max(0, cx - reach); x <= std::min(g.cols - 1, cx + reach); ++x) {
          const int k = y * g.cols + x;
          if (stamp[static_cast<size_t>(k)] == r) continue;
          stamp[static_cast<size_t>(k)] = r;
          const int v1 = std::min(height, (y + 1) * g.size), u1 = std::min(width, (x + 1) * g.size);
          for (int v = y * g.size; v < v1; ++v)
            for (int u = x * g.size; u < u1; ++u) {
              const size_t i = static_cast<size_t>(v) * width + u;
              const Eigen::Vector3f& p = points[i];
              const float dist = std::abs(n.dot(p) + d);  // NaN for a non-finite point
              const float z = p.z();
              if (dist <= f * (s0 + s2 * z * z) && dist < pixel_dist[i]) {
                pixel_dist[i] = dist;
                pixel_label[i] = r;
              }
            }
        }
    }
  }
  // Each region's pixels (ascending) and how many of them lie in its own cells: a region
  // that keeps less than cell_min_kept_fraction of its cells' points is a fit across a crease
  // or a depth edge (its pixels belong to the planes on either side) and is dropped.
  std::vector<std::vector<int>> out(static_cast<size_t>(count));
  std::vector<size_t> own(static_cast<size_t>(count), 0);
  std::vector<int> cell_col(static_cast<size_t>(width));
  for (int u = 0; u < width; ++u) cell_col[static_cast<size_t>(u)] = u / g.size;
  for (int v = 0; v < height; ++v) {
    const int* row_label = pixel_label.data() + static_cast<size_t>(v) * width;
    const int* cell_label = label.data() + static_cast<size_t>(v / g.size) * g.cols;
    for (int u = 0; u < width; ++u) {
      const int r = row_label[u];
      if (r < 0) continue;
      out[static_cast<size_t>(r)].push_back(v * width + u);
      own[static_cast<size_t>(r)] += cell_label[cell_col[static_cast<size_t>(u)]] == r;
    }
  }
  for (int r = 0; r < count; ++r)
    if (static_cast<double>(own[static_cast<size_t>(r)]) <
        o.cell_min_kept_fraction * sums[static_cast<size_t>(r)].n)
      out[static_cast<size_t>(r)].clear();
  std::erase_if(out, [&](const std::vector<int>& r) {
    return r.size() < static_cast<size_t>(o.min_inliers);
  });
  return out;
}

}  // namespace semnav::mapping::internal
