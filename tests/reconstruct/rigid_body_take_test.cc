#include "mocap/reconstruct/rigid_body_take.h"

#include <gtest/gtest.h>

#include <cstdio>

#include "mocap/reconstruct/reconstruction.h"
#include "mocap/testing/props_scene.h"

namespace mocap::reconstruct {
namespace {

using Tracked = testing::PropsTracking;

Tracked TrackScene(const testing::PropsScene& scene, const RigidBodyTakeOptions& options = {}) {
  auto tracked = testing::TrackPropsScene(scene, options);
  EXPECT_TRUE(tracked.ok()) << tracked.status().ToString();
  return std::move(*tracked);
}

const testing::PropsScene& Scene(std::uint32_t seed) {
  static std::map<std::uint32_t, testing::PropsScene> cache;
  auto it = cache.find(seed);
  if (it == cache.end()) {
    testing::PropsSceneOptions options;
    options.film.seconds = 12.0;
    options.film.seed = seed;
    options.flight_seed = seed;
    auto scene = testing::MakePropsScene(options);
    EXPECT_TRUE(scene.ok()) << scene.status().ToString();
    it = cache.emplace(seed, std::move(*scene)).first;
  }
  return it->second;
}

// The aims, on two flights (the sweep in docs/rigid-bodies.md runs
// more), for the real-time poses and the take's smoothed ones: position
// RMS < 0.3 mm, orientation RMS < 0.1 deg, no identity swap, 99.5% of the
// frames with 3+ markers seen tracked.
TEST(RigidBodyTake, DronesTrackedToTheAimsOnTheSimulator) {
  for (std::uint32_t seed : {1u, 2u}) {
    const Tracked t = TrackScene(Scene(seed));
    std::printf("seed %u live: %s\nseed %u offline: %s\n", seed, t.live.Report().c_str(), seed,
                t.smoothed.Report().c_str());
    EXPECT_LT(t.live.position_rms_m, 0.0003) << seed;
    EXPECT_LT(t.live.orientation_rms_deg, 0.1) << seed;
    EXPECT_EQ(t.live.identity_swaps, 0) << seed;
    EXPECT_LT(t.smoothed.position_rms_m, 0.0003) << seed;
    EXPECT_LT(t.smoothed.orientation_rms_deg, 0.1) << seed;
    EXPECT_EQ(t.smoothed.identity_swaps, 0) << seed;
    EXPECT_EQ(t.smoothed.wrong_poses, 0) << seed;
    EXPECT_GE(t.smoothed.TrackedShare(), 0.995) << seed;
    EXPECT_GT(t.smoothed.frames_seen, 3 * 1400) << seed;  // most of 3 x 1440 frames
    for (const auto& body : t.bodies) EXPECT_GT(body.frames_seen_tracked, 1000) << seed;
  }
}

TEST(RigidBodyTake, PosesCsvHasARowPerBodyAndFrame) {
  const testing::PropsScene& scene = Scene(1);
  const Tracked t = TrackScene(scene);
  const std::string csv = FormatRigidBodyPosesCsv(t.take);
  std::size_t rows = 0;
  for (char c : csv) rows += c == '\n';
  EXPECT_EQ(rows, 1 + static_cast<std::size_t>(t.take.num_frames) * 3);
  EXPECT_EQ(csv.rfind("frame,time_s,body,state,x_m", 0), 0u);
  EXPECT_NE(csv.find(",drone2,tracked,"), std::string::npos);
  // The markers are the measured points: each within a few mm of the truth.
  const int m = t.take.markers.FindMarker("drone2-0");
  ASSERT_GE(m, 0);
  int present = 0;
  for (int f = 0; f < t.take.num_frames; ++f) {
    if (!t.take.markers.Present(f, m)) continue;
    ++present;
    const Eigen::Vector3d truth =
        scene.truth.PoseAt(scene.times_s[static_cast<std::size_t>(f)], 1) *
        scene.bodies.bodies[1].markers_in_body_m[0];
    EXPECT_LT((t.take.markers.At(f, m) - truth).norm(), 0.003) << f;
  }
  EXPECT_GT(present, t.take.num_frames / 2);
}

TEST(RigidBodyTake, TwinsAreFlaggedByTheGeometryCheck) {
  simulators::RigidPropsOptions options;
  options.twins = true;
  options.duration_s = 1.0;
  auto made = simulators::MakeRigidPropsScene(options);
  ASSERT_TRUE(made.ok());
  const RigidBodySet bodies = testing::BodiesOfProps(made->truth.props);
  const auto problems = CheckRigidBodyGeometry(bodies, 0.004);
  ASSERT_EQ(problems.size(), 1u);
  EXPECT_NE(problems[0].message.find("'twin1' and 'twin2'"), std::string::npos)
      << problems[0].message;
  RigidBodySet drones = bodies;
  drones.bodies.resize(3);
  EXPECT_TRUE(CheckRigidBodyGeometry(drones).empty());
}

TEST(RigidBodyTake, AppendMarkersKeepsBothAndRefusesClashes) {
  MarkerTrajectories a = MakeEmptyTrajectories({"a"}, 100.0, 3);
  MarkerTrajectories b = MakeEmptyTrajectories({"b", "c"}, 100.0, 3);
  a.At(1, 0) = {1, 2, 3};
  b.At(2, 1) = {4, 5, 6};
  auto merged = AppendMarkers(a, b);
  ASSERT_TRUE(merged.ok());
  EXPECT_EQ(merged->num_markers(), 3);
  EXPECT_EQ(merged->At(1, 0), Eigen::Vector3d(1, 2, 3));
  EXPECT_EQ(merged->At(2, 2), Eigen::Vector3d(4, 5, 6));
  EXPECT_FALSE(merged->Present(0, 1));
  EXPECT_FALSE(AppendMarkers(a, a).ok());
  EXPECT_FALSE(AppendMarkers(a, MakeEmptyTrajectories({"x"}, 100.0, 4)).ok());
}

}  // namespace
}  // namespace mocap::reconstruct

namespace mocap::reconstruct {
namespace {

// The drones fly around the performer doing the routine: the performer is
// still labelled, the drones tracked, and no performer marker is taken for
// a drone's.
TEST(RigidBodyTake, AlongsideThePerformerInTheSameTake) {
  testing::PropsSceneOptions options;
  options.film.seconds = 6.0;
  options.with_performer = true;
  auto scene = testing::MakePropsScene(options);
  ASSERT_TRUE(scene.ok()) << scene.status().ToString();
  ASSERT_TRUE(scene->marker_set);
  const Tracked t = TrackScene(*scene);
  std::printf("with the performer, live: %s\n", t.live.Report().c_str());
  EXPECT_LT(t.live.position_rms_m, 0.0004);
  EXPECT_LT(t.smoothed.position_rms_m, 0.0003);
  EXPECT_LT(t.smoothed.orientation_rms_deg, 0.1);
  EXPECT_EQ(t.live.identity_swaps + t.smoothed.identity_swaps, 0);
  EXPECT_EQ(t.live.wrong_poses, 0);
  EXPECT_GE(t.live.TrackedShare(), 0.99);
  // Every marker a drone took is its own (within 5 mm of where the truth
  // puts it), none of the performer's.
  int col = 0;
  for (std::size_t b = 0; b < scene->bodies.bodies.size(); ++b) {
    for (std::size_t k = 0; k < scene->bodies.bodies[b].markers_in_body_m.size(); ++k, ++col) {
      for (int f = 0; f < t.take.num_frames; ++f) {
        if (!t.take.markers.Present(f, col)) continue;
        const Eigen::Vector3d truth =
            scene->truth.PoseAt(scene->times_s[static_cast<std::size_t>(f)], static_cast<int>(b)) *
            scene->bodies.bodies[b].markers_in_body_m[k];
        ASSERT_LT((t.take.markers.At(f, col) - truth).norm(), 0.005) << b << " " << k << " " << f;
      }
    }
  }
  // And the performer is labelled as without the drones.
  auto performer =
      ReconstructTake(scene->rig, *scene->marker_set, scene->frames, scene->times_s, 120.0);
  ASSERT_TRUE(performer.ok()) << performer.status().ToString();
  const auto& s = performer->summary;
  std::printf("performer: %lld of %lld points labelled\n",
              static_cast<long long>(s.labelled_points), static_cast<long long>(s.points));
  // The points that are not the drones' are the performer's: 99% of them
  // labelled, and no drone marker labelled as the performer's.
  std::int64_t drone_points = 0;
  for (int f = 0; f < t.take.num_frames; ++f) {
    for (int m = 0; m < t.take.markers.num_markers(); ++m)
      drone_points += t.take.markers.Present(f, m);
  }
  const double performer_points = static_cast<double>(s.points - drone_points);
  EXPECT_GT(static_cast<double>(s.labelled_points), 0.99 * performer_points);
  EXPECT_LE(static_cast<double>(s.labelled_points), performer_points + 0.001 * drone_points);
}

}  // namespace
}  // namespace mocap::reconstruct

namespace mocap::reconstruct {
namespace {

TEST(RigidBodyTake, RefusesBadTakesWithoutCrashing) {
  const testing::PropsScene& scene = Scene(1);
  std::vector<calib::BlobFrame> frames(scene.frames.begin(), scene.frames.begin() + 3);
  std::vector<double> times(scene.times_s.begin(), scene.times_s.begin() + 3);
  std::swap(frames[1], frames[2]);
  EXPECT_FALSE(TrackRigidBodiesInTake(scene.rig, scene.bodies, frames, times, 120.0).ok());
  std::swap(frames[1], frames[2]);
  frames[2].frame = 3'000'000'000;  // a range no memory holds
  auto far = TrackRigidBodiesInTake(scene.rig, scene.bodies, frames, times, 120.0);
  ASSERT_FALSE(far.ok());
  EXPECT_NE(far.status().message().find("too long"), std::string::npos) << far.status().ToString();
  EXPECT_FALSE(TrackRigidBodiesInTake(scene.rig, scene.bodies, {}, {}, 120.0).ok());
}

}  // namespace
}  // namespace mocap::reconstruct
