#include "semnav/core/people/tracker.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

namespace semnav::people {
namespace {

// A detection of a map-frame point seen from `robot` (converted to the base frame).
Detection Seen(const Pose2& robot, const Eigen::Vector2d& map_point, double stamp,
               Detection::Source src = Detection::Source::kLegs, double sigma = 0.05) {
  Detection d;
  d.stamp = stamp;
  d.source = src;
  d.position = TransformPoint(Inverse(robot), map_point);
  d.covariance = Eigen::Matrix2d::Identity() * sigma * sigma;
  return d;
}

TEST(TrackerOptions, Validate) {
  EXPECT_TRUE(TrackerOptions{}.Validate());
  TrackerOptions o;
  o.birth_hits = 0;
  EXPECT_FALSE(o.Validate());
  o = {};
  o.gate_chi2 = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(o.Validate());
  EXPECT_FALSE(PeopleTracker::Create(o));
}

TEST(PeopleTracker, ConstantVelocityTargetConvergesAndIsConfirmed) {
  PeopleTracker tracker;
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, 0.05);
  const Pose2 robot{0, 0, 0};
  const Eigen::Vector2d v(0.8, -0.3);
  for (int k = 0; k <= 200; ++k) {  // 40 Hz for 5 s
    const double t = k * 0.025;
    const Eigen::Vector2d p = Eigen::Vector2d(2, 1) + v * t;
    Detection d = Seen(robot, p + Eigen::Vector2d(noise(rng), noise(rng)), t);
    tracker.Update(t, robot, {d});
    if (k == 1) {
      EXPECT_TRUE(tracker.Tracks().empty()) << "confirmed after 2 detections";
    }
  }
  const auto tracks = tracker.Tracks();
  ASSERT_EQ(tracks.size(), 1u);
  EXPECT_NEAR(tracks[0].velocity().x(), 0.8, 0.1);
  EXPECT_NEAR(tracks[0].velocity().y(), -0.3, 0.1);
  EXPECT_NEAR(tracks[0].position().x(), 2 + 0.8 * 5.0, 0.08);
  EXPECT_NEAR(tracks[0].heading, std::atan2(-0.3, 0.8), 0.15);
  EXPECT_EQ(tracks[0].hits, 201);
}

TEST(PeopleTracker, MovingRobotDetectionsAreTransformedToTheMapFrame) {
  // A standing person at (5, 3) seen from a robot that drives and turns: the track stays put.
  PeopleTracker tracker;
  const Eigen::Vector2d person(5, 3);
  for (int k = 0; k <= 120; ++k) {
    const double t = k * 0.025;
    const Pose2 robot{0.5 * t, 0.2 * t, 0.6 * t};  // moving and rotating
    Detection d = Seen(robot, person, t);
    // Anisotropic base-frame covariance (long along base x): must be rotated into the map.
    d.covariance << 0.04, 0, 0, 0.0025;
    tracker.Update(t, robot, {d});
  }
  const auto tracks = tracker.Tracks();
  ASSERT_EQ(tracks.size(), 1u);
  EXPECT_NEAR(tracks[0].position().x(), 5.0, 0.02);
  EXPECT_NEAR(tracks[0].position().y(), 3.0, 0.02);
  EXPECT_LT(tracks[0].velocity().norm(), 0.05);

  // Covariance rotation: one detection, robot yawed by 90 deg, long axis along base x = map y.
  PeopleTracker single(TrackerOptions{.birth_hits = 1});
  Detection d = Seen({0, 0, M_PI / 2}, person, 0.0);
  d.covariance << 0.04, 0, 0, 0.0025;
  single.Update(0.0, {0, 0, M_PI / 2}, {d});
  ASSERT_EQ(single.Tracks().size(), 1u);
  const Eigen::Matrix4d P = single.Tracks()[0].covariance;
  EXPECT_GT(P(1, 1), 5 * P(0, 0));
}

TEST(PeopleTracker, CrossingPeopleKeepTheirIds) {
  PeopleTracker tracker;
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 0.03);
  const Pose2 robot{0, 0, 0};
  // A walks +x along y = 0.3, B walks -x along y = -0.3: they pass 0.6 m apart at x = 4, t = 4 s.
  auto a = [](double t) { return Eigen::Vector2d(1.0 + 0.75 * t, 0.3); };
  auto b = [](double t) { return Eigen::Vector2d(7.0 - 0.75 * t, -0.3); };
  int id_a = -1, id_b = -1;
  for (int k = 0; k <= 320; ++k) {
    const double t = k * 0.025;
    std::vector<Detection> ds = {
        Seen(robot, a(t) + Eigen::Vector2d(noise(rng), noise(rng)), t),
        Seen(robot, b(t) + Eigen::Vector2d(noise(rng), noise(rng)), t)};
    if (k % 2) std::swap(ds[0], ds[1]);  // order must not matter
    tracker.Update(t, robot, ds);
    if (k == 40) {
      const auto tr = tracker.Tracks();
      ASSERT_EQ(tr.size(), 2u);
      for (const auto& x : tr) ((x.position() - a(t)).norm() < 0.2 ? id_a : id_b) = x.id;
      ASSERT_NE(id_a, -1);
      ASSERT_NE(id_b, -1);
    }
  }
  const double t = 8.0;
  const Track* ta = tracker.Find(id_a);
  const Track* tb = tracker.Find(id_b);
  ASSERT_NE(ta, nullptr);
  ASSERT_NE(tb, nullptr);
  EXPECT_LT((ta->position() - a(t)).norm(), 0.15);
  EXPECT_LT((tb->position() - b(t)).norm(), 0.15);
  EXPECT_EQ(tracker.Tracks().size(), 2u);
}

TEST(PeopleTracker, SurvivesOneSecondOcclusionButNotThree) {
  for (double gap : {1.0, 3.0}) {
    PeopleTracker tracker;
    const Pose2 robot{0, 0, 0};
    const Eigen::Vector2d v(0.9, 0.0);
    int id = -1;
    double t = 0;
    for (int k = 0; k <= 80; ++k) {
      t = k * 0.025;
      tracker.Update(t, robot, {Seen(robot, Eigen::Vector2d(1, 0.5) + v * t, t)});
    }
    ASSERT_EQ(tracker.Tracks().size(), 1u);
    id = tracker.Tracks()[0].id;
    // Occluded: the scans keep coming, without this person.
    const double t_occ = t;
    for (; t < t_occ + gap; t += 0.025) tracker.Update(t, robot, {});
    tracker.Update(t, robot, {Seen(robot, Eigen::Vector2d(1, 0.5) + v * t, t)});
    if (gap < 2.0) {
      const Track* tr = tracker.Find(id);
      ASSERT_NE(tr, nullptr) << "a 1 s occlusion must be survived";
      EXPECT_EQ(tracker.Tracks().size(), 1u);
      EXPECT_EQ(tr->last_update, t);
      EXPECT_LT((tr->position() - (Eigen::Vector2d(1, 0.5) + v * t)).norm(), 0.2);
    } else {
      EXPECT_EQ(tracker.Find(id), nullptr) << "a 3 s occlusion must kill the track";
      EXPECT_TRUE(tracker.Tracks().empty()) << "the re-detection is tentative at first";
      for (int k = 0; k < 10; ++k) {
        t += 0.025;
        tracker.Update(t, robot, {Seen(robot, Eigen::Vector2d(1, 0.5) + v * t, t)});
      }
      ASSERT_EQ(tracker.Tracks().size(), 1u);
      EXPECT_NE(tracker.Tracks()[0].id, id) << "a new track, a new id";
    }
  }
}

TEST(PeopleTracker, ClutterDoesNotCreateConfirmedTracks) {
  PeopleTracker tracker;
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-6.0, 6.0);
  const Pose2 robot{0, 0, 0};
  for (int k = 0; k < 400; ++k) {
    const double t = k * 0.025;
    std::vector<Detection> ds;
    for (int i = 0; i < 1; ++i) ds.push_back(Seen(robot, Eigen::Vector2d(u(rng), u(rng)), t));
    tracker.Update(t, robot, ds);
    ASSERT_TRUE(tracker.Tracks().empty()) << "at t=" << t;
  }
  EXPECT_FALSE(tracker.AllTracks().empty());  // tentative ones exist
}

TEST(PeopleTracker, LegsAndTorsoFeedTheSameTrack) {
  PeopleTracker tracker;
  const Pose2 robot{1, 1, 0.3};
  const Eigen::Vector2d person(3, 2);
  for (int k = 0; k < 40; ++k) {
    const double t = k * 0.025;
    tracker.Update(t, robot, {Seen(robot, person + Eigen::Vector2d(0.03, 0), t)});
    if (k % 4 == 0)
      tracker.Update(t + 0.001, robot,
                     {Seen(robot, person - Eigen::Vector2d(0.03, 0), t + 0.001,
                           Detection::Source::kTorso, 0.08)});
  }
  EXPECT_EQ(tracker.Tracks().size(), 1u);
  EXPECT_EQ(tracker.AllTracks().size(), 1u);
  EXPECT_EQ(tracker.Tracks()[0].hits, 50);
}

TEST(PeopleTracker, NonFiniteInputsAreIgnored) {
  PeopleTracker tracker(TrackerOptions{.birth_hits = 1});
  const double nan = std::numeric_limits<double>::quiet_NaN();
  Detection bad;
  bad.position = {nan, 1.0};
  Detection bad_cov;
  bad_cov.position = {1.0, 1.0};
  bad_cov.covariance(0, 0) = nan;
  EXPECT_EQ(tracker.Update(0.0, {0, 0, 0}, {bad, bad_cov}), 0);
  EXPECT_TRUE(tracker.AllTracks().empty());
  Detection good;
  good.position = {1.0, 1.0};
  tracker.Update(0.1, {nan, 0, 0}, {good});
  EXPECT_TRUE(tracker.AllTracks().empty());
  tracker.Update(nan, {0, 0, 0}, {good});
  EXPECT_TRUE(tracker.AllTracks().empty());
  tracker.Update(0.2, {0, 0, 0}, {good});
  EXPECT_EQ(tracker.Tracks().size(), 1u);
  tracker.Predict(nan);
  EXPECT_EQ(tracker.Tracks().size(), 1u);
}

}  // namespace
}  // namespace semnav::people
