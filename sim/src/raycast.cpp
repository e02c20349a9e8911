#include "semnav/sim/raycast.h"

#include <algorithm>
#include <array>
#include <cassert>
#include <cmath>
#include <limits>

namespace semnav::sim {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Slab with the bounds given minus the origin (lo_b - p, hi_b - p) and the inverse direction
// (the camera's tiled cast works the bounds out once per frame).
inline bool SlabFrom(double lo_off, double hi_off, double inv, double* lo, double* hi) {
  double t0 = lo_off * inv, t1 = hi_off * inv;
  if (t0 > t1) std::swap(t0, t1);
  *lo = std::max(*lo, t0);
  *hi = std::min(*hi, t1);
  return *lo <= *hi;
}

// UnitCircle with the origin's constant term c = px^2 + py^2 - 1 and inside = (c <= 0) given.
inline bool UnitCircleFrom(double px, double py, double c, bool inside, double qx, double qy,
                           double* lo, double* hi) {
  const double a = qx * qx + qy * qy;
  if (a < 1e-24) return inside;
  const double b = px * qx + py * qy;
  const double disc = b * b - a * c;
  if (disc < 0) return false;
  const double s = std::sqrt(disc);
  *lo = std::max(*lo, (-b - s) / a);
  *hi = std::min(*hi, (-b + s) / a);
  return *lo <= *hi;
}

// Interval [*lo, *hi] of t where lo_b <= p + t q <= hi_b; false if empty.
inline bool Slab(double p, double q, double lo_b, double hi_b, double* lo, double* hi) {
  if (std::abs(q) < 1e-15) return p >= lo_b && p <= hi_b;
  return SlabFrom(lo_b - p, hi_b - p, 1.0 / q, lo, hi);
}

// Interval of t inside the unit circle for the 2D ray p + t q.
inline bool UnitCircle(double px, double py, double qx, double qy, double* lo, double* hi) {
  // A vertical ray (qx, qy ~ 0) is inside for all t or never.
  return UnitCircleFrom(px, py, px * px + py * py - 1.0, px * px + py * py <= 1.0, qx, qy, lo, hi);
}

// A hit at ray parameter t on `p` replaces `best` when it is nearer.
inline void TakeIfNearer(const Prim& p, double t, Hit* best) {
  if (t < best->t) {
    best->t = t;
    best->kind = p.kind;
    best->albedo = p.albedo;
    best->owner = p.owner;
  }
}
}  // namespace

Prim Prim::Box(const Eigen::Vector2d& c, double half_len, double half_wid, double yaw, double z0,
               double z1) {
  Prim p;
  p.shape = Shape::kBox;
  p.center = c;
  p.cos_yaw = std::cos(yaw);
  p.sin_yaw = std::sin(yaw);
  p.a = half_len;
  p.b = half_wid;
  p.inv_a = 1.0 / half_len;
  p.inv_b = 1.0 / half_wid;
  p.z0 = z0;
  p.z1 = z1;
  return p;
}

Prim Prim::Segment(const Eigen::Vector2d& from, const Eigen::Vector2d& to, double thickness,
                   double z0, double z1) {
  const Eigen::Vector2d d = to - from;
  return Box(0.5 * (from + to), 0.5 * d.norm(), 0.5 * thickness, std::atan2(d.y(), d.x()), z0, z1);
}

Prim Prim::Cylinder(const Eigen::Vector2d& c, double r, double z0, double z1) {
  Prim p;
  p.shape = Shape::kCylinder;
  p.center = c;
  p.a = p.b = r;
  p.inv_a = p.inv_b = 1.0 / r;
  p.z0 = z0;
  p.z1 = z1;
  return p;
}

Prim Prim::Ellipse(const Eigen::Vector2d& c, double a, double b, double yaw, double z0, double z1) {
  Prim p = Box(c, a, b, yaw, z0, z1);
  p.shape = Shape::kEllipse;
  return p;
}

Prim Prim::Sphere(const Eigen::Vector3d& c, double r) {
  Prim p;
  p.shape = Shape::kSphere;
  p.center = c.head<2>();
  p.a = p.b = r;
  p.z0 = c.z();
  p.z1 = c.z();
  return p;
}

Prim Prim::Capsule(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1, double r) {
  Prim p;
  p.shape = Shape::kCapsule;
  p.p0 = p0;
  p.p1 = p1;
  p.a = p.b = r;
  p.center = 0.5 * (p0 + p1).head<2>();
  p.z0 = std::min(p0.z(), p1.z()) - r;
  p.z1 = std::max(p0.z(), p1.z()) + r;
  return p;
}

Prim& Prim::With(SurfaceKind k, int albedo_value, std::uint8_t vis, int owner_id) {
  kind = k;
  albedo = static_cast<std::uint8_t>(std::clamp(albedo_value, 0, 255));
  visibility = vis;
  owner = owner_id;
  return *this;
}

Eigen::Vector2d Prim::BoxMin() const {
  if (shape == Shape::kCapsule) return p0.head<2>().cwiseMin(p1.head<2>()) - Eigen::Vector2d(a, a);
  if (shape == Shape::kBox || shape == Shape::kEllipse) {
    const double ex = std::abs(cos_yaw) * a + std::abs(sin_yaw) * b;
    const double ey = std::abs(sin_yaw) * a + std::abs(cos_yaw) * b;
    return center - Eigen::Vector2d(ex, ey);
  }
  return center - Eigen::Vector2d(a, a);
}

Eigen::Vector2d Prim::BoxMax() const {
  if (shape == Shape::kCapsule) return p0.head<2>().cwiseMax(p1.head<2>()) + Eigen::Vector2d(a, a);
  return 2.0 * center - BoxMin();
}
double Prim::ZMax() const { return shape == Shape::kSphere ? z0 + a : z1; }
double Prim::ZMin() const { return shape == Shape::kSphere ? z0 - a : z0; }

namespace {
// Distance from p to the 2D segment a-b.
double SegmentDistance(const Eigen::Vector2d& p, const Eigen::Vector2d& a,
                       const Eigen::Vector2d& b) {
  const Eigen::Vector2d ab = b - a;
  const double l2 = ab.squaredNorm();
  const double t = l2 > 0 ? std::clamp((p - a).dot(ab) / l2, 0.0, 1.0) : 0.0;
  return (p - (a + t * ab)).norm();
}

// Ray o + t d (d need not be unit) against a capsule; entry t or +inf.
double CapsuleIntersect(const Eigen::Vector3d& o, const Eigen::Vector3d& d,
                        const Eigen::Vector3d& pa, const Eigen::Vector3d& pb, double r,
                        double t_min) {
  const Eigen::Vector3d ba = pb - pa, oa = o - pa;
  const double baba = ba.dot(ba), bard = ba.dot(d), baoa = ba.dot(oa), rdoa = d.dot(oa),
               oaoa = oa.dot(oa), rdrd = d.dot(d);
  const double qa = baba * rdrd - bard * bard;
  const double qb = baba * rdoa - baoa * bard;
  const double qc = baba * oaoa - baoa * baoa - r * r * baba;
  double best = kInf;
  if (qa > 1e-18) {
    const double h = qb * qb - qa * qc;
    if (h >= 0) {
      const double t = (-qb - std::sqrt(h)) / qa;
      const double y = baoa + t * bard;
      if (y > 0 && y < baba && t >= t_min) return t;
    }
  }
  // End spheres.
  for (const Eigen::Vector3d* c : {&pa, &pb}) {
    const Eigen::Vector3d oc = o - *c;
    const double b = d.dot(oc), cc = oc.dot(oc) - r * r;
    const double h = b * b - rdrd * cc;
    if (h < 0) continue;
    const double t = (-b - std::sqrt(h)) / rdrd;
    if (t >= t_min && t < best) best = t;
  }
  return best;
}
}  // namespace

double Prim::Intersect(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t_min) const {
  double lo = -kInf, hi = kInf;
  const double px = o.x() - center.x(), py = o.y() - center.y();
  switch (shape) {
    case Shape::kCapsule:
      return CapsuleIntersect(o, d, p0, p1, a, t_min);
    case Shape::kSphere: {
      const double pz = o.z() - z0;
      const double qa = d.squaredNorm();
      const double qb = px * d.x() + py * d.y() + pz * d.z();
      const double qc = px * px + py * py + pz * pz - a * a;
      const double disc = qb * qb - qa * qc;
      if (disc < 0 || qa < 1e-24) return kInf;
      const double t = (-qb - std::sqrt(disc)) / qa;
      return t >= t_min ? t : kInf;
    }
    case Shape::kCylinder:
      if (!UnitCircle(px * inv_a, py * inv_a, d.x() * inv_a, d.y() * inv_a, &lo, &hi)) return kInf;
      break;
    case Shape::kBox: {
      const double lx = cos_yaw * px + sin_yaw * py, ly = -sin_yaw * px + cos_yaw * py;
      const double qx = cos_yaw * d.x() + sin_yaw * d.y(), qy = -sin_yaw * d.x() + cos_yaw * d.y();
      if (!Slab(lx, qx, -a, a, &lo, &hi) || !Slab(ly, qy, -b, b, &lo, &hi)) return kInf;
      break;
    }
    case Shape::kEllipse: {
      const double lx = cos_yaw * px + sin_yaw * py, ly = -sin_yaw * px + cos_yaw * py;
      const double qx = cos_yaw * d.x() + sin_yaw * d.y(), qy = -sin_yaw * d.x() + cos_yaw * d.y();
      if (!UnitCircle(lx * inv_a, ly * inv_b, qx * inv_a, qy * inv_b, &lo, &hi)) return kInf;
      break;
    }
  }
  if (!Slab(o.z(), d.z(), z0, z1, &lo, &hi)) return kInf;
  // An entry before t_min means the origin is inside or the solid is behind: not a hit.
  return lo >= t_min ? lo : kInf;
}

bool Prim::FootprintWithin(const Eigen::Vector2d& p, double radius) const {
  const Eigen::Vector2d d = p - center;
  switch (shape) {
    case Shape::kCapsule:
      return SegmentDistance(p, p0.head<2>(), p1.head<2>()) <= a + radius;
    case Shape::kCylinder:
    case Shape::kSphere:
      return d.norm() <= a + radius;
    case Shape::kBox: {
      const double lx = cos_yaw * d.x() + sin_yaw * d.y(), ly = -sin_yaw * d.x() + cos_yaw * d.y();
      const double ex = std::max(0.0, std::abs(lx) - a), ey = std::max(0.0, std::abs(ly) - b);
      return ex * ex + ey * ey <= radius * radius;
    }
    case Shape::kEllipse: {
      const double lx = cos_yaw * d.x() + sin_yaw * d.y(), ly = -sin_yaw * d.x() + cos_yaw * d.y();
      const double ex = lx / (a + radius), ey = ly / (b + radius);
      return ex * ex + ey * ey <= 1.0;
    }
  }
  return false;
}

bool Prim::FootprintContains(const Eigen::Vector2d& p, double margin) const {
  const Eigen::Vector2d d = p - center;
  switch (shape) {
    case Shape::kCapsule:
      return FootprintWithin(p, margin);
    case Shape::kCylinder:
    case Shape::kSphere:
      return d.norm() <= a + margin;
    case Shape::kBox: {
      const double lx = cos_yaw * d.x() + sin_yaw * d.y(), ly = -sin_yaw * d.x() + cos_yaw * d.y();
      return std::abs(lx) <= a + margin && std::abs(ly) <= b + margin;
    }
    case Shape::kEllipse:
      return FootprintWithin(p, margin);
  }
  return false;
}

void Scene::SetStatic(std::vector<Prim> prims, double cell_size) {
  assert(cell_size > 0);
  static_ = std::move(prims);
  cell_ = cell_size;
  lo_ = Eigen::Vector2d(-1, -1);
  hi_ = Eigen::Vector2d(1, 1);
  z_top_ = 0.0;
  if (!static_.empty()) {
    lo_ = static_[0].BoxMin();
    hi_ = static_[0].BoxMax();
  }
  for (const Prim& p : static_) {
    lo_ = lo_.cwiseMin(p.BoxMin());
    hi_ = hi_.cwiseMax(p.BoxMax());
    z_top_ = std::max(z_top_, p.ZMax());
  }
  z_top_all_ = z_top_;
  for (const GroupBound& g : groups_) z_top_all_ = std::max(z_top_all_, g.z1);
  lo_ -= Eigen::Vector2d(cell_, cell_);
  hi_ += Eigen::Vector2d(cell_, cell_);
  nx_ = std::max(1, static_cast<int>(std::ceil((hi_.x() - lo_.x()) / cell_)));
  ny_ = std::max(1, static_cast<int>(std::ceil((hi_.y() - lo_.y()) / cell_)));
  hi_ = lo_ + Eigen::Vector2d(nx_ * cell_, ny_ * cell_);
  std::vector<std::vector<int>> lists(static_cast<size_t>(nx_) * ny_);
  for (int k = 0; k < static_cast<int>(static_.size()); ++k) {
    const Prim& p = static_[k];
    const Eigen::Vector2d mn = p.BoxMin(), mx = p.BoxMax();
    const int i0 = std::clamp(static_cast<int>((mn.x() - lo_.x()) / cell_), 0, nx_ - 1);
    const int i1 = std::clamp(static_cast<int>((mx.x() - lo_.x()) / cell_), 0, nx_ - 1);
    const int j0 = std::clamp(static_cast<int>((mn.y() - lo_.y()) / cell_), 0, ny_ - 1);
    const int j1 = std::clamp(static_cast<int>((mx.y() - lo_.y()) / cell_), 0, ny_ - 1);
    for (int j = j0; j <= j1; ++j) {
      for (int i = i0; i <= i1; ++i) {
        // Skip cells the footprint does not touch (long diagonal walls).
        const Eigen::Vector2d cc = lo_ + Eigen::Vector2d((i + 0.5) * cell_, (j + 0.5) * cell_);
        if (!p.FootprintWithin(cc, cell_ * 0.7072)) continue;
        lists[static_cast<size_t>(j) * nx_ + i].push_back(k);
      }
    }
  }
  offsets_.assign(lists.size() + 1, 0);
  cells_.clear();
  for (size_t c = 0; c < lists.size(); ++c) {
    cells_.insert(cells_.end(), lists[c].begin(), lists[c].end());
    offsets_[c + 1] = static_cast<int>(cells_.size());
  }
}

void Scene::ClearDynamic() {
  dynamic_.clear();
  groups_.clear();
  z_top_all_ = z_top_;
}

void Scene::AddDynamicGroup(const std::vector<Prim>& prims) {
  if (prims.empty()) return;
  GroupBound g;
  Eigen::Vector2d mn = prims[0].BoxMin(), mx = prims[0].BoxMax();
  g.z0 = prims[0].ZMin();
  g.z1 = prims[0].ZMax();
  for (const Prim& p : prims) {
    mn = mn.cwiseMin(p.BoxMin());
    mx = mx.cwiseMax(p.BoxMax());
    g.z0 = std::min(g.z0, p.ZMin());
    g.z1 = std::max(g.z1, p.ZMax());
  }
  g.center = 0.5 * (mn + mx);
  g.radius = 0.5 * (mx - mn).norm();
  g.begin = static_cast<int>(dynamic_.size());
  dynamic_.insert(dynamic_.end(), prims.begin(), prims.end());
  g.end = static_cast<int>(dynamic_.size());
  groups_.push_back(g);
  z_top_all_ = std::max(z_top_all_, g.z1);
}

Hit Scene::Cast(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t_min, double t_max,
                std::uint8_t mask, bool floor, const int* group_subset, int n_subset) const {
  Hit best;
  best.t = t_max;
  const double t_end = CastFloor(o, d, t_min, floor, &best);
  CastDynamic(o, d, t_min, t_end, mask, group_subset, n_subset, &best);
  if (!CastStatic(o, d, t_min, t_end, mask, &best)) return best;
  if (best.kind == SurfaceKind::kNone) best.t = kInf;
  return best;
}

inline double Scene::CastFloor(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t_min,
                               bool floor, Hit* best) const {
  // Analytic floor, and the world's top: nothing is hit above z_top.
  if (d.z() < 0 && o.z() > 0) {
    const double tf = -o.z() / d.z();
    if (floor && tf >= t_min && tf < best->t) {
      best->t = tf;
      best->kind = SurfaceKind::kFloor;
      best->albedo = static_cast<std::uint8_t>(floor_albedo);
    }
  }
  double t_end = best->t;
  if (d.z() > 0) {
    const double z_top = z_top_all_;
    if (o.z() >= z_top)
      t_end = std::min(t_end, t_min);
    else
      t_end = std::min(t_end, (z_top - o.z()) / d.z());
  }
  return t_end;
}

void Scene::CastDynamic(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t_min,
                        double t_end, std::uint8_t mask, const int* group_subset, int n_subset,
                        Hit* best) const {
  const int n_groups = group_subset ? n_subset : static_cast<int>(groups_.size());
  for (int gi = 0; gi < n_groups; ++gi) {
    const GroupBound& g = groups_[group_subset ? group_subset[gi] : gi];
    // Bounding cylinder test.
    double lo = t_min, hi = t_end;
    // Distance of the xy line from the group centre vs its radius (cheap reject).
    const double px = o.x() - g.center.x(), py = o.y() - g.center.y();
    const double qq = d.x() * d.x() + d.y() * d.y();
    const double cross = px * d.y() - py * d.x();
    if (qq > 1e-24 && cross * cross > g.radius * g.radius * qq) continue;
    const double ir = 1.0 / g.radius;
    if (!UnitCircle(px * ir, py * ir, d.x() * ir, d.y() * ir, &lo, &hi)) continue;
    if (!Slab(o.z(), d.z(), g.z0, g.z1, &lo, &hi)) continue;
    if (lo > best->t) continue;
    for (int k = g.begin; k < g.end; ++k) {
      const Prim& p = dynamic_[k];
      if (!(p.visibility & mask)) continue;
      TakeIfNearer(p, p.Intersect(o, d, t_min), best);
    }
  }
}

bool Scene::CastStatic(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t_min,
                       double t_end, std::uint8_t mask, Hit* best) const {
  double t0 = t_min, t1 = std::min(t_end, best->t);
  if (!Slab(o.x(), d.x(), lo_.x(), hi_.x() - 1e-9, &t0, &t1)) return false;
  if (!Slab(o.y(), d.y(), lo_.y(), hi_.y() - 1e-9, &t0, &t1)) return false;
  const double sx = o.x() + t0 * d.x(), sy = o.y() + t0 * d.y();
  int i = std::clamp(static_cast<int>((sx - lo_.x()) / cell_), 0, nx_ - 1);
  int j = std::clamp(static_cast<int>((sy - lo_.y()) / cell_), 0, ny_ - 1);
  const int step_i = d.x() > 0 ? 1 : -1, step_j = d.y() > 0 ? 1 : -1;
  const double inv_x = std::abs(d.x()) > 1e-15 ? 1.0 / d.x() : kInf;
  const double inv_y = std::abs(d.y()) > 1e-15 ? 1.0 / d.y() : kInf;
  auto next_boundary = [&](int c, int step, double origin, double oc, double inv) {
    if (std::isinf(inv)) return kInf;
    const double edge = origin + (c + (step > 0 ? 1 : 0)) * cell_;
    return (edge - oc) * inv;
  };
  double t_next_x = next_boundary(i, step_i, lo_.x(), o.x(), inv_x);
  double t_next_y = next_boundary(j, step_j, lo_.y(), o.y(), inv_y);
  const double dt_x = std::isinf(inv_x) ? kInf : cell_ * std::abs(inv_x);
  const double dt_y = std::isinf(inv_y) ? kInf : cell_ * std::abs(inv_y);
  // Mailbox: prims spanning several cells (walls) are tested once per ray.
  constexpr int kMailbox = 8;
  int tested[kMailbox];
  int n_tested = 0;
  while (true) {
    const size_t c = static_cast<size_t>(j) * nx_ + i;
    for (int k = offsets_[c]; k < offsets_[c + 1]; ++k) {
      const int id = cells_[k];
      const Prim& p = static_[id];
      if (!(p.visibility & mask)) continue;
      bool seen = false;
      for (int m = 0; m < std::min(n_tested, kMailbox); ++m) seen |= tested[m] == id;
      if (seen) continue;
      tested[n_tested++ % kMailbox] = id;
      TakeIfNearer(p, p.Intersect(o, d, t_min), best);
    }
    const double t_cell_end = std::min(t_next_x, t_next_y);
    if (best->t <= t_cell_end || t_cell_end >= t1) break;
    if (t_next_x < t_next_y) {
      i += step_i;
      t_next_x += dt_x;
      if (i < 0 || i >= nx_) break;
    } else {
      j += step_j;
      t_next_y += dt_y;
      if (j < 0 || j >= ny_) break;
    }
  }
  return true;
}

Status FrameCastOptions::Validate() const {
  if (!(tile_px >= 0 && tile_px <= 256))
    return MakeError(ErrorCode::kInvalidArgument, "camera.cast.tile_px must be in [0, 256] px");
  if (!(near_clip > 0 && near_clip <= 1.0))
    return MakeError(ErrorCode::kInvalidArgument, "camera.cast.near_clip must be in (0, 1] m");
  return OkStatus();
}

FrameCaster::FrameCaster(const Scene& scene, const Eigen::Isometry3d& cam,
                         const CameraIntrinsics& k, std::uint8_t mask, double t_max,
                         const FrameCastOptions& options)
    : scene_(scene), o_(cam.translation()), t_max_(t_max), tile_(std::max(1, options.tile_px)) {
  tiles_x_ = (k.width + tile_ - 1) / tile_;
  const int tiles_y = (k.height + tile_ - 1) / tile_;
  tile_of_u_.resize(k.width);
  tile_of_v_.resize(k.height);
  for (int u = 0; u < k.width; ++u) tile_of_u_[u] = u / tile_;
  for (int v = 0; v < k.height; ++v) tile_of_v_[v] = v / tile_ * tiles_x_;
  const Eigen::Isometry3d to_cam = cam.inverse();
  const double zc = options.near_clip;
  // A pixel centre's ray (x, y, 1) has |x| <= tx, |y| <= ty: a point of it nearer than zc lies
  // within r0 of the optical centre.
  const double tx = std::max(k.cx, k.width - 1 - k.cx) / k.fx;
  const double ty = std::max(k.cy, k.height - 1 - k.cy) / k.fy;
  const double r0 = 1.01 * zc * std::sqrt(1.0 + tx * tx + ty * ty);
  std::vector<Entry> found;
  auto add = [&](const Prim& p) {
    if (!(p.visibility & mask)) return;
    const Eigen::Vector2d mn = p.BoxMin(), mx = p.BoxMax();
    const Eigen::Vector3d lo(mn.x(), mn.y(), p.ZMin()), hi(mx.x(), mx.y(), p.ZMax());
    std::array<Eigen::Vector3d, 8> c;
    double z_min = kInf, z_max = -kInf;
    for (int i = 0; i < 8; ++i) {
      c[i] = to_cam * Eigen::Vector3d((i & 1) ? hi.x() : lo.x(), (i & 2) ? hi.y() : lo.y(),
                                      (i & 4) ? hi.z() : lo.z());
      z_min = std::min(z_min, c[i].z());
      z_max = std::max(z_max, c[i].z());
    }
    if (z_max < 0) return;  // behind the camera
    double z_near = 0.0;
    int u0 = 0, u1 = k.width - 1, v0 = 0, v1 = k.height - 1;
    if ((o_.cwiseMax(lo).cwiseMin(hi) - o_).norm() > r0) {
      // Every hit is at depth >= zc: the rectangle of the box clipped there (its corners in
      // front and its edges' crossings of the clip plane, projected).
      z_near = std::max(zc, z_min);
      double pu0 = kInf, pu1 = -kInf, pv0 = kInf, pv1 = -kInf;
      auto take = [&](const Eigen::Vector3d& q) {
        const double pu = k.fx * q.x() / q.z() + k.cx, pv = k.fy * q.y() / q.z() + k.cy;
        pu0 = std::min(pu0, pu), pu1 = std::max(pu1, pu);
        pv0 = std::min(pv0, pv), pv1 = std::max(pv1, pv);
      };
      for (int i = 0; i < 8; ++i) {
        if (c[i].z() >= zc) take(c[i]);
        for (int bit : {1, 2, 4}) {
          const int j = i | bit;
          if (j == i || (c[i].z() < zc) == (c[j].z() < zc)) continue;
          const double s = (zc - c[i].z()) / (c[j].z() - c[i].z());
          Eigen::Vector3d q = c[i] + s * (c[j] - c[i]);
          q.z() = zc;
          take(q);
        }
      }
      if (!(pu0 <= pu1)) return;  // nothing in front of the clip plane
      auto px = [](double x, int n) { return static_cast<int>(std::clamp(x, -1.0, n + 0.0)); };
      u0 = std::max(0, px(std::floor(pu0) - 1, k.width));
      u1 = std::min(k.width - 1, px(std::ceil(pu1) + 1, k.width));
      v0 = std::max(0, px(std::floor(pv0) - 1, k.height));
      v1 = std::min(k.height - 1, px(std::ceil(pv1) + 1, k.height));
      if (u0 > u1 || v0 > v1) return;  // outside the image
    }
    z_near = z_near * (1.0 - 1e-9) - 1e-9;  // the intersection's rounding
    if (z_near >= t_max) return;
    found.push_back({z_near, static_cast<int>(prepared_.size()), static_cast<std::int16_t>(u0),
                     static_cast<std::int16_t>(u1), static_cast<std::int16_t>(v0),
                     static_cast<std::int16_t>(v1)});
    // What Prim::Intersect computes from the origin alone, in its order of operations.
    Prepared q{};
    q.prim = &p;
    q.shape = p.shape;
    q.z_inside = o_.z() >= p.z0 && o_.z() <= p.z1;
    q.z_lo = p.z0 - o_.z();
    q.z_hi = p.z1 - o_.z();
    q.cos_yaw = p.cos_yaw;
    q.sin_yaw = p.sin_yaw;
    q.inv_a = p.inv_a;
    q.inv_b = p.inv_b;
    const double px = o_.x() - p.center.x(), py = o_.y() - p.center.y();
    const double lx = p.cos_yaw * px + p.sin_yaw * py, ly = -p.sin_yaw * px + p.cos_yaw * py;
    if (p.shape == Shape::kBox) {
      q.px = lx, q.py = ly;
      q.x_lo = -p.a - lx, q.x_hi = p.a - lx, q.y_lo = -p.b - ly, q.y_hi = p.b - ly;
      q.x_inside = lx >= -p.a && lx <= p.a;
      q.y_inside = ly >= -p.b && ly <= p.b;
    } else if (p.shape == Shape::kCylinder || p.shape == Shape::kEllipse) {
      q.px = p.shape == Shape::kCylinder ? px * p.inv_a : lx * p.inv_a;
      q.py = p.shape == Shape::kCylinder ? py * p.inv_a : ly * p.inv_b;
      q.c = q.px * q.px + q.py * q.py - 1.0;
      q.x_inside = q.px * q.px + q.py * q.py <= 1.0;
    } else if (p.shape == Shape::kSphere) {
      q.px = px, q.py = py, q.pz = o_.z() - p.z0;
      q.c = px * px + py * py + q.pz * q.pz - p.a * p.a;
    } else {  // capsule
      q.ba = p.p1 - p.p0, q.oa = o_ - p.p0, q.ob = o_ - p.p1;
      q.baba = q.ba.dot(q.ba), q.baoa = q.ba.dot(q.oa);
      q.c = q.baba * q.oa.dot(q.oa) - q.baoa * q.baoa - p.a * p.a * q.baba;
      q.cc_a = q.oa.dot(q.oa) - p.a * p.a;
      q.cc_b = q.ob.dot(q.ob) - p.a * p.a;
    }
    prepared_.push_back(q);
  };
  // Dynamic prims first: Scene::Cast tests them before the static ones.
  for (const Prim& p : scene.dynamic_) add(p);
  for (const Prim& p : scene.static_) add(p);
  std::stable_sort(found.begin(), found.end(),
                   [](const Entry& a, const Entry& b) { return a.z_near < b.z_near; });
  offsets_.assign(static_cast<size_t>(tiles_x_) * tiles_y + 1, 0);
  auto for_tiles = [&](const Entry& e, auto&& f) {
    for (int j = e.v0 / tile_; j <= e.v1 / tile_; ++j)
      for (int i = e.u0 / tile_; i <= e.u1 / tile_; ++i) f(static_cast<size_t>(j) * tiles_x_ + i);
  };
  for (const Entry& e : found) for_tiles(e, [&](size_t t) { ++offsets_[t + 1]; });
  for (size_t t = 1; t < offsets_.size(); ++t) offsets_[t] += offsets_[t - 1];
  entries_.resize(static_cast<size_t>(offsets_.back()));
  std::vector<int> next(offsets_.begin(), offsets_.end() - 1);
  for (const Entry& e : found) for_tiles(e, [&](size_t t) { entries_[next[t]++] = e; });
}

inline double FrameCaster::Intersect(const Prepared& p, const Eigen::Vector3d& d,
                                     double inv_dz) const {
  double lo = -kInf, hi = kInf;
  switch (p.shape) {
    case Shape::kBox: {
      const double qx = p.cos_yaw * d.x() + p.sin_yaw * d.y();
      const double qy = -p.sin_yaw * d.x() + p.cos_yaw * d.y();
      if (std::abs(qx) < 1e-15) {
        if (!p.x_inside) return kInf;
      } else if (!SlabFrom(p.x_lo, p.x_hi, 1.0 / qx, &lo, &hi)) {
        return kInf;
      }
      if (std::abs(qy) < 1e-15) {
        if (!p.y_inside) return kInf;
      } else if (!SlabFrom(p.y_lo, p.y_hi, 1.0 / qy, &lo, &hi)) {
        return kInf;
      }
      break;
    }
    case Shape::kCylinder:
      if (!UnitCircleFrom(p.px, p.py, p.c, p.x_inside, d.x() * p.inv_a, d.y() * p.inv_a, &lo, &hi))
        return kInf;
      break;
    case Shape::kEllipse: {
      const double qx = p.cos_yaw * d.x() + p.sin_yaw * d.y();
      const double qy = -p.sin_yaw * d.x() + p.cos_yaw * d.y();
      if (!UnitCircleFrom(p.px, p.py, p.c, p.x_inside, qx * p.inv_a, qy * p.inv_b, &lo, &hi))
        return kInf;
      break;
    }
    case Shape::kSphere: {
      const double qa = d.squaredNorm();
      const double qb = p.px * d.x() + p.py * d.y() + p.pz * d.z();
      const double disc = qb * qb - qa * p.c;
      if (disc < 0 || qa < 1e-24) return kInf;
      const double t = (-qb - std::sqrt(disc)) / qa;
      return t >= 0.0 ? t : kInf;
    }
    case Shape::kCapsule: {
      const double bard = p.ba.dot(d), rdoa = d.dot(p.oa), rdrd = d.dot(d);
      const double qa = p.baba * rdrd - bard * bard;
      const double qb = p.baba * rdoa - p.baoa * bard;
      if (qa > 1e-18) {
        const double h = qb * qb - qa * p.c;
        if (h >= 0) {
          const double t = (-qb - std::sqrt(h)) / qa;
          const double y = p.baoa + t * bard;
          if (y > 0 && y < p.baba && t >= 0.0) return t;
        }
      }
      double best = kInf;  // the end spheres
      for (int end = 0; end < 2; ++end) {
        const double b = d.dot(end == 0 ? p.oa : p.ob), cc = end == 0 ? p.cc_a : p.cc_b;
        const double h = b * b - rdrd * cc;
        if (h < 0) continue;
        const double t = (-b - std::sqrt(h)) / rdrd;
        if (t >= 0.0 && t < best) best = t;
      }
      return best;
    }
  }
  if (std::abs(d.z()) < 1e-15) {
    if (!p.z_inside) return kInf;
  } else if (!SlabFrom(p.z_lo, p.z_hi, inv_dz, &lo, &hi)) {
    return kInf;
  }
  return lo >= 0.0 ? lo : kInf;
}

Hit FrameCaster::Cast(int u, int v, const Eigen::Vector3d& d) const {
  Hit best;
  best.t = t_max_;
  const double t_end = scene_.CastFloor(o_, d, 0.0, true, &best);
  const double inv_dz = 1.0 / d.z();
  const size_t tile = static_cast<size_t>(tile_of_v_[v] + tile_of_u_[u]);
  for (int k = offsets_[tile]; k < offsets_[tile + 1]; ++k) {
    const Entry& e = entries_[k];
    if (e.z_near > t_end || e.z_near >= best.t) break;  // this one and the rest are farther
    if (u < e.u0 || u > e.u1 || v < e.v0 || v > e.v1) continue;
    const Prepared& p = prepared_[e.prepared];
    TakeIfNearer(*p.prim, Intersect(p, d, inv_dz), &best);
  }
  if (best.kind == SurfaceKind::kNone) best.t = kInf;
  return best;
}

}  // namespace semnav::sim
