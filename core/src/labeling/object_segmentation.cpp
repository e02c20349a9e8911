// Object labeling (Cosgun & Christensen §4.3): supporting plane, Euclidean clusters above it,
// ORB object models. The only translation unit of the labeling code with PCL / OpenCV.
#include "semnav/core/labeling/object_segmentation.h"

#include <pcl/filters/voxel_grid.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/search/kdtree.h>
#include <pcl/segmentation/extract_clusters.h>
#include <pcl/segmentation/extract_polygonal_prism_data.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>
#include <string>

#include "semnav/core/mapping/hull.h"

namespace semnav::labeling {
namespace {

std::unexpected<Error> Invalid(std::string m) {
  return MakeError(ErrorCode::kInvalidArgument, std::move(m));
}

bool Positive(double v) { return std::isfinite(v) && v > 0.0; }

Eigen::Isometry3d PoseToIsometry(const Pose2& p) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = Eigen::AngleAxisd(p.theta, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  t.translation() = Eigen::Vector3d(p.x, p.y, 0.0);
  return t;
}

// The supporting plane among the frame's planes (map frame), or nullptr.
const mapping::PlaneMeasurement* ChooseSupport(const std::vector<mapping::PlaneMeasurement>& planes,
                                               const ObjectSegmentationOptions& o) {
  const double min_nz = std::cos(o.horizontal_tolerance);
  const mapping::PlaneMeasurement* best = nullptr;
  for (const auto& p : planes) {
    if (p.hull.size() < 3) continue;
    if (p.coefficients.head<3>().normalized().z() < min_nz) continue;  // not facing up
    if (p.centroid.z() < o.min_plane_height) continue;                 // the floor
    if (!best || p.inliers > best->inliers) best = &p;
  }
  return best;
}

// Pixel box of map-frame points projected through the camera, clipped to the image.
PixelBox ProjectBox(const std::vector<Eigen::Vector3d>& points,
                    const Eigen::Isometry3d& camera_in_map, const CameraIntrinsics& k) {
  const Eigen::Isometry3d map_to_camera = camera_in_map.inverse();
  double u0 = std::numeric_limits<double>::infinity(), v0 = u0, u1 = -u0, v1 = -u0;
  for (const auto& p : points) {
    const Eigen::Vector3d c = map_to_camera * p;
    if (!(c.z() > 0.0)) continue;
    const double u = k.fx * c.x() / c.z() + k.cx, v = k.fy * c.y() / c.z() + k.cy;
    u0 = std::min(u0, u), u1 = std::max(u1, u);
    v0 = std::min(v0, v), v1 = std::max(v1, v);
  }
  PixelBox box;
  if (!(u0 <= u1)) return box;
  box.u0 = std::max(0, static_cast<int>(std::floor(u0)));
  box.v0 = std::max(0, static_cast<int>(std::floor(v0)));
  box.u1 = std::min(k.width - 1, static_cast<int>(std::floor(u1)));
  box.v1 = std::min(k.height - 1, static_cast<int>(std::floor(v1)));
  return box;
}

ObjectCluster MakeCluster(std::vector<Eigen::Vector3d> points,
                          const Eigen::Isometry3d& camera_in_map, const CameraIntrinsics& k) {
  ObjectCluster c;
  c.min = c.max = points.front();
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (const auto& p : points) {
    sum += p;
    c.min = c.min.cwiseMin(p);
    c.max = c.max.cwiseMax(p);
  }
  c.centroid = sum / static_cast<double>(points.size());
  c.box = ProjectBox(points, camera_in_map, k);
  c.points = std::move(points);
  return c;
}

using Cloud = pcl::PointCloud<pcl::PointXYZ>;

// The points within max_range (NaN elsewhere: the cloud stays organized for the plane
// extraction).
std::vector<Eigen::Vector3f> RangeGated(const std::vector<Eigen::Vector3f>& points,
                                        double max_range) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float max_range2 = static_cast<float>(max_range * max_range);
  std::vector<Eigen::Vector3f> gated(points.size(), Eigen::Vector3f::Constant(nan));
  for (size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3f& p = points[i];
    if (p.allFinite() && p.squaredNorm() <= max_range2) gated[i] = p;
  }
  return gated;
}

SupportingPlane ToSupportingPlane(const mapping::PlaneMeasurement& support) {
  SupportingPlane plane;
  plane.coefficients = support.coefficients / support.coefficients.head<3>().norm();
  plane.hull = support.hull;
  plane.centroid = support.centroid;
  plane.inliers = support.inliers;
  plane.height = support.centroid.z();
  return plane;
}

// The gated points (camera frame) in the prism between min_height and max_height above the
// plane's hull, map frame.
Cloud::Ptr PointsAbovePlane(const std::vector<Eigen::Vector3f>& gated,
                            const Eigen::Isometry3d& camera_in_map, const SupportingPlane& plane,
                            const ObjectSegmentationOptions& options) {
  const Eigen::Vector4d& pl = plane.coefficients;
  const mapping::PlaneBasis basis = mapping::MakePlaneBasis(pl);
  Cloud hull2d;
  for (const auto& v : plane.hull) {
    const Eigen::Vector2d q = basis.ToPlane(v);
    hull2d.push_back(pcl::PointXYZ(static_cast<float>(q.x()), static_cast<float>(q.y()), 0.f));
  }
  auto above = pcl::make_shared<Cloud>();
  for (const auto& p : gated) {
    if (!p.allFinite()) continue;
    const Eigen::Vector3d q = camera_in_map * p.cast<double>();
    const double h = pl.head<3>().dot(q) + pl[3];
    if (h < options.min_height || h > options.max_height) continue;
    const Eigen::Vector2d uv = basis.ToPlane(q);
    const pcl::PointXYZ xy(static_cast<float>(uv.x()), static_cast<float>(uv.y()), 0.f);
    if (!pcl::isXYPointIn2DXYPolygon(xy, hull2d)) continue;
    above->push_back(pcl::PointXYZ(static_cast<float>(q.x()), static_cast<float>(q.y()),
                                   static_cast<float>(q.z())));
  }
  return above;
}

Cloud::Ptr Voxelized(const Cloud::Ptr& cloud, double voxel_size) {
  auto voxels = pcl::make_shared<Cloud>();
  pcl::VoxelGrid<pcl::PointXYZ> grid;
  const float leaf = static_cast<float>(voxel_size);
  grid.setLeafSize(leaf, leaf, leaf);
  grid.setInputCloud(cloud);
  grid.filter(*voxels);
  return voxels;
}

std::vector<pcl::PointIndices> EuclideanClusters(const Cloud::Ptr& cloud,
                                                 const ObjectSegmentationOptions& options) {
  auto tree = pcl::make_shared<pcl::search::KdTree<pcl::PointXYZ>>();
  tree->setInputCloud(cloud);
  pcl::EuclideanClusterExtraction<pcl::PointXYZ> ec;
  ec.setClusterTolerance(options.cluster_tolerance);
  ec.setMinClusterSize(static_cast<pcl::uindex_t>(options.min_cluster_size));
  ec.setMaxClusterSize(static_cast<pcl::uindex_t>(options.max_cluster_size));
  ec.setSearchMethod(tree);
  ec.setInputCloud(cloud);
  std::vector<pcl::PointIndices> clusters;
  ec.extract(clusters);
  return clusters;
}

}  // namespace

Status ObjectSegmentationOptions::Validate() const {
  if (auto s = plane.Validate(); !s) return s;
  if (!Positive(max_range)) return Invalid("max_range must be finite and > 0");
  if (!(horizontal_tolerance > 0.0 && horizontal_tolerance < M_PI / 2))
    return Invalid("horizontal_tolerance must be in (0, pi/2)");
  if (!std::isfinite(min_plane_height)) return Invalid("min_plane_height must be finite");
  if (!(std::isfinite(min_height) && min_height >= 0.0))
    return Invalid("min_height must be finite and >= 0");
  if (!(std::isfinite(max_height) && max_height > min_height))
    return Invalid("max_height must be finite and > min_height");
  if (!Positive(voxel_size)) return Invalid("voxel_size must be finite and > 0");
  if (!Positive(cluster_tolerance)) return Invalid("cluster_tolerance must be finite and > 0");
  if (min_cluster_size < 1) return Invalid("min_cluster_size must be >= 1");
  if (max_cluster_size < min_cluster_size)
    return Invalid("max_cluster_size must be >= min_cluster_size");
  if (orb_features < 1) return Invalid("orb_features must be >= 1");
  if (!(std::isfinite(orb_scale_factor) && orb_scale_factor > 1.0))
    return Invalid("orb_scale_factor must be finite and > 1");
  if (orb_levels < 1) return Invalid("orb_levels must be >= 1");
  if (orb_edge_threshold < 0) return Invalid("orb_edge_threshold must be >= 0");
  if (orb_patch_size < 2) return Invalid("orb_patch_size must be >= 2");
  if (orb_fast_threshold < 1) return Invalid("orb_fast_threshold must be >= 1");
  if (roi_padding < 0) return Invalid("roi_padding must be >= 0");
  if (min_features < 0) return Invalid("min_features must be >= 0");
  if (!(std::isfinite(forearm_length) && forearm_length >= 0.0))
    return Invalid("forearm_length must be finite and >= 0");
  if (!(std::isfinite(arm_clearance) && arm_clearance >= 0.0))
    return Invalid("arm_clearance must be finite and >= 0");
  return OkStatus();
}

Result<ObjectScene> SegmentObjects(const RgbdFrame& frame, const Eigen::Isometry3d& base_in_map,
                                   const ObjectSegmentationOptions& options) {
  if (auto s = options.Validate(); !s) return std::unexpected(s.error());
  const CameraIntrinsics& k = frame.intrinsics;
  if (k.width <= 0 || k.height <= 0 ||
      frame.points.size() != static_cast<size_t>(k.width) * static_cast<size_t>(k.height))
    return Invalid("organized cloud size does not match width x height");

  ObjectScene scene;
  scene.stamp = frame.stamp;
  scene.camera_in_map = base_in_map * frame.camera_in_base;

  // 1. Range gate.
  const std::vector<Eigen::Vector3f> gated = RangeGated(frame.points, options.max_range);

  // 2. Supporting plane.
  auto planes = mapping::ExtractPlanesOrganized(k.width, k.height, gated, options.plane,
                                                scene.camera_in_map, frame.stamp);
  if (!planes) return std::unexpected(planes.error());
  const mapping::PlaneMeasurement* support = ChooseSupport(*planes, options);
  if (!support)
    return MakeError(ErrorCode::kNotFound,
                     "no supporting plane: " + std::to_string(planes->size()) +
                         " plane(s) in range, none facing up above the floor");
  scene.plane = ToSupportingPlane(*support);

  // 3. Points in the prism above the plane's hull.
  const Cloud::Ptr above = PointsAbovePlane(gated, scene.camera_in_map, scene.plane, options);
  if (above->empty()) return MakeError(ErrorCode::kNotFound, "nothing above the supporting plane");

  // 4. Voxel grid + Euclidean clusters.
  const Cloud::Ptr voxels = Voxelized(above, options.voxel_size);
  const std::vector<pcl::PointIndices> clusters = EuclideanClusters(voxels, options);

  // 5. Clusters in plain types, with their image boxes.
  for (const auto& idx : clusters) {
    std::vector<Eigen::Vector3d> pts;
    pts.reserve(idx.indices.size());
    for (const auto i : idx.indices) pts.push_back((*voxels)[i].getVector3fMap().cast<double>());
    scene.clusters.push_back(MakeCluster(std::move(pts), scene.camera_in_map, k));
  }
  std::stable_sort(scene.clusters.begin(), scene.clusters.end(),
                   [](const ObjectCluster& a, const ObjectCluster& b) {
                     return a.points.size() > b.points.size();
                   });
  if (scene.clusters.empty())
    return MakeError(ErrorCode::kNotFound,
                     "nothing on the supporting plane: " + std::to_string(voxels->size()) +
                         " voxel(s) above it, no cluster of at least " +
                         std::to_string(options.min_cluster_size));
  return scene;
}

Result<ObjectScene> SegmentObjects(const RgbdFrame& frame, const Pose2& robot_pose,
                                   const ObjectSegmentationOptions& options) {
  return SegmentObjects(frame, PoseToIsometry(robot_pose), options);
}

const ObjectCluster* NearestCluster(const ObjectScene& scene, const Eigen::Vector3d& reference,
                                    ClusterDistance distance) {
  const ObjectCluster* best = nullptr;
  double best_d2 = std::numeric_limits<double>::infinity();
  for (const auto& c : scene.clusters) {
    double d2 = std::numeric_limits<double>::infinity();
    if (distance == ClusterDistance::kCentroid) {
      d2 = (c.centroid - reference).squaredNorm();
    } else {
      for (const auto& p : c.points) d2 = std::min(d2, (p - reference).squaredNorm());
    }
    if (d2 < best_d2) best_d2 = d2, best = &c;
  }
  return best;
}

std::vector<gesture::PointingTarget> ClusterTargets(const ObjectScene& scene) {
  std::vector<gesture::PointingTarget> out;
  out.reserve(scene.clusters.size());
  for (size_t i = 0; i < scene.clusters.size(); ++i)
    out.push_back({static_cast<int>(i), scene.clusters[i].points});
  return out;
}

Result<ObjectModel> DescribeObject(const RgbdFrame& frame, const ObjectCluster& cluster,
                                   const ObjectSegmentationOptions& options) {
  if (auto s = options.Validate(); !s) return std::unexpected(s.error());
  const CameraIntrinsics& k = frame.intrinsics;
  if (frame.gray.empty())
    return MakeError(ErrorCode::kFailedPrecondition, "the frame has no gray image");
  if (k.width <= 0 || k.height <= 0 ||
      frame.gray.size() != static_cast<size_t>(k.width) * static_cast<size_t>(k.height))
    return Invalid("gray image size does not match width x height");
  if (cluster.box.empty())
    return MakeError(ErrorCode::kFailedPrecondition, "the cluster does not project into the image");

  ObjectModel model;
  model.stamp = frame.stamp;
  model.image_width = k.width;
  model.image_height = k.height;
  model.centroid = cluster.centroid;
  model.min = cluster.min;
  model.max = cluster.max;
  const int pad = options.roi_padding;
  model.roi = {std::max(0, cluster.box.u0 - pad), std::max(0, cluster.box.v0 - pad),
               std::min(k.width - 1, cluster.box.u1 + pad),
               std::min(k.height - 1, cluster.box.v1 + pad)};

  // cv::Mat over the frame's bytes (read only: ORB does not write its input).
  const cv::Mat gray(k.height, k.width, CV_8UC1, const_cast<std::uint8_t*>(frame.gray.data()));
  cv::Mat mask = cv::Mat::zeros(k.height, k.width, CV_8UC1);
  mask(cv::Rect(model.roi.u0, model.roi.v0, model.roi.u1 - model.roi.u0 + 1,
                model.roi.v1 - model.roi.v0 + 1))
      .setTo(255);
  auto orb =
      cv::ORB::create(options.orb_features, static_cast<float>(options.orb_scale_factor),
                      options.orb_levels, options.orb_edge_threshold, 0, 2, cv::ORB::HARRIS_SCORE,
                      options.orb_patch_size, options.orb_fast_threshold);
  std::vector<cv::KeyPoint> keypoints;
  cv::Mat descriptors;
  orb->detectAndCompute(gray, mask, keypoints, descriptors);
  if (static_cast<int>(keypoints.size()) < options.min_features)
    return MakeError(
        ErrorCode::kFailedPrecondition,
        "too few ORB features in the object's region: " + std::to_string(keypoints.size()) + " < " +
            std::to_string(options.min_features));

  model.keypoints.reserve(keypoints.size());
  for (const auto& kp : keypoints)
    model.keypoints.push_back({kp.pt.x, kp.pt.y, kp.size, kp.angle, kp.response, kp.octave});
  model.descriptor_rows = descriptors.rows;
  model.descriptor_cols = descriptors.cols;
  model.descriptors.resize(descriptors.total());
  for (int r = 0; r < descriptors.rows; ++r)
    std::copy_n(descriptors.ptr<std::uint8_t>(r), descriptors.cols,
                model.descriptors.begin() + static_cast<std::ptrdiff_t>(r) * descriptors.cols);
  return model;
}

Result<ObjectTargetResult> RankObjectTargets(const gesture::PointingEstimator& estimator,
                                             const gesture::PointingGesture& gesture,
                                             gesture::PointingMethod method, const RgbdFrame& frame,
                                             const Eigen::Isometry3d& base_in_map,
                                             const ObjectSegmentationOptions& options) {
  auto scene = SegmentObjects(frame, base_in_map, options);
  if (!scene) return std::unexpected(scene.error());
  ObjectTargetResult out;
  out.scene = std::move(*scene);
  // The user's forearm and hand are not targets.
  const Eigen::Vector3d hand = gesture.elbow_hand.origin;
  const Eigen::Vector3d elbow = hand - options.forearm_length * gesture.elbow_hand.direction;
  const size_t before = out.scene.clusters.size();
  std::erase_if(out.scene.clusters, [&](const ObjectCluster& c) {
    return std::any_of(c.points.begin(), c.points.end(), [&](const Eigen::Vector3d& p) {
      return mapping::PointSegmentDistance<3>(p, elbow, hand) <= options.arm_clearance;
    });
  });
  if (out.scene.clusters.empty())
    return MakeError(ErrorCode::kNotFound,
                     "nothing on the supporting plane but the user's arm: " +
                         std::to_string(before) + " cluster(s), all within " +
                         std::to_string(options.arm_clearance) + " m of the forearm");
  auto est = estimator.Estimate(gesture, method, ClusterTargets(out.scene));
  if (!est) return std::unexpected(est.error());
  for (const auto& c : est->ranked)
    out.ranked.push_back({c.id, c.d_mah, c.d_mah_uncorrected, c.category});
  out.decision = est->decision;
  out.cluster = est->target_id;
  out.ratio = est->ratio;
  return out;
}

}  // namespace semnav::labeling
