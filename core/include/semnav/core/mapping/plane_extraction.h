// Plane landmarks from RGB-D clouds (paper §3.1): planar regions segmented in the organized
// cloud, a least-squares refit of each plane on its inliers, the convex hull of the inliers
// projected onto the plane and a coefficient covariance. Two segmenters find the regions:
//  - kCells: the image is cut into square cells; each cell with enough depth gets
//    a least-squares plane and is planar when its RMS residual is within a multiple of the depth
//    noise sigma_z(z) at its depth; regions grow from the flattest cells over neighbouring planar
//    cells whose points fit the region's running plane (refitted from the summed cell moments)
//    within that multiple, and whose normal agrees with it. A normal counts only from a fit
//    wider than the noise: far cells, whose depth noise exceeds their width, are seeded with the
//    plane of the smallest block of cells around them (3 x 3 to 7 x 7) wide enough, and join by
//    their residual alone;
//    the boundary is refined per pixel: every finite pixel of a region's cells and of the cells
//    around them (refine_reach_cells) joins the nearest region plane within a multiple of sigma_z(its depth); a
//    region left with too few of its own cells' points (a fit across a crease) is dropped. All
//    tolerances scale with the depth noise, so far, noisy planes are found too. In the manner
//    of CAPE (Proenca & Gao, IROS 2018).
//  - kPcl (the default): PCL's integral-image normals + OrganizedMultiPlaneSegmentation (fixed
//    tolerances); the cross-check of kCells. Planes come out in the BASE
// frame as PlaneMeasurement (semnav/core/mapping/measurements.h), normals oriented towards the
// sensor (the sensor origin is on the positive side: n . o + d > 0).
//
// Covariance model (documented contract for the back end): each inlier is the true plane point
// plus isotropic noise sigma along the normal, sigma^2 = max(residual variance of the fit,
// sigma_z(mean depth)^2) with the camera's range model sigma_z(z) = range_sigma0 +
// range_sigma2 * z^2. With N_eff = min(N, max_effective_inliers) independent points (neighbouring
// depth pixels are correlated, so N is capped) and in-plane scatter eigenvalues l1, l2 (m^2)
// along axes e1, e2, the normal tilts by theta_i ~ N(0, sigma^2 / (N_eff l_i)) about e_i and the
// centroid offset along n by s ~ N(0, sigma^2 / N_eff). Linearizing n = n0 + th1 e1 + th2 e2,
// d = -n . c gives Cov[a b c d] = J diag(...) J^T with J = [[e1 e2 0]; [-e1.c -e2.c -1]]
// (rank 3: no variance along the unit-norm constraint direction), plus 1e-12 * I so it inverts.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <vector>

#include "semnav/core/mapping/measurements.h"
#include "semnav/core/status.h"
#include "semnav/core/types.h"

namespace semnav::mapping {

enum class PlaneSegmenter { kCells, kPcl };

struct PlaneExtractionOptions {
  // kPcl stays the default until the cell planes pass `semnav-eval slam` (they split the lab
  // tables into several landmarks there); kCells is selected explicitly.
  PlaneSegmenter segmenter = PlaneSegmenter::kPcl;
  // Cell segmenter (kCells); sigma_z is the range model below.
  int cell_size = 10;                    // px, side of the square image cells
  double cell_min_valid_fraction = 0.5;  // finite pixels of a cell needed to fit it (0..1]
  double cell_planarity_factor = 2.0;    // RMS residual <= f * sigma_z(depth): of a planar cell
                                         // about its own plane, of a joining cell about the region's
  double cell_min_extent_factor = 2.0;   // a fit's normal counts when its smaller in-plane
                                         // spread (sqrt of the middle eigenvalue) >= f * sigma_z
  double cell_angle_threshold = 0.1745;  // rad (10 deg), cell normal (when it counts) vs region's
  double refine_distance_factor = 3.0;   // pixel joins a plane within f * sigma_z(pixel depth)
  int refine_reach_cells = 1;            // cells, how far around a region pixels may join it
  double cell_min_kept_fraction = 0.6;   // of its cells' points a region keeps after refinement
  // Integral-image normal estimation (kPcl; PCL, AVERAGE_3D_GRADIENT).
  float normal_max_depth_change = 0.02f;  // m, depth jump that breaks smoothing (factor, PCL)
  float normal_smoothing_size = 20.0f;    // px, smoothing window
  bool depth_dependent_smoothing = true;  // window grows with depth (noise grows as z^2)
  // OrganizedMultiPlaneSegmentation (kPcl); min_inliers applies to both segmenters.
  int min_inliers = 2000;               // points per plane (before the refit)
  double angular_threshold = 0.0524;    // rad (3 deg), normal difference between neighbours
  double distance_threshold = 0.02;     // m, plane-offset difference between neighbours
  double max_curvature = 0.01;          // surface curvature above which a pixel is not planar
  bool pcl_refine = true;               // PCL's refinement pass (segmentAndRefine)
  // Least-squares refit on the region's inliers, with outliers beyond this distance dropped.
  double refit_outlier_distance = 0.05;  // m; <= 0: no refit
  // Floor handling (base frame: floor is z = 0, normal +z).
  bool skip_floor = false;               // drop the floor plane from the output
  double floor_normal_tolerance = 0.1745;  // rad (10 deg), angle from +z
  double floor_height_tolerance = 0.08;    // m, |d| for a floor candidate
  // Covariance model (see above).
  double range_sigma0 = 0.0012;          // m
  double range_sigma2 = 0.0019;          // 1/m
  int max_effective_inliers = 1000;      // points
  int max_planes = 32;                   // keep the largest this many

  Status Validate() const;
};

// Planes of an RGB-D frame, in the base frame (frame.camera_in_base applied). The cloud must be
// organized (points.size() == width * height from frame.intrinsics); NaN points are skipped. An
// all-NaN frame gives an empty vector. kInvalidArgument on bad options or sizes.
Result<std::vector<PlaneMeasurement>> ExtractPlanes(const RgbdFrame& frame,
                                                    const PlaneExtractionOptions& options);

// Raw organized cloud (row-major width x height, e.g. a Kinect PCD) in the sensor frame;
// sensor_in_base maps it to the output frame (identity: planes in the sensor frame). With
// inlier_pixels, each returned plane's inliers (row-major pixel indices, after the refit's
// outlier removal) in the same order as the planes.
Result<std::vector<PlaneMeasurement>> ExtractPlanesOrganized(
    int width, int height, const std::vector<Eigen::Vector3f>& points,
    const PlaneExtractionOptions& options,
    const Eigen::Isometry3d& sensor_in_base = Eigen::Isometry3d::Identity(), double stamp = 0.0,
    std::vector<std::vector<int>>* inlier_pixels = nullptr);

// RANSAC for unorganized clouds: the single dominant plane, refit by least squares on the
// inliers, then inliers recounted. Deterministic for a given seed.
struct RansacPlaneOptions {
  double distance_threshold = 0.03;  // m, inlier distance
  int max_iterations = 1000;
  int min_inliers = 3;               // points
  double range_sigma = 0.01;         // m, floor of the per-point noise in the covariance
  int max_effective_inliers = 1000;  // points

  Status Validate() const;
};
// Fits one plane (returned in the points' frame, normal towards `viewpoint`). kNotFound if fewer
// than min_inliers support any plane (also for empty / all-NaN input).
Result<PlaneMeasurement> FitPlaneRansac(const std::vector<Eigen::Vector3f>& points,
                                        const RansacPlaneOptions& options, std::uint64_t seed,
                                        const Eigen::Vector3d& viewpoint = Eigen::Vector3d::Zero());

// Least-squares plane through points (smallest-eigenvector of the scatter) with the covariance
// model above; hull and centroid filled. kInvalidArgument for fewer than 3 finite points or a
// degenerate (collinear) set. Normal oriented so that `viewpoint` is on the positive side.
Result<PlaneMeasurement> FitPlaneLeastSquares(const std::vector<Eigen::Vector3d>& points,
                                              const Eigen::Vector3d& viewpoint,
                                              double point_sigma, int max_effective_inliers);

// True when the plane looks like the floor of the base frame (see the floor options).
bool IsFloorPlane(const Eigen::Vector4d& plane, const PlaneExtractionOptions& options);

}  // namespace semnav::mapping
