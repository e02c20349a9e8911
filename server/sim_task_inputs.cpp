#include "sim_task_inputs.h"

namespace semnav::server {

Result<SimTaskInputs> SimTaskInputs::Load(const std::string& detector_params) {
  auto people = PeoplePipeline::Load(detector_params);
  if (!people) return std::unexpected(people.error());
  return SimTaskInputs(std::move(*people));
}

const tasks::TickContext& SimTaskInputs::Update(sim::Simulator& sim, const OccupancyGrid* map,
                                                const tasks::SemanticContext* semantic) {
  const double now = sim.time();
  odom_ = sim.odometry();
  if (auto f = sim.TakeFrontScan()) {
    people_.OnFrontScan(*f, odom_.pose);
    front_ = std::move(f);
    front_pose_ = odom_.pose;
  }
  if (auto b = sim.TakeBackScan()) {
    people_.OnBackScan(*b, odom_.pose);
    back_ = std::move(b);
    back_pose_ = odom_.pose;
  }
  people_.Predict(now);
  tracks_ = people_.Tracks();
  gate_people_ = GatePeople(tracks_);
  sensors_ = {};
  sensors_.front_scan = front_ ? &*front_ : nullptr;
  sensors_.front_scan_pose = front_pose_;
  sensors_.back_scan = back_ ? &*back_ : nullptr;
  sensors_.back_scan_pose = back_pose_;
  sensors_.people = &gate_people_;
  sensors_.odometry_stamp = odom_.stamp;
  sensors_.odometry_pose = odom_.pose;
  sensors_.odometry_twist = odom_.twist;
  ctx_ = {};
  ctx_.stamp = now;
  ctx_.robot_pose = odom_.pose;
  ctx_.robot_velocity = odom_.twist;
  ctx_.front_scan = front_ ? &*front_ : nullptr;
  ctx_.map = map;
  ctx_.people = &tracks_;
  ctx_.semantic = semantic;
  return ctx_;
}

}  // namespace semnav::server
