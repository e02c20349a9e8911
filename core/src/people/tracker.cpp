#include "semnav/core/people/tracker.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <string>
#include <tuple>
#include <vector>

namespace semnav::people {

namespace {

bool Finite(const Eigen::MatrixXd& m) { return m.allFinite(); }

// A detection in the map frame.
struct MapMeasurement {
  Eigen::Vector2d z;
  Eigen::Matrix2d cov;
};

// The finite detections in the map frame, their covariance floored at floor_var.
std::vector<MapMeasurement> DetectionsInMap(const Pose2& robot_pose,
                                            const std::vector<Detection>& detections,
                                            double floor_var) {
  const double c = std::cos(robot_pose.theta), s = std::sin(robot_pose.theta);
  Eigen::Matrix2d R;
  R << c, -s, s, c;
  std::vector<MapMeasurement> meas;
  meas.reserve(detections.size());
  for (const auto& d : detections) {
    if (!d.position.allFinite() || !Finite(d.covariance)) continue;
    MapMeasurement m;
    m.z = TransformPoint(robot_pose, d.position);
    m.cov = R * d.covariance * R.transpose() + floor_var * Eigen::Matrix2d::Identity();
    meas.push_back(m);
  }
  return meas;
}

// All (squared Mahalanobis distance, track, measurement) pairs within the gate, cheapest first.
std::vector<std::tuple<double, int, int>> GatedPairs(const std::vector<Track>& tracks,
                                                     const std::vector<MapMeasurement>& meas,
                                                     double gate_chi2) {
  std::vector<std::tuple<double, int, int>> pairs;
  for (int ti = 0; ti < static_cast<int>(tracks.size()); ++ti) {
    const Track& t = tracks[ti];
    const Eigen::Matrix2d P = t.covariance.topLeftCorner<2, 2>();
    for (int di = 0; di < static_cast<int>(meas.size()); ++di) {
      const Eigen::Vector2d y = meas[di].z - t.position();
      const Eigen::Matrix2d S = P + meas[di].cov;
      const double d2 = y.dot(S.ldlt().solve(y));
      if (std::isfinite(d2) && d2 <= gate_chi2) pairs.emplace_back(d2, ti, di);
    }
  }
  std::sort(pairs.begin(), pairs.end());
  return pairs;
}

// The Kalman correction of track t with measurement m at `stamp` (hits, confirmation, heading).
void CorrectTrack(const MapMeasurement& m, double stamp, const TrackerOptions& o, Track* track) {
  Track& t = *track;
  Eigen::Matrix<double, 2, 4> H = Eigen::Matrix<double, 2, 4>::Zero();
  H(0, 0) = H(1, 1) = 1.0;
  const Eigen::Matrix2d S = H * t.covariance * H.transpose() + m.cov;
  const Eigen::Matrix<double, 4, 2> K = t.covariance * H.transpose() * S.inverse();
  t.state += K * (m.z - H * t.state);
  const Eigen::Matrix4d I_KH = Eigen::Matrix4d::Identity() - K * H;
  // Joseph form keeps the covariance symmetric positive definite.
  t.covariance = I_KH * t.covariance * I_KH.transpose() + K * m.cov * K.transpose();
  t.last_update = stamp;
  ++t.hits;
  if (t.hits >= o.birth_hits) t.confirmed = true;
  if (t.velocity().norm() >= o.heading_min_speed)
    t.heading = std::atan2(t.velocity().y(), t.velocity().x());
}

}  // namespace

Status TrackerOptions::Validate() const {
  auto bad = [](const std::string& m) { return MakeError(ErrorCode::kInvalidArgument, m); };
  auto pos = [](double v) { return std::isfinite(v) && v > 0; };
  if (!pos(accel_sigma)) return bad("accel_sigma must be > 0");
  if (!pos(gate_chi2)) return bad("gate_chi2 must be > 0");
  if (birth_hits < 1) return bad("birth_hits must be >= 1");
  if (!pos(birth_window)) return bad("birth_window must be > 0");
  if (!pos(tentative_timeout)) return bad("tentative_timeout must be > 0");
  if (!pos(confirmed_timeout)) return bad("confirmed_timeout must be > 0");
  if (!pos(initial_velocity_sigma)) return bad("initial_velocity_sigma must be > 0");
  if (!pos(min_measurement_sigma)) return bad("min_measurement_sigma must be > 0");
  if (!(std::isfinite(spawn_separation) && spawn_separation >= 0))
    return bad("spawn_separation must be >= 0");
  if (!pos(max_position_sigma)) return bad("max_position_sigma must be > 0");
  if (!(std::isfinite(heading_min_speed) && heading_min_speed >= 0))
    return bad("heading_min_speed must be >= 0");
  return OkStatus();
}

PeopleTracker::PeopleTracker(const TrackerOptions& options) : options_(options) {}

Result<PeopleTracker> PeopleTracker::Create(const TrackerOptions& options) {
  if (auto s = options.Validate(); !s) return std::unexpected(s.error());
  return PeopleTracker(options);
}

void PeopleTracker::PredictTrack(Track& t, double stamp) const {
  const double dt = stamp - t.stamp;
  if (!(dt > 0)) return;
  Eigen::Matrix4d F = Eigen::Matrix4d::Identity();
  F(0, 2) = F(1, 3) = dt;
  // Discrete white-noise acceleration model.
  const double q = options_.accel_sigma * options_.accel_sigma;
  const double dt2 = dt * dt, dt3 = dt2 * dt, dt4 = dt3 * dt;
  Eigen::Matrix4d Q = Eigen::Matrix4d::Zero();
  Q(0, 0) = Q(1, 1) = dt4 / 4 * q;
  Q(0, 2) = Q(2, 0) = Q(1, 3) = Q(3, 1) = dt3 / 2 * q;
  Q(2, 2) = Q(3, 3) = dt2 * q;
  t.state = F * t.state;
  t.covariance = F * t.covariance * F.transpose() + Q;
  t.stamp = stamp;
}

void PeopleTracker::Predict(double stamp) {
  if (!std::isfinite(stamp)) return;
  const double max_var = options_.max_position_sigma * options_.max_position_sigma;
  for (auto& t : tracks_) PredictTrack(t, stamp);
  std::erase_if(tracks_, [&](const Track& t) {
    const double timeout = t.confirmed ? options_.confirmed_timeout : options_.tentative_timeout;
    const bool unborn = !t.confirmed && stamp - t.first_seen > options_.birth_window;
    return unborn || stamp - t.last_update > timeout || t.covariance(0, 0) > max_var ||
           t.covariance(1, 1) > max_var || !t.state.allFinite();
  });
}

int PeopleTracker::Update(double stamp, const Pose2& robot_pose,
                          const std::vector<Detection>& detections) {
  if (!std::isfinite(stamp)) return 0;
  Predict(stamp);
  if (!(std::isfinite(robot_pose.x) && std::isfinite(robot_pose.y) &&
        std::isfinite(robot_pose.theta)))
    return 0;
  const double floor_var = options_.min_measurement_sigma * options_.min_measurement_sigma;
  const std::vector<MapMeasurement> meas = DetectionsInMap(robot_pose, detections, floor_var);

  // Greedy global nearest neighbour over the gated pairs.
  std::vector<bool> track_used(tracks_.size(), false), meas_used(meas.size(), false);
  int associated = 0;
  for (const auto& [d2, ti, di] : GatedPairs(tracks_, meas, options_.gate_chi2)) {
    if (track_used[ti] || meas_used[di]) continue;
    track_used[ti] = meas_used[di] = true;
    CorrectTrack(meas[di], stamp, options_, &tracks_[ti]);
    ++associated;
  }

  // Unassociated detections start tentative tracks, unless an existing track is right there.
  const double v0 = options_.initial_velocity_sigma * options_.initial_velocity_sigma;
  for (int di = 0; di < static_cast<int>(meas.size()); ++di) {
    if (meas_used[di]) continue;
    bool near = false;
    for (const auto& t : tracks_)
      near = near || (t.position() - meas[di].z).norm() < options_.spawn_separation;
    if (near) continue;
    Track t;
    t.id = next_id_++;
    t.state << meas[di].z.x(), meas[di].z.y(), 0.0, 0.0;
    t.covariance.setZero();
    t.covariance.topLeftCorner<2, 2>() = meas[di].cov;
    t.covariance(2, 2) = t.covariance(3, 3) = v0;
    t.last_update = t.stamp = t.first_seen = stamp;
    t.hits = 1;
    t.confirmed = options_.birth_hits <= 1;
    t.heading = std::atan2(meas[di].z.y() - robot_pose.y, meas[di].z.x() - robot_pose.x);
    tracks_.push_back(t);
  }
  return associated;
}

std::vector<Track> PeopleTracker::Tracks() const {
  std::vector<Track> out;
  for (const auto& t : tracks_)
    if (t.confirmed) out.push_back(t);
  std::sort(out.begin(), out.end(), [](const Track& a, const Track& b) { return a.id < b.id; });
  return out;
}

const Track* PeopleTracker::Find(int id) const {
  for (const auto& t : tracks_)
    if (t.id == id && t.confirmed) return &t;
  return nullptr;
}

}  // namespace semnav::people
