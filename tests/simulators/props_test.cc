#include "mocap/simulators/props.h"

#include <gtest/gtest.h>

#include <limits>
#include <set>

#include "mocap/testing/validation.h"

namespace mocap::simulators {
namespace {

TEST(WandTest, MarkersStayCollinearWithTheirSpacing) {
  WandOptions options;
  options.duration_s = 5.0;
  auto track = MakeWandTrack(options);
  ASSERT_TRUE(track.ok()) << track.status();
  ASSERT_EQ(track->num_markers(), 3);
  EXPECT_EQ(track->marker_names[0], "wand-0");
  for (int s = 0; s < track->num_samples; s += 7) {
    const Eigen::Vector3d a = track->MarkerAt(s, 0);
    const Eigen::Vector3d b = track->MarkerAt(s, 1);
    const Eigen::Vector3d c = track->MarkerAt(s, 2);
    EXPECT_NEAR((b - a).norm(), 0.20, 1e-9);
    EXPECT_NEAR((c - b).norm(), 0.30, 1e-9);
    EXPECT_NEAR((b - a).normalized().cross((c - a).normalized()).norm(), 0.0, 1e-9);
  }
}

TEST(WandTest, SweepsTheWholeVolumeAtTheRequestedSpeed) {
  WandOptions options;
  options.duration_s = 60.0;
  options.speed_m_per_s = 1.2;
  auto track = MakeWandTrack(options);
  ASSERT_TRUE(track.ok()) << track.status();
  std::set<int> cells;
  double path_m = 0.0;
  Eigen::Vector3d previous = Eigen::Vector3d::Zero();
  for (int s = 0; s < track->num_samples; ++s) {
    const Eigen::Vector3d centre = 0.5 * (track->MarkerAt(s, 0) + track->MarkerAt(s, 2));
    if (s > 0) path_m += (centre - previous).norm();
    previous = centre;
    const Eigen::Vector3d low(-1.7, -1.7, 0.25);
    const Eigen::Vector3d cell = (centre - low).cwiseQuotient(options.sweep_size_m / 3.0);
    // The spline may overshoot its waypoints a little, never far.
    ASSERT_GT(cell.minCoeff(), -0.3) << "sample " << s;
    ASSERT_LT(cell.maxCoeff(), 3.3) << "sample " << s;
    const int ix = std::clamp(static_cast<int>(cell.x()), 0, 2);
    const int iy = std::clamp(static_cast<int>(cell.y()), 0, 2);
    const int iz = std::clamp(static_cast<int>(cell.z()), 0, 2);
    cells.insert(ix + 3 * iy + 9 * iz);
  }
  EXPECT_EQ(cells.size(), 27u);
  // Spline length exceeds the chords a little; the mean speed is close.
  EXPECT_NEAR(path_m / options.duration_s, options.speed_m_per_s, 0.25 * options.speed_m_per_s);
}

TEST(WandTest, DeterministicBySeed) {
  WandOptions options;
  options.duration_s = 2.0;
  auto a = MakeWandTrack(options);
  auto b = MakeWandTrack(options);
  options.seed = 2;
  auto c = MakeWandTrack(options);
  ASSERT_TRUE(a.ok() && b.ok() && c.ok());
  EXPECT_EQ(a->marker_in_world_m, b->marker_in_world_m);
  EXPECT_NE(a->marker_in_world_m, c->marker_in_world_m);
}

TEST(WandTest, RejectsBadOptions) {
  WandOptions options;
  options.marker_positions_m = {0.0};
  EXPECT_NE(MakeWandTrack(options).status().message().find("marker_positions_m"),
            std::string::npos);
  options = WandOptions{};
  options.marker_positions_m = {0.0, 0.3, 0.2};
  EXPECT_FALSE(MakeWandTrack(options).ok());
  options = WandOptions{};
  options.speed_m_per_s = 0.0;
  EXPECT_NE(MakeWandTrack(options).status().message().find("speed"), std::string::npos);
}

TEST(LFrameTest, LiesOnTheFloorWherePlaced) {
  LFrameOptions options;
  options.world_from_lframe = RigidTransform(
      Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ())), {0.5, -0.2, 0.0});
  auto track = MakeLFrameTrack(options);
  ASSERT_TRUE(track.ok()) << track.status();
  ASSERT_EQ(track->num_markers(), 4);
  EXPECT_NEAR(track->duration_s(), options.duration_s, 1e-12);
  for (int m = 0; m < 4; ++m) {
    EXPECT_NEAR(track->MarkerAt(0, m).z(), 0.01 + 0.007, 1e-12);
    EXPECT_EQ(track->MarkerAt(0, m), track->MarkerAt(1, m));
  }
  EXPECT_NEAR((track->MarkerAt(0, 0).head<2>() - Eigen::Vector2d(0.5, -0.2)).norm(), 0.0, 1e-12);
  const Eigen::Vector3d long_arm = track->MarkerAt(0, 2) - track->MarkerAt(0, 0);
  EXPECT_NEAR(std::atan2(long_arm.y(), long_arm.x()), 0.3, 1e-12);
  EXPECT_NEAR(long_arm.norm(), 0.5, 1e-12);
}

TEST(LFrameTest, RejectsOverlappingOrTooFewMarkers) {
  LFrameOptions options;
  options.markers_in_lframe_m = {{0, 0, 0}, {0.2, 0, 0}};
  EXPECT_FALSE(MakeLFrameTrack(options).ok());
  options.markers_in_lframe_m = {{0, 0, 0}, {0.2, 0, 0}, {0.205, 0, 0}};
  EXPECT_NE(MakeLFrameTrack(options).status().message().find("overlap"), std::string::npos);
}

TEST(WandTest, ValidateWandOptionsNamesTheInvalidField) {
  using Spoil = testing::SpoiledField<WandOptions>;
  testing::ExpectErrorsNameFields(
      WandOptions{}, ValidateWandOptions,
      {
          Spoil{"marker_positions_m needs", [](WandOptions& o) { o.marker_positions_m = {0.0}; }},
          Spoil{"marker_positions_m[1]",
                [](WandOptions& o) {
                  o.marker_positions_m[1] = std::numeric_limits<double>::quiet_NaN();
                }},
          Spoil{"marker_positions_m must increase",
                [](WandOptions& o) { o.marker_positions_m[2] = 0.2; }},
          Spoil{"marker_diameter_m", [](WandOptions& o) { o.marker_diameter_m = 0.0; }},
          Spoil{"duration_s", [](WandOptions& o) { o.duration_s = -1.0; }},
          Spoil{"sweep_size_m", [](WandOptions& o) { o.sweep_size_m.y() = 0.0; }},
          Spoil{"sweep_floor_m", [](WandOptions& o) { o.sweep_floor_m = -0.1; }},
          Spoil{"speed_m_per_s", [](WandOptions& o) { o.speed_m_per_s = 11.0; }},
          Spoil{"sample_rate_hz", [](WandOptions& o) { o.sample_rate_hz = 0.5; }},
      });
}

TEST(LFrameTest, ValidateLFrameOptionsNamesTheInvalidField) {
  using Spoil = testing::SpoiledField<LFrameOptions>;
  testing::ExpectErrorsNameFields(
      LFrameOptions{}, ValidateLFrameOptions,
      {
          Spoil{"markers_in_lframe_m needs",
                [](LFrameOptions& o) { o.markers_in_lframe_m.resize(2); }},
          Spoil{"markers_in_lframe_m[3]",
                [](LFrameOptions& o) {
                  o.markers_in_lframe_m[3].z() = std::numeric_limits<double>::quiet_NaN();
                }},
          Spoil{"markers 0 and 1 overlap",
                [](LFrameOptions& o) {
                  o.markers_in_lframe_m[1] = {0.005, 0.0, 0.0};
                }},
          Spoil{"marker_diameter_m", [](LFrameOptions& o) { o.marker_diameter_m = 0.0; }},
          Spoil{"frame_thickness_m", [](LFrameOptions& o) { o.frame_thickness_m = -0.01; }},
          Spoil{"duration_s", [](LFrameOptions& o) { o.duration_s = 0.0; }},
          Spoil{"world_from_lframe",
                [](LFrameOptions& o) {
                  o.world_from_lframe = RigidTransform::FromTranslation(
                      {std::numeric_limits<double>::quiet_NaN(), 0.0, 0.0});
                }},
      });
}

}  // namespace
}  // namespace mocap::simulators
