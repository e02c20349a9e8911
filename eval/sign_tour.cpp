// Door-sign tours and detector scoring (paper §3.2) for semnav-eval train-signs / signs.
#include "eval/sign_tour.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "eval/scripted_driver.h"
#include "semnav/core/signs/sign_text.h"

#ifndef SEMNAV_SOURCE_DIR
#define SEMNAV_SOURCE_DIR "."
#endif

namespace semnav::eval {

Status RunSignTour(const sim::World& world, const std::vector<Eigen::Vector2d>& loop,
                   const SignTourOptions& o, const StepFn& on_step, const FrameFn& on_frame,
                   int* contacts) {
  sim::SimulatorOptions so;
  so.seed = o.seed;
  so.enable_camera = true;
  so.enable_skeletons = false;
  auto created = sim::Simulator::Create(world, so);
  if (!created) return std::unexpected(created.error());
  sim::Simulator& sim = **created;
  auto driver = ScriptedDriver::Create(loop, sim.StaticOccupancy(), world.robot.radius, o.speed);
  if (!driver) return std::unexpected(driver.error());
  std::optional<LaserScan> scan;
  long frames = 0;
  while (sim.time() < o.duration - 1e-9) {
    const double t = sim.time();
    const double pan = o.sweep ? o.pan * std::sin(M_PI * t / o.pan_half_period)
                               : (static_cast<long>(t / o.pan_half_period) % 2 ? -o.pan : o.pan);
    sim.SetCameraPan(pan);
    sim.SetCommand(driver->Command(sim.true_pose(), sim.true_velocity(), so.dt));
    sim.Step();
    if (auto s = sim.TakeFrontScan()) scan = std::move(*s);
    if (on_step)
      if (auto s = on_step(sim); !s) return s;
    auto frame = sim.TakeRgbd();
    if (!frame || frames++ % std::max(1, o.frame_stride) != 0) continue;
    if (on_frame)
      if (auto s = on_frame(sim, *frame, scan); !s) return s;
  }
  if (contacts) *contacts = sim.contact_count();
  return OkStatus();
}

std::vector<Eigen::Vector2d> OfficeSignLoop(bool quick) {
  // sim/worlds/office.json: east along the corridor's south lane, (full: up the north corridor
  // to past room 216 and back,) west along the north lane, around the user Alice (3.2, 0.5).
  // The south lane is y = -0.35 so the base keeps clear of Alice (who stands at y = 0.5).
  if (quick) return {{2.0, -0.35}, {15.5, -0.3}, {15.5, 0.55}, {4.4, 0.55}, {4.4, -0.35}};
  return {{2.0, -0.35}, {19.0, -0.3}, {20.2, 0.8}, {20.2, 13.0},
          {20.2, 0.8},  {19.0, 0.55}, {4.4, 0.55}, {4.4, -0.35}};
}

std::vector<Eigen::Vector2d> HallSignLoop() {
  return {{1.0, -0.3}, {16.6, -0.3}, {16.6, 0.35}, {1.2, 0.35}};
}

Result<sim::World> LoadHallWorld() {
  return sim::LoadWorldFile(std::string(SEMNAV_SOURCE_DIR) + "/sim/worlds/signs_hall.json");
}

std::string FixedPoint(double v, int prec) {
  std::ostringstream o;
  o.setf(std::ios::fixed);
  o.precision(prec);
  o << v;
  return o.str();
}

signs::PixelBox BoxOf(const sim::SignInView& s) {
  return {s.u0, s.v0, s.u1 - s.u0 + 1, s.v1 - s.v0 + 1};
}

bool Detectable(const sim::SignInView& s, const CameraIntrinsics& k, double min_height) {
  double u0 = 1e300, u1 = -1e300, v0 = 1e300, v1 = -1e300;
  for (const auto& c : s.corners) {
    u0 = std::min(u0, c.x()), u1 = std::max(u1, c.x());
    v0 = std::min(v0, c.y()), v1 = std::max(v1, c.y());
  }
  const bool inside = u0 >= 0 && v0 >= 0 && u1 <= k.width - 1 && v1 <= k.height - 1;
  return inside && s.visible_fraction >= 0.9 && s.view_angle <= 60.0 * M_PI / 180.0 &&
         (v1 - v0) >= min_height;
}

std::string TruthText(const sim::DoorSign& s) {
  return signs::NormalizeSignText(s.room + " " + s.name);
}
std::string TruthText(const sim::SignInView& s) {
  return signs::NormalizeSignText(s.room + " " + s.name);
}

std::vector<int> ScoreDetections(const std::vector<signs::SignDetection>& dets,
                                 const std::vector<sim::SignInView>& signs,
                                 const CameraIntrinsics& k, double min_height, DetectionCounts* c) {
  std::vector<bool> detectable(signs.size()), taken(signs.size(), false);
  for (size_t i = 0; i < signs.size(); ++i) {
    detectable[i] = Detectable(signs[i], k, min_height);
    c->truth += detectable[i];
  }
  std::vector<int> match(dets.size(), -1);
  for (size_t d = 0; d < dets.size(); ++d) {  // strongest first
    int best = -1;
    double best_iou = 0.5;
    for (size_t i = 0; i < signs.size(); ++i) {
      if (!detectable[i] || taken[i]) continue;
      const double iou = signs::IntersectionOverUnion(dets[d].box, BoxOf(signs[i]));
      if (iou >= best_iou) best_iou = iou, best = static_cast<int>(i);
    }
    if (best >= 0) {
      taken[best] = true;
      match[d] = best;
      ++c->tp;
      continue;
    }
    bool dont_care = false;  // duplicates of a found sign are false positives
    for (size_t i = 0; i < signs.size() && !dont_care; ++i) {
      if (detectable[i]) continue;
      const signs::PixelBox b = BoxOf(signs[i]);
      const double cu = dets[d].box.CenterU(), cv = dets[d].box.CenterV();
      dont_care = signs::IntersectionOverUnion(dets[d].box, b) >= 0.3 ||
                  (cu >= b.x && cu < b.x + b.width && cv >= b.y && cv < b.y + b.height);
    }
    dont_care ? ++c->ignored : ++c->fp;
  }
  return match;
}

}  // namespace semnav::eval
