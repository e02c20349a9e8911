// Ray casting against the simulated world. Every solid is a vertical prism of a convex 2D shape
// (oriented box, circle, ellipse) between z0 and z1, or a sphere or capsule; the floor is the plane
// z = 0. A ray hits a prism where its xy-interval inside the 2D shape overlaps its z-interval
// inside [z0, z1]; planar lasers are the same test with dz = 0. Static prisms live in a uniform 2D
// grid (Amanatides-Woo traversal); dynamic ones (people, door leaves) are grouped behind a bounding
// circle and tested linearly. A camera frame's rays all leave one optical centre: FrameCaster
// bins the prims into image tiles by their projected bounds instead, nearest first.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <vector>

#include "semnav/core/status.h"
#include "semnav/core/types.h"

namespace semnav::sim {

enum class Shape : std::uint8_t { kBox, kCylinder, kEllipse, kSphere, kCapsule };

enum class SurfaceKind : std::uint8_t {
  kNone,
  kFloor,
  kWall,
  kDoorFrame,
  kDoorLeaf,
  kDoorSign,
  kTableTop,
  kTableLeg,
  kObject,
  kPersonLeg,
  kPersonTorso,
  kPersonHead,
  kPersonArm,
};

// Visibility bits: which sensors see a primitive.
inline constexpr std::uint8_t kSeenByLaser = 1;
inline constexpr std::uint8_t kSeenByCamera = 2;
inline constexpr std::uint8_t kBlocksBase = 4;  // part of the base's collision world
inline constexpr std::uint8_t kSeenByAll = kSeenByLaser | kSeenByCamera | kBlocksBase;

struct Prim {
  Shape shape = Shape::kBox;
  SurfaceKind kind = SurfaceKind::kNone;
  std::uint8_t albedo = 128;
  std::uint8_t visibility = kSeenByAll;
  int owner = -1;                // e.g. person index / door index, -1 if none
  Eigen::Vector2d center{0, 0};  // m (sphere: xy of the centre)
  double cos_yaw = 1.0, sin_yaw = 0.0;
  double a = 0.0;                   // m: box half length / ellipse semi-axis along yaw / radius
  double b = 0.0;                   // m: box half width / ellipse semi-axis across yaw
  double inv_a = 0.0, inv_b = 0.0;  // 1/a, 1/b (set by the factories)
  double z0 = 0.0, z1 = 0.0;        // m: prism z range (sphere: z0 = centre height, z1 unused)
  Eigen::Vector3d p0{0, 0, 0}, p1{0, 0, 0};  // m: capsule axis end points (capsule only)

  static Prim Box(const Eigen::Vector2d& c, double half_len, double half_wid, double yaw, double z0,
                  double z1);
  // Box spanning a segment, with the given thickness.
  static Prim Segment(const Eigen::Vector2d& from, const Eigen::Vector2d& to, double thickness,
                      double z0, double z1);
  static Prim Cylinder(const Eigen::Vector2d& c, double r, double z0, double z1);
  static Prim Ellipse(const Eigen::Vector2d& c, double a, double b, double yaw, double z0,
                      double z1);
  static Prim Sphere(const Eigen::Vector3d& c, double r);
  // Capsule (not a prism): all points within r of the segment p0-p1. Used for limbs.
  static Prim Capsule(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1, double r);

  Prim& With(SurfaceKind k, int albedo_value, std::uint8_t vis = kSeenByAll, int owner_id = -1);

  // xy bounding box.
  Eigen::Vector2d BoxMin() const;
  Eigen::Vector2d BoxMax() const;
  double ZMax() const;
  double ZMin() const;
  // Entry distance t >= t_min of ray o + t d into this solid, or +inf.
  double Intersect(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t_min) const;
  // True if the 2D footprint comes within `radius` of point p (approximate for ellipses:
  // the Minkowski sum is replaced by the ellipse with inflated semi-axes).
  bool FootprintWithin(const Eigen::Vector2d& p, double radius) const;
  // True if the footprint contains p, the footprint inflated by `margin` on each side.
  bool FootprintContains(const Eigen::Vector2d& p, double margin) const;
};

struct Hit {
  double t = 0.0;  // ray parameter (distance if d is a unit vector)
  SurfaceKind kind = SurfaceKind::kNone;
  std::uint8_t albedo = 0;
  int owner = -1;
  bool hit() const { return kind != SurfaceKind::kNone; }
};

class FrameCaster;

class Scene {
 public:
  // Builds the static grid. cell_size in m.
  void SetStatic(std::vector<Prim> prims, double cell_size = 0.5);
  // Replaces the dynamic prims; each group shares one bounding circle.
  void ClearDynamic();
  void AddDynamicGroup(const std::vector<Prim>& prims);

  // First hit along o + t d for t in [t_min, t_max] among prims with (visibility & mask);
  // the floor plane z = 0 (albedo floor_albedo) is included when `floor` is true.
  // `groups` (optional) restricts the dynamic groups tested to these indices (n_groups of them),
  // e.g. those whose image-space bounds contain the pixel; nullptr tests all groups.
  Hit Cast(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t_min, double t_max,
           std::uint8_t mask, bool floor = true, const int* groups = nullptr,
           int n_groups = 0) const;

  // Bounding cylinder of a dynamic group (xy centre, radius, z range).
  struct GroupBound {
    Eigen::Vector2d center;
    double radius;
    double z0, z1;
    int begin, end;
  };
  const std::vector<GroupBound>& groups() const { return groups_; }

  const std::vector<Prim>& static_prims() const { return static_; }
  const std::vector<Prim>& dynamic_prims() const { return dynamic_; }
  Eigen::Vector2d bounds_min() const { return lo_; }
  Eigen::Vector2d bounds_max() const { return hi_; }
  int floor_albedo = 90;

 private:
  friend class FrameCaster;  // the floor step (CastFloor) for its pixels
  // Cast's steps, each lowering best->t to a nearer hit: the floor (returns how far the ray
  // stays below the world's top, capped at best->t), the dynamic groups, and the static grid
  // traversal (false when the ray misses the grid's bounds).
  double CastFloor(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t_min, bool floor,
                   Hit* best) const;
  void CastDynamic(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t_min, double t_end,
                   std::uint8_t mask, const int* group_subset, int n_subset, Hit* best) const;
  bool CastStatic(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t_min, double t_end,
                  std::uint8_t mask, Hit* best) const;

  std::vector<Prim> static_;
  std::vector<Prim> dynamic_;
  std::vector<GroupBound> groups_;
  // Grid: cell (i, j) lists static prim indices in cells_[offsets_[k] .. offsets_[k+1]).
  Eigen::Vector2d lo_{0, 0}, hi_{0, 0};
  double cell_ = 0.5;
  int nx_ = 0, ny_ = 0;
  double z_top_ = 0.0;      // static prims
  double z_top_all_ = 0.0;  // static and dynamic
  std::vector<int> offsets_;
  std::vector<int> cells_;
};

// Options of FrameCaster, the camera's tiled cast.
struct FrameCastOptions {
  // px, side of the square image tiles the prims are binned into; 0: no tiles, every pixel's ray
  // traverses the scene's grid (Scene::Cast, the reference the tiled cast is tested against).
  int tile_px = 16;
  // m, depth of the clip plane the prims' bounding boxes are projected behind; a box that comes
  // nearer the optical centre than this plane's corners covers the whole image.
  double near_clip = 0.05;

  Status Validate() const;
};

// All the rays of one pinhole camera frame against a Scene, from one optical centre. Per frame,
// each prim with (visibility & mask) gets its image rectangle (its bounding box, clipped to depth
// >= near_clip, projected and grown by a pixel) and a lower bound of its depth (the nearest
// corner). Prims are binned nearest first into image tiles; a pixel tests its tile's prims in
// that order, those whose rectangle holds it, and stops at the first that cannot come nearer
// than its hit so far. No per-ray grid traversal, dynamic groups are not tested as groups.
class FrameCaster {
 public:
  // `cam`: optical frame in the map frame (z forward, x right, y down); rays stop at t_max.
  // The scene must outlive the caster.
  FrameCaster(const Scene& scene, const Eigen::Isometry3d& cam, const CameraIntrinsics& k,
              std::uint8_t mask, double t_max, const FrameCastOptions& options);

  // The first hit of pixel (u, v)'s ray o + t d, d = R (x, y, 1) with (x, y) its normalized image
  // coordinates (t is the optical depth): Scene::Cast(o, d, 0, t_max, mask, true) up to which of
  // two surfaces hit at exactly the same t is reported; t = +inf when nothing is hit.
  Hit Cast(int u, int v, const Eigen::Vector3d& d) const;

 private:
  // A prim's ray test with what does not depend on the ray worked out once for the frame's
  // origin: the same arithmetic as Prim::Intersect, so the same t to the bit.
  struct Prepared {
    const Prim* prim;
    Shape shape;
    bool z_inside;                  // the origin's z is within [z0, z1] (rays with d.z ~ 0)
    bool x_inside, y_inside;        // box: within the slabs; circles: within the unit circle
    double cos_yaw, sin_yaw;        // box, ellipse
    double px, py;                  // the origin in the prim's frame (circles: scaled to unit)
    double x_lo, x_hi, y_lo, y_hi;  // box: slab bounds minus the origin (-a - px, ...)
    double inv_a, inv_b;
    double c;           // circles: px^2 + py^2 - 1; sphere, capsule: the quadratic's constant
    double z_lo, z_hi;  // z0 - o.z, z1 - o.z
    double pz;          // sphere: o.z - centre z
    // Capsule: axis p1 - p0, origin minus each end, their products, end-sphere constants.
    Eigen::Vector3d ba, oa, ob;
    double baba, baoa, cc_a, cc_b;
  };
  struct Entry {
    double z_near;                // m, lower bound of the optical depth of any hit on the prim
    int prepared;                 // index into prepared_
    std::int16_t u0, u1, v0, v1;  // px, inclusive image rectangle
  };
  double Intersect(const Prepared& p, const Eigen::Vector3d& d, double inv_dz) const;

  const Scene& scene_;
  Eigen::Vector3d o_;
  double t_max_;
  int tile_, tiles_x_;
  std::vector<Prepared> prepared_;
  std::vector<Entry> entries_;              // per tile, nearest first
  std::vector<int> offsets_;                // tile k: entries_[offsets_[k] .. offsets_[k + 1])
  std::vector<int> tile_of_u_, tile_of_v_;  // a pixel's tile: tile_of_v_[v] + tile_of_u_[u]
};

}  // namespace semnav::sim
