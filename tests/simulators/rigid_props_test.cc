#include "mocap/simulators/rigid_props.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <numbers>
#include <string>
#include <vector>

#include "mocap/simulators/frame_source.h"
#include "mocap/simulators/scene_setup.h"
#include "mocap/simulators/take_writer.h"
#include "mocap/simulators/virtual_rig.h"

namespace mocap::simulators {
namespace {

namespace fs = std::filesystem;

// One scene per options for the whole file: each takes a few milliseconds
// to make, and the tests only read them.
const RigidPropsScene& SceneOf(bool twins, std::uint32_t seed) {
  static std::vector<std::pair<std::pair<bool, std::uint32_t>, RigidPropsScene>> made;
  for (const auto& [key, scene] : made) {
    if (key == std::pair(twins, seed)) return scene;
  }
  RigidPropsOptions options;
  options.twins = twins;
  options.seed = seed;
  auto scene = MakeRigidPropsScene(options);
  EXPECT_TRUE(scene.ok()) << scene.status();
  made.emplace_back(std::pair(twins, seed), std::move(scene).value());
  return made.back().second;
}

double Distance(const RigidPropsTruth& truth, int s, int a, int b) {
  return (truth.PoseAtSample(s, a).translation_m() - truth.PoseAtSample(s, b).translation_m())
      .norm();
}

TEST(RigidPropsTest, MarkersAreThePosesTimesTheLayouts) {
  const RigidPropsScene& scene = SceneOf(false, 1);
  const RigidPropsTruth& truth = scene.truth;
  ASSERT_EQ(truth.num_props(), 3);
  EXPECT_EQ(truth.props[0].name, "drone1");
  EXPECT_EQ(truth.props[1].markers_in_body_m.size(), 5u);
  EXPECT_EQ(scene.track.kind, "props");
  EXPECT_EQ(scene.track.num_markers(), 13);
  EXPECT_EQ(scene.track.marker_names[4], "drone2-0");
  EXPECT_EQ(scene.track.num_capsules, 6);
  EXPECT_EQ(scene.track.num_samples, truth.num_samples);
  EXPECT_EQ(scene.track.num_samples, 30 * 480 + 1);
  for (int s = 0; s < truth.num_samples; s += 97) {
    int m = 0;
    for (int p = 0; p < truth.num_props(); ++p) {
      for (const Eigen::Vector3d& in_body :
           truth.props[static_cast<std::size_t>(p)].markers_in_body_m) {
        const Eigen::Vector3d expected = truth.PoseAtSample(s, p) * in_body;
        EXPECT_LT((scene.track.MarkerAt(s, m) - expected).norm(), 1e-12);
        ++m;
      }
    }
  }
}

TEST(RigidPropsTest, PoseAtInterpolatesBetweenSamplesAndClamps) {
  const RigidPropsTruth& truth = SceneOf(false, 1).truth;
  const double dt = 1.0 / truth.sample_rate_hz;
  const RigidTransform at_sample = truth.PoseAtSample(100, 1);
  EXPECT_LT((truth.PoseAt(100 * dt, 1).translation_m() - at_sample.translation_m()).norm(), 1e-9);
  const RigidTransform half = truth.PoseAt(100.5 * dt, 1);
  const Eigen::Vector3d mid =
      0.5 * (at_sample.translation_m() + truth.PoseAtSample(101, 1).translation_m());
  EXPECT_LT((half.translation_m() - mid).norm(), 1e-9);
  EXPECT_LT(RotationDistanceRad(half, at_sample),
            RotationDistanceRad(truth.PoseAtSample(101, 1), at_sample));
  EXPECT_LT(
      (truth.PoseAt(-5.0, 2).translation_m() - truth.PoseAtSample(0, 2).translation_m()).norm(),
      1e-12);
  EXPECT_LT((truth.PoseAt(1e6, 2).translation_m() -
             truth.PoseAtSample(truth.num_samples - 1, 2).translation_m())
                .norm(),
            1e-12);
}

TEST(RigidPropsTest, FliesInsideTheVolumeAtAboutTheSpeedTurningAndTilting) {
  const RigidPropsOptions options;
  const RigidPropsTruth& truth = SceneOf(false, 1).truth;
  for (int p = 0; p < truth.num_props(); ++p) {
    double path_m = 0.0;
    double yaw_turned = 0.0;
    double max_tilt = 0.0;
    for (int s = 0; s < truth.num_samples; ++s) {
      const RigidTransform& pose = truth.PoseAtSample(s, p);
      const Eigen::Vector3d& c = pose.translation_m();
      ASSERT_LE(std::abs(c.x()), 0.5 * options.flight_size_m.x()) << s;
      ASSERT_LE(std::abs(c.y()), 0.5 * options.flight_size_m.y()) << s;
      ASSERT_GE(c.z(), options.flight_floor_m) << s;
      ASSERT_LE(c.z(), options.flight_floor_m + options.flight_size_m.z()) << s;
      const Eigen::Vector3d up = pose.rotation() * Eigen::Vector3d::UnitZ();
      max_tilt = std::max(max_tilt, std::acos(std::clamp(up.z(), -1.0, 1.0)));
      if (s == 0) continue;
      const RigidTransform& before = truth.PoseAtSample(s - 1, p);
      path_m += (c - before.translation_m()).norm();
      const Eigen::Vector3d x0 = before.rotation() * Eigen::Vector3d::UnitX();
      const Eigen::Vector3d x1 = pose.rotation() * Eigen::Vector3d::UnitX();
      yaw_turned += std::remainder(std::atan2(x1.y(), x1.x()) - std::atan2(x0.y(), x0.x()),
                                   2.0 * std::numbers::pi);
    }
    const double speed = path_m / options.duration_s;
    EXPECT_GT(speed, 0.6 * options.speed_m_per_s) << p;
    EXPECT_LT(speed, 1.4 * options.speed_m_per_s) << p;
    EXPECT_GT(std::abs(yaw_turned), 2.0 * 2.0 * std::numbers::pi) << p;  // two full turns at least
    EXPECT_LE(max_tilt, 25.0 * std::numbers::pi / 180.0) << p;
    EXPECT_GE(max_tilt, 10.0 * std::numbers::pi / 180.0) << p;
  }
}

// Approaches under 0.25 m (a new one once the pair was 0.3 m apart again)
// and the closest distance, over all pairs.
struct Approaches {
  int count = 0;
  double closest_m = std::numeric_limits<double>::infinity();
};

Approaches CountApproaches(const RigidPropsTruth& truth) {
  Approaches out;
  for (int a = 0; a < truth.num_props(); ++a) {
    for (int b = 0; b < a; ++b) {
      bool near = false;
      for (int s = 0; s < truth.num_samples; ++s) {
        const double d = Distance(truth, s, a, b);
        out.closest_m = std::min(out.closest_m, d);
        if (!near && d < 0.25) {
          near = true;
          ++out.count;
        } else if (near && d > 0.3) {
          near = false;
        }
      }
    }
  }
  return out;
}

TEST(RigidPropsTest, DronesPassCloseSeveralTimesWithoutTouching) {
  for (const std::uint32_t seed : {1u, 2u, 3u, 4u}) {
    const Approaches approaches = CountApproaches(SceneOf(false, seed).truth);
    EXPECT_GE(approaches.count, 3) << "seed " << seed;
    EXPECT_GE(approaches.closest_m, 0.12) << "seed " << seed;
  }
  const Approaches twins = CountApproaches(SceneOf(true, 1).truth);
  EXPECT_GE(twins.count, 3);
  EXPECT_GE(twins.closest_m, 0.12);
}

TEST(RigidPropsTest, PassesPutOneDroneBetweenTheOtherAndTheFloor) {
  const RigidPropsTruth& truth = SceneOf(false, 1).truth;
  int stacked = 0;  // samples with one centre within 0.1 m horizontally of another, above it
  for (int s = 0; s < truth.num_samples; ++s) {
    for (int a = 0; a < truth.num_props(); ++a) {
      for (int b = 0; b < a; ++b) {
        const Eigen::Vector3d d =
            truth.PoseAtSample(s, a).translation_m() - truth.PoseAtSample(s, b).translation_m();
        if (d.head<2>().norm() < 0.1 && std::abs(d.z()) > 0.15) ++stacked;
      }
    }
  }
  EXPECT_GT(stacked, 3 * 10);  // at 1 m/s a pass stacks them for ~0.1 s = 48 samples
}

std::vector<double> SortedDistances(const std::vector<Eigen::Vector3d>& markers) {
  std::vector<double> d;
  for (std::size_t i = 0; i < markers.size(); ++i) {
    for (std::size_t j = 0; j < i; ++j) d.push_back((markers[i] - markers[j]).norm());
  }
  std::sort(d.begin(), d.end());
  return d;
}

// Sorted side lengths of every 3-marker subset.
std::vector<std::vector<double>> Triangles(const std::vector<Eigen::Vector3d>& m) {
  std::vector<std::vector<double>> out;
  for (std::size_t i = 0; i < m.size(); ++i) {
    for (std::size_t j = i + 1; j < m.size(); ++j) {
      for (std::size_t k = j + 1; k < m.size(); ++k)
        out.push_back(SortedDistances({m[i], m[j], m[k]}));
    }
  }
  return out;
}

TEST(RigidPropsTest, LayoutsAreAsymmetricAndDistinct) {
  const RigidPropsTruth& truth = SceneOf(true, 1).truth;
  ASSERT_EQ(truth.num_props(), 5);
  for (const RigidPropDefinition& prop : truth.props) {
    const std::vector<double> d = SortedDistances(prop.markers_in_body_m);
    EXPECT_GE(d.front(), 0.040) << prop.name;
    EXPECT_GE(d.back(), 0.150) << prop.name;
    EXPECT_LE(d.back(), 0.450) << prop.name;  // a 450 mm-class quadcopter
    if (prop.name.starts_with("drone")) {
      for (std::size_t i = 1; i < d.size(); ++i) EXPECT_GE(d[i] - d[i - 1], 0.012) << prop.name;
    }
    for (const Eigen::Vector3d& m : prop.markers_in_body_m) {
      EXPECT_GE(m.z(), 0.020) << prop.name;
      EXPECT_LE(m.z(), 0.040) << prop.name;
    }
  }
  // No triangle of one body matches one of another to 6 mm in all sides
  // (the twins are meant to match each other).
  for (int a = 0; a < truth.num_props(); ++a) {
    for (int b = 0; b < a; ++b) {
      if (truth.props[a].name.starts_with("twin") && truth.props[b].name.starts_with("twin"))
        continue;
      for (const auto& ta : Triangles(truth.props[a].markers_in_body_m)) {
        for (const auto& tb : Triangles(truth.props[b].markers_in_body_m)) {
          double worst = 0.0;
          for (int i = 0; i < 3; ++i) worst = std::max(worst, std::abs(ta[i] - tb[i]));
          EXPECT_GT(worst, 0.006) << truth.props[a].name << " vs " << truth.props[b].name;
        }
      }
    }
  }
}

TEST(RigidPropsTest, TwinsDifferInOneMarkerByAFewMillimetres) {
  const RigidPropsTruth& truth = SceneOf(true, 1).truth;
  ASSERT_EQ(truth.props[3].name, "twin1");
  ASSERT_EQ(truth.props[4].name, "twin2");
  const auto& a = truth.props[3].markers_in_body_m;
  const auto& b = truth.props[4].markers_in_body_m;
  ASSERT_EQ(a.size(), 4u);
  ASSERT_EQ(b.size(), 4u);
  int moved = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const double d = (a[i] - b[i]).norm();
    if (d == 0.0) continue;
    ++moved;
    EXPECT_GE(d, 0.005);
    EXPECT_LE(d, 0.012);
  }
  EXPECT_EQ(moved, 1);
  EXPECT_EQ(SceneOf(true, 1).track.num_markers(), 21);
  EXPECT_EQ(SceneOf(true, 1).track.num_capsules, 10);
}

TEST(RigidPropsTest, DeterministicPerSeed) {
  RigidPropsOptions options;
  options.duration_s = 5.0;
  auto a = MakeRigidPropsScene(options);
  auto b = MakeRigidPropsScene(options);
  options.seed = 2;
  auto c = MakeRigidPropsScene(options);
  ASSERT_TRUE(a.ok() && b.ok() && c.ok());
  EXPECT_EQ(a->track.marker_in_world_m, b->track.marker_in_world_m);
  double differ_m = 0.0;
  for (std::size_t i = 0; i < a->track.marker_in_world_m.size(); ++i) {
    differ_m =
        std::max(differ_m, (a->track.marker_in_world_m[i] - c->track.marker_in_world_m[i]).norm());
  }
  EXPECT_GT(differ_m, 0.5);
}

TEST(RigidPropsTest, TruthCsvRoundTrips) {
  const RigidPropsTruth truth = ResampleRigidPropsTruth(SceneOf(false, 1).truth, 120.0);
  ASSERT_EQ(truth.num_samples, 30 * 120 + 1);
  const fs::path path = fs::path(::testing::TempDir()) / "rigid_props_truth.csv";
  std::ofstream(path) << FormatRigidPropsTruth(truth);
  auto read = ReadRigidPropsTruth(path);
  ASSERT_TRUE(read.ok()) << read.status();
  ASSERT_EQ(read->num_props(), 3);
  EXPECT_EQ(read->props[2].name, "drone3");
  EXPECT_TRUE(read->props[2].markers_in_body_m.empty());
  EXPECT_EQ(read->num_samples, truth.num_samples);
  EXPECT_NEAR(read->sample_rate_hz, 120.0, 1e-9);
  for (int s = 0; s < truth.num_samples; ++s) {
    for (int p = 0; p < 3; ++p) {
      EXPECT_LT(
          (read->PoseAtSample(s, p).translation_m() - truth.PoseAtSample(s, p).translation_m())
              .norm(),
          1e-6);
      EXPECT_LT(RotationDistanceRad(read->PoseAtSample(s, p), truth.PoseAtSample(s, p)), 1e-7);
    }
  }
  fs::remove(path);
  EXPECT_FALSE(ReadRigidPropsTruth(path).ok());
}

TEST(RigidPropsTest, BadTruthRowsNameFileAndLine) {
  const std::string header = "sample,time_s,prop,x_m,y_m,z_m,qw,qx,qy,qz\n";
  const std::string row0 = "0,0,drone1,0,0,1,1,0,0,0\n";
  const std::string row1 = "1,0.01,drone1,0,0,1,1,0,0,0\n";
  const struct {
    std::string text;
    std::string where;
  } cases[] = {
      {header + row0 + "1,0.01,drone1,x,0,1,1,0,0,0\n", "t.csv:3"},        // not a number
      {header + row0 + "1,0.01,drone1,0,0,1,2,0,0,0\n", "t.csv:3"},        // not a unit quaternion
      {header + row0 + "-1,0.01,drone1,0,0,1,1,0,0,0\n", "t.csv:3"},       // negative sample
      {header + row0 + "1,0.01,drone1,0,0\n", "t.csv:3"},                  // short row
      {header + row0 + row1 + "2,0.5,drone1,0,0,1,1,0,0,0\n", "t.csv:"},   // time off the rate
      {header + row0 + row1 + "1,0.01,drone1,0,0,1,1,0,0,0\n", "t.csv:"},  // a row twice
      {header + row0 + "99999999999,1,drone1,0,0,1,1,0,0,0\n", "t.csv:"},  // far too many samples
      {header + row0 + "0,0,drone2,0,0,1,1,0,0,0\n" + row1, "t.csv:"},     // drone2 missing at 1
      {header + "0,0,,0,0,1,1,0,0,0\n", "t.csv:2"},                        // no name
      {header, "t.csv:"},                                                  // no rows
      {"sample,time_s,prop,x_m\n" + row0, "t.csv:1"},                      // missing columns
      {header + "0,nan,drone1,0,0,1,1,0,0,0\n", "t.csv:2"},
  };
  for (const auto& c : cases) {
    auto truth = ParseRigidPropsTruth(c.text, "t.csv");
    ASSERT_FALSE(truth.ok()) << c.text;
    EXPECT_NE(truth.status().message().find(c.where), std::string::npos) << truth.status() << "\n"
                                                                         << c.text;
  }
  auto good = ParseRigidPropsTruth(header + row0 + row1, "t.csv");
  ASSERT_TRUE(good.ok()) << good.status();
  EXPECT_NEAR(good->sample_rate_hz, 100.0, 1e-9);
}

TEST(RigidPropsTest, ValidationRefusesBadOptions) {
  EXPECT_TRUE(ValidateRigidPropsOptions({}).ok());
  const auto refused = [](auto change) {
    RigidPropsOptions options;
    change(options);
    return !ValidateRigidPropsOptions(options).ok() && !MakeRigidPropsScene(options).ok();
  };
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_TRUE(refused([](RigidPropsOptions& o) { o.duration_s = 0.0; }));
  EXPECT_TRUE(refused([](RigidPropsOptions& o) { o.duration_s = 1e9; }));
  EXPECT_TRUE(refused([&](RigidPropsOptions& o) { o.sample_rate_hz = nan; }));
  EXPECT_TRUE(refused([](RigidPropsOptions& o) { o.sample_rate_hz = 0.0; }));
  EXPECT_TRUE(refused([](RigidPropsOptions& o) { o.flight_size_m = {0.5, 3.0, 1.4}; }));
  EXPECT_TRUE(refused([&](RigidPropsOptions& o) { o.flight_size_m.z() = nan; }));
  EXPECT_TRUE(refused([](RigidPropsOptions& o) { o.flight_floor_m = -1.0; }));
  EXPECT_TRUE(refused([&](RigidPropsOptions& o) { o.flight_floor_m = nan; }));
  EXPECT_TRUE(refused([](RigidPropsOptions& o) { o.speed_m_per_s = 0.0; }));
  EXPECT_TRUE(refused([](RigidPropsOptions& o) { o.speed_m_per_s = 50.0; }));
  EXPECT_TRUE(refused([](RigidPropsOptions& o) { o.marker_diameter_m = 0.0; }));
  EXPECT_TRUE(refused([](RigidPropsOptions& o) { o.marker_diameter_m = 0.1; }));
}

TEST(RigidPropsTest, OtherVolumesAndSpeedsStillFitAndKeepApart) {
  RigidPropsOptions options;
  options.duration_s = 20.0;
  options.sample_rate_hz = 120.0;
  options.flight_size_m = {1.5, 1.5, 0.6};
  options.flight_floor_m = 1.0;
  options.speed_m_per_s = 2.0;
  options.twins = true;
  auto scene = MakeRigidPropsScene(options);
  ASSERT_TRUE(scene.ok()) << scene.status();
  const Approaches approaches = CountApproaches(scene->truth);
  EXPECT_GE(approaches.closest_m, 0.12);
}

TEST(RigidPropsTest, BuildSceneAndTheTakeCarryTheTruth) {
  SceneRequest request;
  request.kind = "props-twins";
  request.seconds = 0.5;
  request.seed = 3;
  std::vector<std::string> given;
  request.format_rigid_bodies = [&](const std::vector<RigidPropDefinition>& props) {
    for (const auto& prop : props) given.push_back(prop.name);
    return Result<std::string>(std::string("rigid_bodies: []\n"));
  };
  auto scene = BuildScene(request);
  ASSERT_TRUE(scene.ok()) << scene.status();
  EXPECT_EQ(given, (std::vector<std::string>{"drone1", "drone2", "drone3", "twin1", "twin2"}));
  ASSERT_EQ(scene->truth.extra_files.size(), 1u);
  EXPECT_EQ(scene->truth.extra_files[0].first, "rigidbodies.yaml");
  ASSERT_TRUE(scene->truth.rigid_props.has_value());
  const RigidPropsTruth& truth = *scene->truth.rigid_props;
  EXPECT_EQ(truth.num_props(), 5);
  EXPECT_NEAR(scene->track.duration_s(), 0.5, 1e-9);

  VirtualRigOptions rig_options;
  rig_options.num_cameras = 2;
  rig_options.width_px = 320;
  rig_options.height_px = 240;
  auto rig = MakeVirtualRig(rig_options);
  ASSERT_TRUE(rig.ok()) << rig.status();
  SimulationOptions options;
  options.timing.frame_rate_hz = 100.0;
  options.duration_s = 0.2;
  options.render_images = false;
  auto source = SimulatedFrameSource::Create(rig.value(), scene->track, options);
  ASSERT_TRUE(source.ok()) << source.status();
  const fs::path dir = fs::path(::testing::TempDir()) / "rigid_props_take";
  fs::remove_all(dir);
  auto summary = WriteSimulatedTake(dir, **source, scene->truth, {.write_frames = false});
  ASSERT_TRUE(summary.ok()) << summary.status();
  EXPECT_TRUE(fs::exists(dir / "rigidbodies.yaml"));
  auto read = ReadRigidPropsTruth(dir / "props_truth.csv");
  ASSERT_TRUE(read.ok()) << read.status();
  EXPECT_EQ(read->num_props(), 5);
  EXPECT_NEAR(read->sample_rate_hz, 100.0, 1e-6);
  // Sample k is frame k's mid-exposure: k / rate + exposure / 2, over the
  // scene's 0.5 s.
  const double mid_s = 0.5 * options.timing.exposure_us * 1e-6;
  EXPECT_NEAR(read->first_time_s, mid_s, 1e-9);
  EXPECT_EQ(read->num_samples, 50);
  for (int s = 0; s < read->num_samples; s += 10) {
    for (int p = 0; p < 5; ++p) {
      EXPECT_LT((read->PoseAtSample(s, p).translation_m() -
                 truth.PoseAt(mid_s + s / 100.0, p).translation_m())
                    .norm(),
                1e-6);
    }
  }
  std::ifstream take(dir / "take.json");
  const std::string json((std::istreambuf_iterator<char>(take)), std::istreambuf_iterator<char>());
  EXPECT_NE(json.find("props_truth.csv"), std::string::npos);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace mocap::simulators
