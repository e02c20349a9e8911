#include "people_pipeline.h"

namespace semnav::server {

Result<PeoplePipeline> PeoplePipeline::Load(const std::string& path,
                                            const people::TrackerOptions& tracker) {
  if (auto s = tracker.Validate(); !s) return std::unexpected(s.error());
  auto params = people::LoadDetectorParams(path);
  if (!params) return std::unexpected(params.error());
  auto leg_model = params->Get("legs");
  if (!leg_model) return MakeError(ErrorCode::kNotFound, path + ": no 'legs' model");
  auto torso_model = params->Get("torso");
  if (!torso_model) return MakeError(ErrorCode::kNotFound, path + ": no 'torso' model");
  auto legs = people::LegDetector::Create({}, *leg_model);
  if (!legs) return std::unexpected(legs.error());
  auto torso = people::TorsoDetector::Create({}, *torso_model);
  if (!torso) return std::unexpected(torso.error());
  return PeoplePipeline(std::move(*legs), std::move(*torso), tracker);
}

void PeoplePipeline::OnFrontScan(const LaserScan& scan, const Pose2& robot_pose) {
  tracker_.Update(scan.stamp, robot_pose, legs_.Detect(scan));
}

void PeoplePipeline::OnBackScan(const LaserScan& scan, const Pose2& robot_pose) {
  tracker_.Update(scan.stamp, robot_pose, torso_.Detect(scan));
}

std::vector<GatePerson> GatePeople(const std::vector<people::Track>& tracks) {
  std::vector<GatePerson> out;
  out.reserve(tracks.size());
  for (const auto& t : tracks) out.push_back({t.position(), t.velocity()});
  return out;
}

}  // namespace semnav::server
