#include "mocap/reconstruct/rigid_body_tracker.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>

namespace mocap::reconstruct {
namespace {

constexpr double kRate = 120.0;

RigidBodySet ThreeBodies() {
  RigidBodySet set;
  set.bodies = {
      {"a", {{0, 0, 0}, {0.15, 0, 0.02}, {0.02, 0.11, 0.01}, {-0.07, 0.2, 0.04}}},
      {"b", {{0, 0, 0}, {0.25, 0, 0}, {0.05, 0.17, 0}, {0.1, 0.05, 0.06}, {-0.05, -0.08, 0.03}}},
      {"c", {{0, 0, 0}, {0.19, 0.03, 0.0}, {-0.04, 0.13, 0.02}, {0.08, -0.12, 0.05}}}};
  return set;
}

// Body `b`'s pose at `t`: circles at different heights, turning.
RigidTransform TruePose(int b, double t) {
  const double phase = 2.1 * b;
  const Eigen::Vector3d centre(0.8 * std::cos(0.7 * t + phase), 0.8 * std::sin(0.7 * t + phase),
                               1.0 + 0.3 * b + 0.1 * std::sin(1.3 * t));
  const Eigen::Quaterniond q = Eigen::AngleAxisd(0.9 * t + phase, Eigen::Vector3d::UnitZ()) *
                               Eigen::AngleAxisd(0.3 * std::sin(0.8 * t), Eigen::Vector3d::UnitX());
  return RigidTransform(q, centre);
}

struct Scenario {
  RigidBodySet set = ThreeBodies();
  std::mt19937 rng{7};
  double noise_m = 0.0002;
  // Per body and marker: hidden this frame.
  std::function<bool(int body, int marker, int frame)> hidden = [](int, int, int) { return false; };
  std::function<RigidTransform(int body, double t)> pose = TruePose;
  int extra_points = 0;  // unrelated markers (another performer)
  std::vector<std::vector<std::int64_t>> track_ids;
  std::int64_t next_track = 0;

  std::vector<TrackedPoint> Frame(int frame) {
    if (track_ids.empty()) {
      for (const auto& body : set.bodies) track_ids.emplace_back(body.markers_in_body_m.size(), -1);
    }
    std::normal_distribution<double> n(0.0, noise_m);
    std::vector<TrackedPoint> points;
    const double t = frame / kRate;
    for (int b = 0; b < static_cast<int>(set.bodies.size()); ++b) {
      const RigidTransform world_from_body = pose(b, t);
      for (int m = 0; m < static_cast<int>(set.bodies[b].markers_in_body_m.size()); ++m) {
        std::int64_t& id = track_ids[b][m];
        if (hidden(b, m, frame)) {
          id = -1;
          continue;
        }
        if (id < 0) id = next_track++;
        TrackedPoint p;
        p.track_id = id;
        p.position_in_world_m = world_from_body * set.bodies[b].markers_in_body_m[m] +
                                Eigen::Vector3d(n(rng), n(rng), n(rng));
        points.push_back(p);
      }
    }
    std::uniform_real_distribution<double> u(-1.5, 1.5);
    for (int e = 0; e < extra_points; ++e) {
      TrackedPoint p;
      p.track_id = 1000000 + e;
      p.position_in_world_m = Eigen::Vector3d(u(rng), u(rng), 1.0 + 0.5 * u(rng));
      points.push_back(p);
    }
    std::shuffle(points.begin(), points.end(), rng);
    return points;
  }
};

struct Errors {
  double position_sq = 0, angle_sq = 0;
  int n = 0, tracked = 0, frames = 0;
  double PositionRms() const { return std::sqrt(position_sq / std::max(1, n)); }
  double AngleRmsDeg() const { return std::sqrt(angle_sq / std::max(1, n)) * 180.0 / M_PI; }
};

Errors RunTake(Scenario& scenario, RigidBodyTracker& tracker, int frames, int body,
               std::vector<RigidBodyState>* states = nullptr, bool raw = false) {
  Errors errors;
  std::vector<RigidBodyPose> poses;
  for (int f = 0; f < frames; ++f) {
    const auto points = scenario.Frame(f);
    tracker.Process(points, {}, f / kRate, poses);
    ++errors.frames;
    if (states) states->push_back(poses[body].state);
    if (poses[body].state != RigidBodyState::kTracked) continue;
    ++errors.tracked;
    if (f < 60) continue;  // the filter settling
    const RigidTransform truth = scenario.pose(body, f / kRate);
    const RigidTransform& seen =
        raw ? poses[body].world_from_body_raw : poses[body].world_from_body;
    errors.position_sq += (seen.translation_m() - truth.translation_m()).squaredNorm();
    errors.angle_sq += std::pow(RotationDistanceRad(seen, truth), 2);
    ++errors.n;
  }
  return errors;
}

TEST(RigidBodyTracker, FindsEveryBodyInTheFirstFrameAmongOtherMarkers) {
  Scenario scenario;
  scenario.extra_points = 30;
  auto tracker = RigidBodyTracker::Create(scenario.set);
  ASSERT_TRUE(tracker.ok()) << tracker.status().ToString();
  std::vector<RigidBodyPose> poses;
  tracker->Process(scenario.Frame(0), {}, 0.0, poses);
  ASSERT_EQ(poses.size(), 3u);
  for (int b = 0; b < 3; ++b) {
    EXPECT_EQ(poses[b].state, RigidBodyState::kTracked) << b;
    EXPECT_EQ(poses[b].markers_used,
              static_cast<int>(scenario.set.bodies[b].markers_in_body_m.size()));
    EXPECT_LT((poses[b].world_from_body.translation_m() - TruePose(b, 0).translation_m()).norm(),
              0.001);
    EXPECT_LT(RotationDistanceRad(poses[b].world_from_body, TruePose(b, 0)), 0.01);
    EXPECT_LT(poses[b].residual_m, 0.001);
  }
  EXPECT_EQ(tracker->stats().identifications, 3);
}

TEST(RigidBodyTracker, FilteredPoseIsCloserToTheTruthThanEachFit) {
  Scenario a, b;
  auto filtered = RigidBodyTracker::Create(a.set);
  auto raw = RigidBodyTracker::Create(b.set);
  ASSERT_TRUE(filtered.ok() && raw.ok());
  const Errors f = RunTake(a, *filtered, 1200, 1);
  const Errors r = RunTake(b, *raw, 1200, 1, nullptr, true);
  EXPECT_EQ(f.tracked, 1200);
  std::printf("filtered %.4f mm %.4f deg, raw %.4f mm %.4f deg\n", f.PositionRms() * 1e3,
              f.AngleRmsDeg(), r.PositionRms() * 1e3, r.AngleRmsDeg());
  EXPECT_LT(f.PositionRms(), 0.0002) << f.PositionRms();  // 0.2 mm noise on 5 markers
  EXPECT_LT(f.AngleRmsDeg(), 0.1) << f.AngleRmsDeg();
  EXPECT_LT(f.PositionRms(), r.PositionRms());
  EXPECT_LT(f.AngleRmsDeg(), r.AngleRmsDeg());
}

TEST(RigidBodyTracker, TwoMarkersArePredictionTurnedOntoThemThenFewerArePrediction) {
  Scenario scenario;
  // Body 0: frames 200-219 only markers 0 and 1; 220-225 none; back at 226.
  scenario.hidden = [](int b, int m, int f) {
    if (b != 0) return false;
    if (f >= 200 && f < 220) return m >= 2;
    return f >= 220 && f < 226;
  };
  auto tracker = RigidBodyTracker::Create(scenario.set);
  ASSERT_TRUE(tracker.ok());
  std::vector<RigidBodyPose> poses;
  for (int f = 0; f < 300; ++f) {
    tracker->Process(scenario.Frame(f), {}, f / kRate, poses);
    const RigidTransform truth = TruePose(0, f / kRate);
    const double error = (poses[0].world_from_body.translation_m() - truth.translation_m()).norm();
    if (f >= 200 && f < 220) {
      EXPECT_EQ(poses[0].state, RigidBodyState::kTwoMarkers) << f;
      EXPECT_EQ(poses[0].markers_used, 2);
      EXPECT_LT(error, 0.003) << f;
    } else if (f >= 220 && f < 226) {
      EXPECT_EQ(poses[0].state, RigidBodyState::kPredicted) << f;
      EXPECT_LT(error, 0.01) << f;
    } else {
      EXPECT_EQ(poses[0].state, RigidBodyState::kTracked) << f;
    }
  }
  EXPECT_EQ(tracker->stats().losses, 0);
}

TEST(RigidBodyTracker, LostAfterTheLimitAndFoundAgainUnderItsOwnName) {
  Scenario scenario;
  scenario.hidden = [](int b, int, int f) { return b == 2 && f >= 100 && f < 160; };
  auto tracker = RigidBodyTracker::Create(scenario.set);
  ASSERT_TRUE(tracker.ok());
  std::vector<RigidBodyState> states;
  RunTake(scenario, *tracker, 240, 2, &states);
  EXPECT_EQ(states[105], RigidBodyState::kPredicted);
  EXPECT_EQ(states[150], RigidBodyState::kLost);
  EXPECT_EQ(states[160], RigidBodyState::kTracked);
  EXPECT_EQ(tracker->stats().losses, 1);
  EXPECT_EQ(tracker->stats().identifications, 4);
}

// Two bodies flying through each other's place a frame apart, their marker
// tracks swapped by the marker tracker on the way: each keeps its identity.
TEST(RigidBodyTracker, IdentityHeldWhenBodiesPassClose) {
  Scenario scenario;
  scenario.pose = [](int b, double t) {
    const double x = (b == 0 ? -1.0 : 1.0) * (1.0 - 0.8 * t);  // meet at t = 1.25 s
    return RigidTransform(
        Eigen::Quaterniond(Eigen::AngleAxisd(0.5 * t + b, Eigen::Vector3d::UnitZ())),
        Eigen::Vector3d(x, 0.0, 1.0 + (b == 0 ? 0.0 : 0.09)));
  };
  scenario.set.bodies.resize(2);
  auto tracker = RigidBodyTracker::Create(scenario.set);
  ASSERT_TRUE(tracker.ok());
  std::vector<RigidBodyPose> poses;
  for (int f = 0; f < 300; ++f) {
    auto points = scenario.Frame(f);
    if (f == 150) {  // the marker tracker mixes up track ids in the crossing
      for (auto& p : points) p.track_id = (p.track_id * 7) % 9;
    }
    tracker->Process(points, {}, f / kRate, poses);
    for (int b = 0; b < 2; ++b) {
      if (poses[b].state == RigidBodyState::kLost) continue;
      const double error =
          (poses[b].world_from_body.translation_m() - scenario.pose(b, f / kRate).translation_m())
              .norm();
      EXPECT_LT(error, 0.005) << "body " << b << " frame " << f;
    }
  }
}

TEST(RigidBodyTracker, ExcludedPointsAreNotTaken) {
  Scenario scenario;
  auto tracker = RigidBodyTracker::Create(scenario.set);
  ASSERT_TRUE(tracker.ok());
  const auto points = scenario.Frame(0);
  std::vector<RigidBodyPose> poses;
  tracker->Process(points, std::vector<bool>(points.size(), true), 0.0, poses);
  for (const auto& pose : poses) EXPECT_EQ(pose.state, RigidBodyState::kLost);
  tracker->Process(points, {}, 0.0, poses);
  for (const auto& pose : poses) EXPECT_EQ(pose.state, RigidBodyState::kTracked);
}

TEST(RigidBodyTracker, AWrongMarkerIsLeftOutOfTheFit) {
  Scenario scenario;
  auto tracker = RigidBodyTracker::Create(scenario.set);
  ASSERT_TRUE(tracker.ok());
  std::vector<RigidBodyPose> poses;
  for (int f = 0; f < 100; ++f) tracker->Process(scenario.Frame(f), {}, f / kRate, poses);
  auto points = scenario.Frame(100);
  // Move one of body 1's markers 8 mm: inside the gate, out of the fit.
  const Eigen::Vector3d where =
      TruePose(1, 100 / kRate) * scenario.set.bodies[1].markers_in_body_m[2];
  for (auto& p : points) {
    if ((p.position_in_world_m - where).norm() < 0.002) p.position_in_world_m.x() += 0.008;
  }
  tracker->Process(points, {}, 100 / kRate, poses);
  EXPECT_EQ(poses[1].state, RigidBodyState::kTracked);
  EXPECT_EQ(poses[1].markers_used, 4);
  EXPECT_EQ(poses[1].point_of_marker[2], -1);
  EXPECT_LT(poses[1].residual_m, 0.001);
}

TEST(RigidBodyTracker, RefusesBadOptionsAndBodies) {
  RigidBodyTrackerOptions options;
  options.prediction_gate_m = -1;
  EXPECT_FALSE(RigidBodyTracker::Create(ThreeBodies(), options).ok());
  RigidBodySet bad = ThreeBodies();
  bad.bodies[1].name = "a";
  EXPECT_FALSE(RigidBodyTracker::Create(bad).ok());
}

}  // namespace
}  // namespace mocap::reconstruct

namespace mocap::reconstruct {
namespace {

// A body flying at 3 m/s turns back in 0.1 s (60 m/s^2) and spins up: the
// filter, tuned for smooth flight, follows at once instead of lagging.
TEST(RigidBodyTracker, FollowsAManoeuvreWithoutLag) {
  Scenario scenario;
  scenario.set.bodies.resize(1);
  scenario.pose = [](int, double t) {
    // x: +3 m/s until 1 s, then -3 m/s after a 0.1 s reversal.
    const double x = t < 1.0   ? 3.0 * t
                     : t < 1.1 ? 3.0 - 15.0 * 0.0 + 3.0 * (t - 1.0) - 30.0 * (t - 1.0) * (t - 1.0)
                               : 3.3 - 30.0 * 0.01 - 3.0 * (t - 1.1);
    const double yaw = t < 1.0 ? 0.0 : 6.0 * (t - 1.0) * (t - 1.0);
    return RigidTransform(Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ())),
                          Eigen::Vector3d(x - 1.5, 0.0, 1.0));
  };
  auto tracker = RigidBodyTracker::Create(scenario.set);
  ASSERT_TRUE(tracker.ok());
  std::vector<RigidBodyPose> poses;
  double worst_m = 0.0, worst_rad = 0.0;
  for (int f = 0; f < 240; ++f) {
    tracker->Process(scenario.Frame(f), {}, f / kRate, poses);
    ASSERT_EQ(poses[0].state, RigidBodyState::kTracked) << f;
    const RigidTransform truth = scenario.pose(0, f / kRate);
    if (f < 10) continue;
    worst_m = std::max(worst_m,
                       (poses[0].world_from_body.translation_m() - truth.translation_m()).norm());
    worst_rad = std::max(worst_rad, RotationDistanceRad(poses[0].world_from_body, truth));
  }
  EXPECT_LT(worst_m, 0.004);
  EXPECT_LT(worst_rad, 0.02);
}

}  // namespace
}  // namespace mocap::reconstruct
