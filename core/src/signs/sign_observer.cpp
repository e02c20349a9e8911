// Door-sign measurements: detection, reading, range from depth or the nearest laser beam
// (paper §3.2).
#include "semnav/core/signs/sign_observer.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>

namespace semnav::signs {
namespace {

std::unexpected<Error> Invalid(const std::string& m) {
  return MakeError(ErrorCode::kInvalidArgument, m);
}

// Covariance of a point at distance along `ray` (unit) with sigma_along on the ray and
// sigma_across perpendicular to it.
Eigen::Matrix3d RayCovariance(const Eigen::Vector3d& ray, double sigma_along, double sigma_across) {
  const Eigen::Matrix3d along = ray * ray.transpose();
  return sigma_along * sigma_along * along +
         sigma_across * sigma_across * (Eigen::Matrix3d::Identity() - along);
}

// Range along the optical ray `ray_opt` (z = 1) from the scan beam nearest in bearing, as the
// optical depth z; nullopt when no finite beam is within max_bearing_error.
std::optional<double> LaserDepth(const LaserScan& scan, const Eigen::Isometry3d& camera_in_base,
                                 const Eigen::Vector3d& ray_opt, double max_bearing_error) {
  const Eigen::Vector3d c = camera_in_base.translation();
  const Eigen::Vector3d d = camera_in_base.linear() * ray_opt;
  const double dxy = d.head<2>().norm();
  if (!(dxy > 1e-6)) return std::nullopt;
  const double bearing = std::atan2(d.y(), d.x());
  double best = max_bearing_error, rho = -1.0;
  for (size_t i = 0; i < scan.ranges.size(); ++i) {
    const double r = scan.ranges[i];
    if (!std::isfinite(r) || r < scan.range_min || r > scan.range_max) continue;
    const Eigen::Vector2d p = TransformPoint(
        scan.mount,
        Eigen::Vector2d(r * std::cos(scan.BeamAngle(i)), r * std::sin(scan.BeamAngle(i))));
    const Eigen::Vector2d rel = p - c.head<2>();
    const double err = std::abs(WrapAngle(std::atan2(rel.y(), rel.x()) - bearing));
    if (err < best) best = err, rho = rel.norm();
  }
  if (rho < 0) return std::nullopt;
  return rho / dxy;  // the ray point c + s d at horizontal distance rho has optical depth s
}

// The gate of SignSearchGateOptions over one frame: the depth and the height above the floor of
// every pixel, computed once per frame.
class SearchGate {
 public:
  SearchGate(const RgbdFrame& frame, const SignSearchGateOptions& o)
      : o_(o), w_(frame.intrinsics.width), h_(frame.intrinsics.height), fy_(frame.intrinsics.fy) {
    z_.assign(frame.points.size(), std::numeric_limits<float>::quiet_NaN());
    up_.assign(frame.points.size(), 0.0f);
    const Eigen::Matrix3d r = frame.camera_in_base.linear();
    const double tz = frame.camera_in_base.translation().z();
    for (size_t i = 0; i < frame.points.size(); ++i) {
      const Eigen::Vector3f& p = frame.points[i];
      if (!(std::isfinite(p.z()) && p.z() > 0)) continue;
      z_[i] = p.z();
      up_[i] = static_cast<float>(r.row(2).dot(p.cast<double>()) + tz);
    }
  }

  bool operator()(const PixelBox& b) const {
    bool any_depth = false;
    const int us[5] = {b.x + b.width / 2, b.x + b.width / 4, b.x + 3 * b.width / 4,
                       b.x + b.width / 4, b.x + 3 * b.width / 4};
    const int vs[5] = {b.y + b.height / 2, b.y + b.height / 4, b.y + b.height / 4,
                       b.y + 3 * b.height / 4, b.y + 3 * b.height / 4};
    for (int k = 0; k < 5; ++k) {
      if (us[k] < 0 || us[k] >= w_ || vs[k] < 0 || vs[k] >= h_) continue;
      const size_t i = static_cast<size_t>(vs[k]) * w_ + us[k];
      const float z = z_[i];
      if (!std::isfinite(z)) continue;
      any_depth = true;
      const double plate = b.height * z / fy_;
      if (plate >= o_.min_plate_height && plate <= o_.max_plate_height &&
          up_[i] >= o_.min_mount_height && up_[i] <= o_.max_mount_height)
        return true;
    }
    return !any_depth;
  }

 private:
  SignSearchGateOptions o_;
  int w_, h_;
  double fy_;
  std::vector<float> z_, up_;  // per pixel: optical depth (NaN: none), height above the floor
};

}  // namespace

SignDetector::SignBoxFilter MakeSignSearchGate(const RgbdFrame& frame,
                                               const SignSearchGateOptions& options) {
  const CameraIntrinsics& k = frame.intrinsics;
  const bool organized = k.fy > 0 && k.width > 0 && k.height > 0 &&
                         frame.gray.size() == static_cast<size_t>(k.width) * k.height &&
                         frame.points.size() == static_cast<size_t>(k.width) * k.height;
  if (!options.enabled || !organized) return nullptr;
  return [gate = std::make_shared<const SearchGate>(frame, options)](const PixelBox& b) {
    return (*gate)(b);
  };
}

Status SignSearchGateOptions::Validate() const {
  if (!(min_plate_height > 0 && min_plate_height <= max_plate_height &&
        std::isfinite(max_plate_height)))
    return Invalid("plate heights must satisfy 0 < min_plate_height <= max_plate_height");
  if (!(std::isfinite(min_mount_height) && std::isfinite(max_mount_height) &&
        min_mount_height <= max_mount_height))
    return Invalid("mount heights must be finite with min_mount_height <= max_mount_height");
  return OkStatus();
}

Status SignMeasurementOptions::Validate() const {
  if (!(inner_fraction > 0 && inner_fraction <= 1))
    return Invalid("inner_fraction must be in (0, 1]");
  if (min_depth_pixels < 1) return Invalid("min_depth_pixels must be >= 1");
  if (!(depth_sigma0 >= 0 && depth_sigma2 >= 0 && depth_sigma_floor > 0))
    return Invalid("depth sigmas must be >= 0 (floor > 0)");
  if (!(pixel_sigma > 0 && laser_range_sigma > 0))
    return Invalid("pixel / laser sigmas must be > 0");
  if (!(max_laser_bearing_error > 0 && max_laser_bearing_error < 1))
    return Invalid("max_laser_bearing_error must be in (0, 1) rad");
  return OkStatus();
}

Status SignObserverOptions::Validate() const {
  if (auto s = detector.Validate(); !s) return s;
  if (auto s = gate.Validate(); !s) return s;
  if (auto s = reader.Validate(); !s) return s;
  if (auto s = measurement.Validate(); !s) return s;
  if (!(patch_margin >= 0 && patch_margin <= 0.5))
    return Invalid("patch_margin must be in [0, 0.5]");
  return OkStatus();
}

slam::DoorSignObservation SignMeasurement::ToObservation() const {
  slam::DoorSignObservation o;
  o.stamp = stamp;
  o.point_camera = point_camera;
  o.covariance = covariance;
  o.camera_in_base = camera_in_base;
  o.text = text;
  return o;
}

Result<SignMeasurement> MeasureSign(const RgbdFrame& frame, const SignDetection& det,
                                    const LaserScan* scan, const SignMeasurementOptions& o) {
  if (auto s = o.Validate(); !s) return std::unexpected(s.error());
  const CameraIntrinsics& k = frame.intrinsics;
  if (!(k.fx > 0 && k.fy > 0 && k.width > 0 && k.height > 0))
    return Invalid("frame has no intrinsics");
  const PixelBox box = Clip(det.box, k.width, k.height);
  if (box.width <= 0 || box.height <= 0) return Invalid("empty sign box");
  SignMeasurement m;
  m.stamp = frame.stamp;
  m.box = box;
  m.detection_score = det.score;
  m.camera_in_base = frame.camera_in_base;
  m.centroid = Eigen::Vector2d(box.CenterU(), box.CenterV());
  const Eigen::Vector3d ray_opt((m.centroid.x() - k.cx) / k.fx, (m.centroid.y() - k.cy) / k.fy,
                                1.0);
  const Eigen::Vector3d ray = ray_opt.normalized();

  std::optional<double> depth;
  const size_t n = static_cast<size_t>(k.width) * k.height;
  if (frame.points.size() == n) {
    const int iw = std::max(1, static_cast<int>(std::lround(o.inner_fraction * box.width)));
    const int ih = std::max(1, static_cast<int>(std::lround(o.inner_fraction * box.height)));
    const int x0 = box.x + (box.width - iw) / 2, y0 = box.y + (box.height - ih) / 2;
    std::vector<float> z;
    for (int v = y0; v < y0 + ih; ++v)
      for (int u = x0; u < x0 + iw; ++u) {
        const float d = frame.points[static_cast<size_t>(v) * k.width + u].z();
        if (std::isfinite(d) && d > 0) z.push_back(d);
      }
    if (static_cast<int>(z.size()) >= o.min_depth_pixels) {
      std::nth_element(z.begin(), z.begin() + z.size() / 2, z.end());
      depth = z[z.size() / 2];
    }
  }
  double sigma_along = 0.0;
  if (depth) {
    const double dz = *depth - 0.4;
    sigma_along =
        std::max(o.depth_sigma_floor, o.depth_sigma0 + o.depth_sigma2 * dz * dz) * ray_opt.norm();
  } else if (scan) {
    depth = LaserDepth(*scan, frame.camera_in_base, ray_opt, o.max_laser_bearing_error);
    sigma_along = o.laser_range_sigma;
    m.range_from_laser = depth.has_value();
  }
  if (!depth) return MakeError(ErrorCode::kNotFound, "no depth or laser range at the sign");
  m.point_camera = ray_opt * *depth;
  const double across = m.point_camera.norm() * o.pixel_sigma / k.fx;
  m.covariance = RayCovariance(ray, sigma_along, across);
  return m;
}

SignObserver::SignObserver(SignDetector detector, SignReader reader,
                           const SignObserverOptions& options)
    : detector_(std::move(detector)), reader_(std::move(reader)), options_(options) {}

Result<SignObserver> SignObserver::Create(const std::string& detector_model,
                                          const SignObserverOptions& options) {
  if (auto s = options.Validate(); !s) return std::unexpected(s.error());
  auto det = SignDetector::Load(detector_model);
  if (!det) return std::unexpected(det.error());
  auto reader = SignReader::Create(options.reader);
  if (!reader) return std::unexpected(reader.error());
  return SignObserver(std::move(*det), std::move(*reader), options);
}

Result<SignFrameReport> SignObserver::Observe(const RgbdFrame& frame, const LaserScan* scan) {
  const GrayView image = ViewOf(frame);
  if (!image.Valid()) return Invalid("frame has no gray image");
  const SignDetector::SignBoxFilter filter = MakeSignSearchGate(frame, options_.gate);
  auto dets = detector_.Detect(image, options_.detector, filter);
  if (!dets) return std::unexpected(dets.error());
  SignFrameReport r;
  r.detections = std::move(*dets);
  for (const SignDetection& d : r.detections) {
    const int mx = static_cast<int>(std::lround(options_.patch_margin * d.box.width));
    const int my = static_cast<int>(std::lround(options_.patch_margin * d.box.height));
    GrayImage patch =
        Crop(image, {d.box.x - mx, d.box.y - my, d.box.width + 2 * mx, d.box.height + 2 * my});
    auto reading = reader_.Read(patch.View());
    if (!reading) {
      r.readings.push_back(std::nullopt);
      continue;
    }
    r.readings.push_back(*reading);
    auto m = MeasureSign(frame, d, scan, options_.measurement);
    if (!m) continue;
    m->patch = std::move(patch);
    m->text = reading->text;
    m->text_confidence = reading->confidence;
    r.measurements.push_back(std::move(*m));
  }
  return r;
}

}  // namespace semnav::signs
