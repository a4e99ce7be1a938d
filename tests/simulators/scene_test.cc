#include "mocap/simulators/scene.h"

#include <cmath>

#include <gtest/gtest.h>

namespace mocap::simulators {
namespace {

SceneTrack TwoSampleTrack() {
  SceneTrack track;
  track.kind = "test";
  track.marker_names = {"a", "b"};
  track.marker_diameter_m = {0.01, 0.02};
  track.sample_rate_hz = 10.0;
  track.num_samples = 2;
  track.num_capsules = 1;
  track.marker_in_world_m = {{0, 0, 0}, {1, 1, 1}, {1, 0, 0}, {1, 1, 1}};
  track.capsules = {Capsule{{0, 0, 0}, {0, 0, 1}, 0.1}, Capsule{{2, 0, 0}, {2, 0, 1}, 0.3}};
  return track;
}

TEST(SceneTrackTest, SnapshotInterpolatesLinearlyAndClamps) {
  const SceneTrack track = TwoSampleTrack();
  ASSERT_TRUE(ValidateSceneTrack(track).ok());
  EXPECT_DOUBLE_EQ(track.duration_s(), 0.1);
  SceneSnapshot snapshot;
  track.SnapshotAt(0.025, snapshot);
  ASSERT_EQ(snapshot.marker_in_world_m.size(), 2u);
  EXPECT_NEAR(snapshot.marker_in_world_m[0].x(), 0.25, 1e-12);
  EXPECT_NEAR(snapshot.marker_in_world_m[1].x(), 1.0, 1e-12);
  ASSERT_EQ(snapshot.capsules.size(), 1u);
  EXPECT_NEAR(snapshot.capsules[0].a_in_world_m.x(), 0.5, 1e-12);
  EXPECT_NEAR(snapshot.capsules[0].radius_m, 0.15, 1e-12);
  track.SnapshotAt(-5.0, snapshot);
  EXPECT_NEAR(snapshot.marker_in_world_m[0].x(), 0.0, 1e-12);
  track.SnapshotAt(5.0, snapshot);
  EXPECT_NEAR(snapshot.marker_in_world_m[0].x(), 1.0, 1e-12);
}

TEST(SceneTrackTest, MissingSampleStaysMissingBetweenSamples) {
  SceneTrack track = TwoSampleTrack();
  track.marker_in_world_m[3] = Eigen::Vector3d::Constant(std::nan(""));
  SceneSnapshot snapshot;
  track.SnapshotAt(0.05, snapshot);
  EXPECT_FALSE(snapshot.marker_in_world_m[1].allFinite());
  EXPECT_TRUE(snapshot.marker_in_world_m[0].allFinite());
}

TEST(SceneTrackTest, ValidationNamesTheProblem) {
  SceneTrack track = TwoSampleTrack();
  track.marker_names[1] = "a";
  EXPECT_NE(ValidateSceneTrack(track).message().find("used twice"), std::string::npos);
  track = TwoSampleTrack();
  track.marker_diameter_m[0] = 0.0;
  EXPECT_NE(ValidateSceneTrack(track).message().find("diameter"), std::string::npos);
  track = TwoSampleTrack();
  track.marker_in_world_m.pop_back();
  EXPECT_NE(ValidateSceneTrack(track).message().find("samples"), std::string::npos);
  track = TwoSampleTrack();
  track.capsules.pop_back();
  EXPECT_FALSE(ValidateSceneTrack(track).ok());
  track = TwoSampleTrack();
  track.sample_rate_hz = 0.0;
  EXPECT_NE(ValidateSceneTrack(track).message().find("rate"), std::string::npos);
}

}  // namespace
}  // namespace mocap::simulators
