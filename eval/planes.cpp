// semnav-eval planes FILE.pcd...: the plane front end on real PCD clouds (PCL test data, see
// ../shared/data/README.md). Organized clouds go through ExtractPlanesOrganized (the cell
// segmenter, and PCL's integral-image normals + OrganizedMultiPlaneSegmentation as the
// cross-check, each + least-squares refit + hulls) in the sensor frame;
// unorganized clouds through FitPlaneRansac (0.03 m). Writes planes.json (per file: planes with
// [a,b,c,d], inliers, hull vertex count and area, ms per frame) and prints a table.
// Checks: sac_plane_test.pcd gives PCL's asserted plane (a/d = -0.8964, b/d = -0.5868,
// c/d = -1.208, > 2000 inliers); every organized cloud gives >= 2 planes, one of them large
// (>= 0.1 m^2 hull, >= 10000 inliers) and roughly horizontal: normal within 60 deg of the
// camera's up axis (-y of the optical frame; the clouds are from upright Kinect/stereo heads
// looking down at a table); PCL's large planar planes are found by the cells (CrossCheckPcl).
#include <Eigen/Eigenvalues>
#include <pcl/io/pcd_io.h>
#include <pcl/point_types.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "eval/experiment.h"
#include "semnav/core/mapping/hull.h"
#include "semnav/core/mapping/plane_extraction.h"

namespace semnav::eval {

namespace {

std::string Fmt(const char* fmt, double a, double b = 0, double c = 0, double d = 0) {
  char buf[256];
  std::snprintf(buf, sizeof buf, fmt, a, b, c, d);
  return buf;
}

nlohmann::json PlaneJson(const mapping::PlaneMeasurement& p) {
  const auto& c = p.coefficients;
  return {{"coefficients", {c[0], c[1], c[2], c[3]}},
          {"inliers", p.inliers},
          {"centroid", {p.centroid.x(), p.centroid.y(), p.centroid.z()}},
          {"hull_vertices", p.hull.size()},
          {"hull_area_m2", mapping::HullArea(p.hull)},
          {"sigma_d_m", std::sqrt(p.covariance(3, 3))}};
}

// Unorganized cloud: one RANSAC plane (0.03 m), PCL's asserted ratios for sac_plane_test.pcd.
void RunRansacFile(const EvalContext& ctx, const std::string& name, const std::vector<Eigen::Vector3f>& pts,
                   nlohmann::json& fj, ExperimentResult& res) {
  mapping::RansacPlaneOptions ro;
  ro.distance_threshold = 0.03;
  const auto t0 = std::chrono::steady_clock::now();
  auto fit = mapping::FitPlaneRansac(pts, ro, ctx.seed);
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  fj["method"] = "ransac";
  fj["ms_per_frame"] = ms;
  if (!fit) {
    res.checks.push_back({name + ": RANSAC plane", false, fit.error().message});
    res.json["files"].push_back(fj);
    return;
  }
  const auto& c = fit->coefficients;
  const double ad = c[0] / c[3], bd = c[1] / c[3], cd = c[2] / c[3];
  fj["planes"] = {PlaneJson(*fit)};
  fj["ratios"] = {ad, bd, cd};
  res.table.emplace_back(name, Fmt("RANSAC a/d %.4f b/d %.4f c/d %.4f", ad, bd, cd) +
                                   Fmt(", %.0f inliers, %.2f ms", fit->inliers, ms));
  if (name == "sac_plane_test.pcd") {
    // PCL's test_sample_consensus asserts these ratios to 1e-2 (we allow 2e-2).
    const bool ok = std::abs(ad + 0.8964) < 2e-2 && std::abs(bd + 0.5868) < 2e-2 &&
                    std::abs(cd + 1.208) < 2e-2 && fit->inliers > 2000;
    res.checks.push_back({name + ": PCL's plane (a/d -0.8964, b/d -0.5868, c/d -1.208, >2000 inliers)",
                          ok, Fmt("a/d %.4f b/d %.4f c/d %.4f, ", ad, bd, cd) +
                                  std::to_string(fit->inliers) + " inliers"});
  }
  res.json["files"].push_back(fj);
}

// Table row and checks for an organized cloud's planes (horizontal: index of the large
// roughly horizontal plane, -1 if none).
void ReportOrganized(const std::string& name, const std::vector<mapping::PlaneMeasurement>& planes, double ms,
                     int horizontal, ExperimentResult& res) {
  std::string summary = Fmt("%.0f planes, %.1f ms/frame", planes.size(), ms);
  for (size_t i = 0; i < planes.size() && i < 4; ++i) {
    const auto& c = planes[i].coefficients;
    summary += Fmt("; [%.3f %.3f %.3f %.3f]", c[0], c[1], c[2], c[3]) +
               Fmt(" %.0f pts %.2f m2", planes[i].inliers, mapping::HullArea(planes[i].hull));
  }
  res.table.emplace_back(name, summary);
  res.checks.push_back({name + ": >= 2 planes", planes.size() >= 2, std::to_string(planes.size()) + " planes"});
  res.checks.push_back(
      {name + ": a large roughly horizontal plane (table/floor)", horizontal >= 0,
       horizontal >= 0 ? Fmt("plane %.0f: %.0f inliers, %.2f m2, %.1f deg from camera up", horizontal,
                             planes[static_cast<size_t>(horizontal)].inliers,
                             mapping::HullArea(planes[static_cast<size_t>(horizontal)].hull),
                             std::acos(std::clamp(-planes[static_cast<size_t>(horizontal)].coefficients[1], -1.0, 1.0)) * 180 / M_PI)
                       : "none"});
}

// Planes of an organized cloud with their inlier pixels and the mean time per run.
struct Segmentation {
  std::vector<mapping::PlaneMeasurement> planes;
  std::vector<std::vector<int>> pixels;
  double ms = 0.0;
};

Result<Segmentation> Segment(const pcl::PointCloud<pcl::PointXYZ>& cloud,
                             const std::vector<Eigen::Vector3f>& pts,
                             const mapping::PlaneExtractionOptions& opt, int repeats) {
  Segmentation s;
  double total_ms = 0.0;
  for (int r = 0; r < repeats; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    auto out = mapping::ExtractPlanesOrganized(static_cast<int>(cloud.width),
                                               static_cast<int>(cloud.height), pts, opt,
                                               Eigen::Isometry3d::Identity(), 0.0, &s.pixels);
    total_ms +=
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    if (!out) return std::unexpected(out.error());
    s.planes = std::move(*out);
  }
  s.ms = total_ms / repeats;
  return s;
}

// Shared pixels of two ascending index lists.
size_t Shared(const std::vector<int>& a, const std::vector<int>& b) {
  size_t n = 0;
  for (size_t i = 0, j = 0; i < a.size() && j < b.size();) {
    if (a[i] < b[j]) {
      ++i;
    } else if (b[j] < a[i]) {
      ++j;
    } else {
      ++n, ++i, ++j;
    }
  }
  return n;
}

// How flat a region is: RMS distance (m) of its points to its plane (sensor frame), sigma_z
// (m) at their mean depth and the narrower in-plane spread (m, sqrt of the scatter's middle
// eigenvalue).
struct Flatness {
  double rms = 0.0, sigma_z = 0.0, spread = 0.0;
  // Curved: off its plane by more than the noise and by more than a tenth of its width (a
  // bottle; a slightly warped floor of a real Kinect frame stays planar).
  bool Planar() const { return rms <= 3.0 * sigma_z || rms <= 0.1 * spread; }
};

Flatness FlatnessOf(const mapping::PlaneMeasurement& p, const std::vector<int>& pix,
                    const std::vector<Eigen::Vector3f>& pts, const mapping::PlaneExtractionOptions& opt) {
  double ss = 0.0, z = 0.0;
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const int i : pix) c += pts[static_cast<size_t>(i)].cast<double>();
  const double n = std::max<double>(1.0, static_cast<double>(pix.size()));
  c /= n;
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (const int i : pix) {
    const Eigen::Vector3d q = pts[static_cast<size_t>(i)].cast<double>();
    const double e = p.coefficients.head<3>().dot(q) + p.coefficients[3];
    ss += e * e;
    z += std::abs(q.z());
    scatter += (q - c) * (q - c).transpose();
  }
  z /= n;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(scatter / n);
  return {std::sqrt(ss / n), opt.range_sigma0 + opt.range_sigma2 * z * z,
          std::sqrt(std::max(0.0, es.eigenvalues()[1]))};
}

// Cross-check of the cell segmenter against PCL's on one cloud. Every large PCL plane (>= 10000
// inliers) that is planar (Flatness; PCL's curvature tolerance also passes a curved bottle) must
// have a cell plane with the normal within 2 deg
// sharing >= 70 % of PCL's inliers, >= 90 % of its own being PCL's (the check: a regression
// floor); >= 90 % of PCL's inliers shared is the target.
void CrossCheckPcl(const std::string& name, const Segmentation& cells, const Segmentation& pcl,
                   const std::vector<Eigen::Vector3f>& pts, const mapping::PlaneExtractionOptions& opt,
                   nlohmann::json& fj, ExperimentResult& res) {
  fj["pcl"] = nlohmann::json::array();
  int large = 0, matched = 0, on_target = 0;
  std::string detail;
  for (size_t i = 0; i < pcl.planes.size(); ++i) {
    const auto& q = pcl.planes[i];
    if (q.inliers < 10000) continue;
    const Flatness f = FlatnessOf(q, pcl.pixels[i], pts, opt);
    const nlohmann::json fjson = {{"rms_m", f.rms}, {"sigma_z_m", f.sigma_z}, {"spread_m", f.spread}};
    if (!f.Planar()) {
      fj["pcl"].push_back({{"plane", PlaneJson(q)}, {"flatness", fjson}, {"planar", false}});
      detail += Fmt("%.0f pts curved (RMS %.1f mm, sigma_z %.1f mm, width %.0f mm); ", q.inliers,
                    f.rms * 1e3, f.sigma_z * 1e3, f.spread * 1e3);
      continue;
    }
    ++large;
    double best_angle = 180.0, best_cover = 0.0, best_purity = 0.0;
    for (size_t k = 0; k < cells.planes.size(); ++k) {
      const double shared = static_cast<double>(Shared(cells.pixels[k], pcl.pixels[i]));
      const double cover = shared / static_cast<double>(pcl.pixels[i].size());
      if (cover <= best_cover) continue;
      best_cover = cover;
      best_angle = std::acos(std::clamp(cells.planes[k].coefficients.head<3>().dot(q.coefficients.head<3>()),
                                        -1.0, 1.0)) * 180.0 / M_PI;
      best_purity = shared / static_cast<double>(cells.pixels[k].size());
    }
    matched += best_angle <= 2.0 && best_cover >= 0.7 && best_purity >= 0.9;
    on_target += best_angle <= 2.0 && best_cover >= 0.9 && best_purity >= 0.9;
    fj["pcl"].push_back({{"plane", PlaneJson(q)}, {"flatness", fjson}, {"planar", true},
                         {"angle_deg", best_angle}, {"covered", best_cover}, {"purity", best_purity}});
    detail += Fmt("%.0f pts: %.2f deg, covers %.3f, purity %.3f; ", q.inliers, best_angle, best_cover,
                  best_purity);
  }
  const std::string counts = std::to_string(matched) + " / " + std::to_string(large) + ": " + detail;
  res.checks.push_back({name + ": PCL's large planes found by the cells (2 deg, >= 70 % of PCL's inliers, >= 90 % pure)",
                        large > 0 && matched == large, counts});
  res.targets.push_back({name + ": PCL's large planes with >= 90 % of their inliers shared",
                         large > 0 && on_target == large,
                         std::to_string(on_target) + " / " + std::to_string(large)});
}

// Organized cloud: ExtractPlanesOrganized with the cell segmenter (the checks) and PCL's (the
// cross-check), each timed over `repeats` runs.
Status RunOrganizedFile(const std::string& name, const pcl::PointCloud<pcl::PointXYZ>& cloud,
                        const std::vector<Eigen::Vector3f>& pts, const mapping::PlaneExtractionOptions& opt,
                        int repeats, nlohmann::json& fj, ExperimentResult& res) {
  auto cells = Segment(cloud, pts, opt, repeats);
  if (!cells) return std::unexpected(cells.error());
  mapping::PlaneExtractionOptions pcl_opt = opt;
  pcl_opt.segmenter = mapping::PlaneSegmenter::kPcl;
  auto pcl = Segment(cloud, pts, pcl_opt, repeats);
  if (!pcl) return std::unexpected(pcl.error());
  const auto& planes = cells->planes;
  fj["method"] = "organized";
  fj["ms_per_frame"] = cells->ms;
  fj["pcl_ms_per_frame"] = pcl->ms;
  fj["planes"] = nlohmann::json::array();
  int horizontal = -1;
  for (size_t i = 0; i < planes.size(); ++i) {
    const auto& p = planes[i];
    fj["planes"].push_back(PlaneJson(p));
    const double up = -p.coefficients[1];  // normal . (0, -1, 0), normals face the sensor
    if (horizontal < 0 && up > std::cos(M_PI / 3) && mapping::HullArea(p.hull) >= 0.1 && p.inliers >= 10000)
      horizontal = static_cast<int>(i);
  }
  CrossCheckPcl(name, *cells, *pcl, pts, opt, fj, res);
  res.json["files"].push_back(fj);
  ReportOrganized(name, planes, cells->ms, horizontal, res);
  res.table.emplace_back(name + " (PCL)", Fmt("%.0f planes, %.1f ms/frame", pcl->planes.size(), pcl->ms));
  return {};
}

}  // namespace

Result<ExperimentResult> RunPlanes(const EvalContext& ctx) {
  if (ctx.args.empty())
    return MakeError(ErrorCode::kInvalidArgument, "usage: semnav-eval planes FILE.pcd...");
  ExperimentResult res;
  res.json["files"] = nlohmann::json::array();
  // Real-data options (the core defaults are tuned on the simulator's far, noisy walls): a
  // 10 px fixed smoothing window keeps the close-range Kinect table tops intact.
  mapping::PlaneExtractionOptions opt;
  opt.normal_smoothing_size = 10.0f;
  opt.depth_dependent_smoothing = false;
  opt.min_inliers = 1000;
  opt.max_curvature = 0.02;
  opt.segmenter = mapping::PlaneSegmenter::kCells;
  const int repeats = ctx.quick ? 1 : 5;
  for (const auto& path : ctx.args) {
    const std::string name = std::filesystem::path(path).filename().string();
    pcl::PointCloud<pcl::PointXYZ> cloud;
    if (pcl::io::loadPCDFile(path, cloud) != 0)
      return MakeError(ErrorCode::kIo, "cannot load PCD file " + path);
    std::vector<Eigen::Vector3f> pts;
    pts.reserve(cloud.size());
    for (const auto& p : cloud.points) pts.emplace_back(p.x, p.y, p.z);
    nlohmann::json fj = {{"file", name}, {"width", cloud.width}, {"height", cloud.height}};

    if (cloud.height <= 1) {  // unorganized: RANSAC
      RunRansacFile(ctx, name, pts, fj, res);
      continue;
    }
    if (auto st = RunOrganizedFile(name, cloud, pts, opt, repeats, fj, res); !st) return std::unexpected(st.error());
  }
  return res;
}

}  // namespace semnav::eval
