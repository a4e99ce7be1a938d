#include "mocap/calib/floor.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <numbers>
#include <random>
#include <set>
#include <string>
#include <utility>
#include <vector>

namespace mocap::calib {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;

constexpr double kDeg = std::numbers::pi / 180.0;

// Camera at `centre` looking at `target` with the world z axis up in the
// image (camera x right, y down, z forward).
RigidTransform LookAt(const Eigen::Vector3d& centre, const Eigen::Vector3d& target) {
  const Eigen::Vector3d z = (target - centre).normalized();
  const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d world_from_cam;
  world_from_cam << x, y, z;
  return RigidTransform(Eigen::Matrix3d(world_from_cam.transpose()),
                        -(world_from_cam.transpose() * centre));
}

// Six cameras on a 4.5 m circle, 2.8 m high, looking at the origin; poses in
// the true (lab) world.
Rig TrueRig() {
  Rig rig;
  for (int i = 0; i < 6; ++i) {
    const double angle = 2.0 * std::numbers::pi * i / 6.0 + 0.3;
    RigCamera camera;
    camera.id = CameraId("sim-" + std::to_string(i));
    Distortion d;
    d.k1 = -0.05;
    d.k2 = 0.01;
    camera.model = CameraModel(1280, 1024, {1000.0, 1000.0, 639.5, 511.5}, d);
    camera.cam_from_world =
        LookAt({4.5 * std::cos(angle), 4.5 * std::sin(angle), 2.8}, {0.0, 0.0, 0.0});
    rig.cameras.push_back(camera);
  }
  rig.up_axis = Axis::kZ;
  rig.provenance["source"] = "test";
  rig.quality["rms_reprojection_px"] = 0.1;
  return rig;
}

// The rig as a rig solve leaves it: world = first camera's frame (y down),
// lengths multiplied by `scale` (x_old = scale * cam0_from_world * x_world).
Rig OldRig(const Rig& truth, double scale) {
  Rig rig = truth;
  const RigidTransform world_from_cam0 = truth.cameras[0].cam_from_world.Inverse();
  for (RigCamera& camera : rig.cameras) {
    const RigidTransform cam_from_cam0 = camera.cam_from_world * world_from_cam0;
    camera.cam_from_world =
        RigidTransform(cam_from_cam0.rotation(), scale * cam_from_cam0.translation_m());
  }
  rig.up_axis = Axis::kY;
  return rig;
}

LFrameGeometry TestLFrame() {
  LFrameGeometry lframe;
  lframe.name = "lframe-test";
  lframe.markers_m = {{0.0, 0.0, 0.017}, {0.2, 0.0, 0.017}, {0.5, 0.0, 0.017}, {0.0, 0.3, 0.017}};
  return lframe;
}

// Where the L-frame lies in the lab: turned 25 degrees, off the centre.
RigidTransform WorldFromLFrame() {
  return RigidTransform(
      Eigen::Quaterniond(Eigen::AngleAxisd(25.0 * kDeg, Eigen::Vector3d::UnitZ())),
      Eigen::Vector3d(0.4, -0.3, 0.0));
}

struct TakeOptions {
  int frames = 30;
  double noise_px = 0.1;
  // (camera, marker) pairs not seen.
  std::set<std::pair<int, int>> hidden;
  // Extra blobs (a reflection) per camera: fixed pixels.
  std::vector<std::pair<int, Eigen::Vector2d>> reflections;
};

std::vector<BlobFrame> MakeTake(const Rig& truth, const LFrameGeometry& lframe,
                                const TakeOptions& options, std::uint32_t seed = 7) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, options.noise_px);
  std::vector<BlobFrame> frames;
  for (int f = 0; f < options.frames; ++f) {
    BlobFrame frame;
    frame.frame = 100 + f;
    for (std::size_t c = 0; c < truth.cameras.size(); ++c) {
      CameraBlobs view;
      view.camera = static_cast<int>(c);
      for (std::size_t m = 0; m < lframe.markers_m.size(); ++m) {
        if (options.hidden.count({static_cast<int>(c), static_cast<int>(m)})) continue;
        const Eigen::Vector3d in_world = WorldFromLFrame() * lframe.markers_m[m];
        const auto pixel =
            truth.cameras[c].model.Project(truth.cameras[c].cam_from_world * in_world);
        EXPECT_TRUE(pixel && truth.cameras[c].model.InImage(*pixel));
        view.blobs_px.push_back(*pixel + Eigen::Vector2d(noise(rng), noise(rng)));
      }
      for (const auto& [camera, pixel] : options.reflections) {
        if (camera == static_cast<int>(c)) {
          view.blobs_px.push_back(pixel + Eigen::Vector2d(noise(rng), noise(rng)));
        }
      }
      // The detector reports blobs in no particular order.
      std::shuffle(view.blobs_px.begin(), view.blobs_px.end(), rng);
      frame.views.push_back(std::move(view));
    }
    frames.push_back(std::move(frame));
  }
  return frames;
}

TakeOptions RealisticTake() {
  TakeOptions options;
  options.hidden = {{1, 2}, {4, 2}, {2, 0}};
  options.reflections = {{3, {150.0, 900.0}}, {5, {1100.0, 80.0}}, {0, {640.0, 100.0}}};
  return options;
}

// Accuracy is limited by the detection noise, not the method (exact without
// noise): with 0.1 px each ray is off by ~0.5 mm at 5.3 m, so a marker
// triangulated in one frame by 4-6 cameras is off by ~0.3 mm, the floor's
// tilt (markers 0.2-0.5 m apart) by ~0.02 degrees after 30 frames, and the
// cameras, 5.3 m from the origin, move by ~2 mm with it. Over 20 seeds 30
// frames gave up to 0.037 degrees and 3.4 mm; 600 frames (5 s at 120 Hz)
// up to 0.008 degrees and 0.8 mm, inside the 0.02 degrees and 1 mm.
constexpr int kAccuracyFrames = 600;
constexpr double kCentreToleranceM = 1e-3;
constexpr double kAngleToleranceDeg = 0.02;
// For the short (30-frame) takes: bounds from the same 20 seeds.
constexpr double kShortTakeCentreToleranceM = 5e-3;
constexpr double kShortTakeAngleToleranceDeg = 0.06;

// Checks the floor-calibrated rig against the truth re-expressed in the
// L-frame's frame.
void ExpectRigMatchesTruth(const Rig& solved, const Rig& truth,
                           double centre_tolerance_m = kCentreToleranceM,
                           double angle_tolerance_deg = kAngleToleranceDeg) {
  ASSERT_EQ(solved.cameras.size(), truth.cameras.size());
  for (std::size_t c = 0; c < truth.cameras.size(); ++c) {
    const RigidTransform cam_from_lframe = truth.cameras[c].cam_from_world * WorldFromLFrame();
    const Eigen::Vector3d true_centre = cam_from_lframe.Inverse().translation_m();
    const Eigen::Vector3d centre = solved.cameras[c].cam_from_world.Inverse().translation_m();
    EXPECT_LT((centre - true_centre).norm(), centre_tolerance_m)
        << "camera " << c << " at " << centre.transpose();
    EXPECT_LT(RotationDistanceRad(solved.cameras[c].cam_from_world, cam_from_lframe),
              angle_tolerance_deg * kDeg)
        << "camera " << c;
    EXPECT_NEAR(centre.z(), 2.8, centre_tolerance_m);  // the floor is z = 0, up is +z
  }
  EXPECT_EQ(solved.up_axis, Axis::kZ);
}

TEST(FloorTest, RecoversTheWorldFrameOfTheLFrame) {
  const Rig truth = TrueRig();
  const Rig old_rig = OldRig(truth, 1.0);
  const LFrameGeometry lframe = TestLFrame();
  TakeOptions take = RealisticTake();
  take.frames = kAccuracyFrames;
  const std::vector<BlobFrame> frames = MakeTake(truth, lframe, take);
  const auto result = CalibrateFloor(old_rig, frames, lframe);
  ASSERT_TRUE(result.ok()) << result.status();
  ExpectRigMatchesTruth(result->rig, truth);

  // new_from_old = lframe_from_world * world_from_cam0.
  const RigidTransform expected =
      WorldFromLFrame().Inverse() * truth.cameras[0].cam_from_world.Inverse();
  EXPECT_LT(RotationDistanceRad(result->new_world_from_old_world, expected),
            kAngleToleranceDeg * kDeg);
  EXPECT_LT((result->new_world_from_old_world.translation_m() - expected.translation_m()).norm(),
            kCentreToleranceM);
  EXPECT_DOUBLE_EQ(result->scale, 1.0);
  // The old origin (camera 0's centre) lands where camera 0 is in the L-frame frame.
  const Eigen::Vector3d origin_in_new = result->new_world_from_old_world * Eigen::Vector3d::Zero();
  EXPECT_LT((origin_in_new -
             (truth.cameras[0].cam_from_world * WorldFromLFrame()).Inverse().translation_m())
                .norm(),
            kCentreToleranceM);

  ASSERT_EQ(result->markers_in_world_m.size(), 4u);
  ASSERT_EQ(result->marker_error_m.size(), 4u);
  for (std::size_t m = 0; m < 4; ++m) {
    EXPECT_LT((result->markers_in_world_m[m] - lframe.markers_m[m]).norm(), 1e-4) << "marker " << m;
    EXPECT_NEAR(result->marker_error_m[m],
                (result->markers_in_world_m[m] - lframe.markers_m[m]).norm(), 1e-12);
  }
  EXPECT_LT(result->fit_rms_m, 1e-4);
  EXPECT_EQ(result->frames_used, kAccuracyFrames);
  EXPECT_EQ(result->rig.provenance.at("floor"), "L-frame lframe-test, 600 frames");
  EXPECT_EQ(result->rig.provenance.at("source"), "test");  // kept
  EXPECT_NEAR(result->rig.quality.at("floor_fit_rms_mm"), 1000.0 * result->fit_rms_m, 1e-12);
  EXPECT_EQ(result->rig.quality.at("rms_reprojection_px"), 0.1);
  // Intrinsics are not touched.
  EXPECT_EQ(result->rig.cameras[2].model.distortion().k1, -0.05);
}

TEST(FloorTest, AMarkerMissingFromSomeFramesStillCounts) {
  // Marker 1 is seen by one camera only (so not triangulated) in 12 of 30
  // frames, e.g. someone walking past.
  const Rig truth = TrueRig();
  const LFrameGeometry lframe = TestLFrame();
  TakeOptions a = RealisticTake();
  a.frames = 18;
  TakeOptions b = RealisticTake();
  b.frames = 12;
  for (int c = 1; c < 6; ++c) b.hidden.insert({c, 1});
  std::vector<BlobFrame> frames = MakeTake(truth, lframe, a, 1);
  for (BlobFrame& f : MakeTake(truth, lframe, b, 2)) {
    f.frame += 1000;
    frames.push_back(std::move(f));
  }
  const auto result = CalibrateFloor(OldRig(truth, 1.0), frames, lframe);
  ASSERT_TRUE(result.ok()) << result.status();
  ExpectRigMatchesTruth(result->rig, truth, kShortTakeCentreToleranceM,
                        kShortTakeAngleToleranceDeg);
  EXPECT_EQ(result->frames_used, 30);

  // Missing from most frames, it is not found.
  b.frames = 40;
  frames = MakeTake(truth, lframe, a, 1);
  for (BlobFrame& f : MakeTake(truth, lframe, b, 2)) {
    f.frame += 1000;
    frames.push_back(std::move(f));
  }
  const auto missing = CalibrateFloor(OldRig(truth, 1.0), frames, lframe);
  ASSERT_FALSE(missing.ok());
  EXPECT_THAT(missing.status().message(), HasSubstr("found 3 of the L-frame's 4 markers"));
}

TEST(FloorTest, StrayMarkersAndReflectionsDoNotConfuseTheIdentification) {
  // Two stray markers lying near the L-frame, seen by every camera, and four
  // reflections in every camera: the identification picks the L-frame's.
  const Rig truth = TrueRig();
  const LFrameGeometry lframe = TestLFrame();
  LFrameGeometry with_strays = lframe;
  with_strays.markers_m.push_back({0.35, 0.25, 0.01});
  with_strays.markers_m.push_back({-0.3, 0.6, 0.01});
  TakeOptions take;
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> x(0.0, 1279.0), y(0.0, 1023.0);
  for (int c = 0; c < 6; ++c) {
    for (int k = 0; k < 4; ++k) take.reflections.push_back({c, {x(rng), y(rng)}});
  }
  const auto result =
      CalibrateFloor(OldRig(truth, 1.0), MakeTake(truth, with_strays, take), lframe);
  ASSERT_TRUE(result.ok()) << result.status();
  ExpectRigMatchesTruth(result->rig, truth, kShortTakeCentreToleranceM,
                        kShortTakeAngleToleranceDeg);
  for (std::size_t m = 0; m < 4; ++m) {
    EXPECT_LT((result->markers_in_world_m[m] - lframe.markers_m[m]).norm(), 1e-3) << "marker " << m;
  }

  // The same with the scale unknown.
  FloorOptions options;
  options.solve_scale = true;
  const auto scaled =
      CalibrateFloor(OldRig(truth, 0.37), MakeTake(truth, with_strays, take), lframe, options);
  ASSERT_TRUE(scaled.ok()) << scaled.status();
  ExpectRigMatchesTruth(scaled->rig, truth, kShortTakeCentreToleranceM,
                        kShortTakeAngleToleranceDeg);
}

TEST(FloorTest, SolvesTheScaleOfAnUnscaledRig) {
  const Rig truth = TrueRig();
  Rig old_rig = OldRig(truth, 0.37);
  old_rig.quality["mean_ray_error_mm"] = 0.37;  // in the old, arbitrary units
  // A per-camera figure in pixels, of a camera whose id ends like a unit.
  old_rig.quality["rms_reprojection_px.left_mm"] = 0.2;
  const LFrameGeometry lframe = TestLFrame();
  TakeOptions take = RealisticTake();
  take.frames = kAccuracyFrames;
  const std::vector<BlobFrame> frames = MakeTake(truth, lframe, take);
  FloorOptions options;
  options.solve_scale = true;
  const auto result = CalibrateFloor(old_rig, frames, lframe, options);
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_NEAR(result->scale, 1.0 / 0.37, 1e-3 / 0.37);
  ExpectRigMatchesTruth(result->rig, truth);
  const RigidTransform expected =
      WorldFromLFrame().Inverse() * truth.cameras[0].cam_from_world.Inverse();
  EXPECT_LT(RotationDistanceRad(result->new_world_from_old_world, expected),
            kAngleToleranceDeg * kDeg);
  EXPECT_LT((result->new_world_from_old_world.translation_m() - expected.translation_m()).norm(),
            kCentreToleranceM);
  EXPECT_NEAR(result->rig.quality.at("mean_ray_error_mm"), 1.0, 1e-3);
  EXPECT_EQ(result->rig.quality.at("rms_reprojection_px.left_mm"), 0.2);  // pixels stay
  EXPECT_NEAR(result->rig.quality.at("floor_scale"), result->scale, 1e-12);
  EXPECT_LT(result->fit_rms_m, 3e-4);
}

TEST(FloorTest, WithoutSolvingScaleAnUnscaledRigDoesNotFit) {
  const Rig truth = TrueRig();
  const LFrameGeometry lframe = TestLFrame();
  const auto result = CalibrateFloor(OldRig(truth, 0.37), MakeTake(truth, lframe, {}), lframe);
  ASSERT_FALSE(result.ok());
  EXPECT_THAT(result.status().message(), HasSubstr("fit RMS"));
}

TEST(FloorTest, WrongLFrameFileFailsOnFitRms) {
  const Rig truth = TrueRig();
  const LFrameGeometry lframe = TestLFrame();
  const std::vector<BlobFrame> frames = MakeTake(truth, lframe, RealisticTake());
  LFrameGeometry wrong = lframe;
  for (Eigen::Vector3d& m : wrong.markers_m) m.head<2>() *= 1.1;  // distances 10% off
  const auto result = CalibrateFloor(OldRig(truth, 1.0), frames, wrong);
  ASSERT_FALSE(result.ok());
  EXPECT_THAT(result.status().message(), HasSubstr("fit RMS"));
  EXPECT_THAT(result.status().message(), HasSubstr("check the L-frame file"));
}

TEST(FloorTest, MirroredLFrameFileIsRefused) {
  // x and y arms swapped: the mirror image of a flat frame fits as well, but
  // would put the cameras below the floor.
  const Rig truth = TrueRig();
  const LFrameGeometry lframe = TestLFrame();
  const std::vector<BlobFrame> frames = MakeTake(truth, lframe, RealisticTake());
  LFrameGeometry mirrored = lframe;
  for (Eigen::Vector3d& m : mirrored.markers_m) std::swap(m.x(), m.y());
  const auto result = CalibrateFloor(OldRig(truth, 1.0), frames, mirrored);
  ASSERT_FALSE(result.ok());
  EXPECT_THAT(result.status().message(), HasSubstr("below the floor"));
  EXPECT_THAT(result.status().message(), HasSubstr("mirrored"));
}

TEST(FloorTest, MissingMarkerFailsNamingHowManyWereFound) {
  const Rig truth = TrueRig();
  const LFrameGeometry lframe = TestLFrame();
  TakeOptions options = RealisticTake();
  for (int c = 1; c < 6; ++c) options.hidden.insert({c, 3});  // only camera 0 sees marker 3
  const auto result = CalibrateFloor(OldRig(truth, 1.0), MakeTake(truth, lframe, options), lframe);
  ASSERT_FALSE(result.ok());
  EXPECT_THAT(result.status().message(), HasSubstr("found 3 of the L-frame's 4 markers"));
  EXPECT_THAT(result.status().message(), HasSubstr("sim-0 5"));  // 4 markers and a reflection
}

TEST(FloorTest, NoFramesFails) {
  const Rig truth = TrueRig();
  const auto result = CalibrateFloor(OldRig(truth, 1.0), {}, TestLFrame());
  ASSERT_FALSE(result.ok());
  EXPECT_THAT(result.status().message(), HasSubstr("no frames"));
}

TEST(FloorTest, NothingTriangulatedFails) {
  const Rig truth = TrueRig();
  const LFrameGeometry lframe = TestLFrame();
  std::vector<BlobFrame> frames = MakeTake(truth, lframe, {});
  for (BlobFrame& f : frames) f.views.resize(1);  // one camera only
  const auto result = CalibrateFloor(OldRig(truth, 1.0), frames, lframe);
  ASSERT_FALSE(result.ok());
  EXPECT_THAT(result.status().message(), HasSubstr("found 0 of the L-frame's 4 markers"));
}

TEST(FloorTest, BadInputIsAnError) {
  const Rig truth = TrueRig();
  const LFrameGeometry lframe = TestLFrame();
  std::vector<BlobFrame> frames = MakeTake(truth, lframe, {});
  frames[3].views[2].camera = 9;
  auto result = CalibrateFloor(OldRig(truth, 1.0), frames, lframe);
  ASSERT_FALSE(result.ok());
  EXPECT_THAT(result.status().message(), HasSubstr("frame 103: camera index 9"));

  frames = MakeTake(truth, lframe, {});
  FloorOptions options;
  options.min_cameras_per_marker = 1;
  EXPECT_FALSE(CalibrateFloor(OldRig(truth, 1.0), frames, lframe, options).ok());
  options = {};
  options.max_ray_distance_m = -1.0;
  EXPECT_FALSE(CalibrateFloor(OldRig(truth, 1.0), frames, lframe, options).ok());

  LFrameGeometry two = lframe;
  two.markers_m.resize(2);
  EXPECT_FALSE(CalibrateFloor(OldRig(truth, 1.0), frames, two).ok());
}

TEST(FloorTest, ACompleteSearchConvergesAndTheSummariesSaySo) {
  const Rig truth = TrueRig();
  const LFrameGeometry lframe = TestLFrame();
  const auto result = CalibrateFloor(OldRig(truth, 1.0), MakeTake(truth, lframe, {}), lframe);
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_EQ(result->termination, Termination::kConverged);
  const std::string frames = std::to_string(result->frames_used);
  EXPECT_THAT(result->BriefReport(),
              ::testing::MatchesRegex("L-frame: 4 markers, " + frames +
                                      " frames, fit RMS 0\\.[0-9]{3} mm, scale 1\\.000000 "
                                      "\\(converged\\)"));

  const FloorOptions options;
  const std::string text = FloorSummaryText(*result, lframe, options);
  EXPECT_THAT(text, ::testing::StartsWith("L-frame 'lframe-test' found in " + frames +
                                          " frames: fit RMS 0."));
  EXPECT_THAT(text, Not(HasSubstr("scale")));
  EXPECT_THAT(text, HasSubstr(" mm\n  marker 0: ("));
  EXPECT_THAT(text, HasSubstr("  marker 3: ("));
  EXPECT_THAT(text, ::testing::EndsWith(" mm from the model\n"));
  FloorOptions scaled;
  scaled.solve_scale = true;
  EXPECT_THAT(FloorSummaryText(*result, lframe, scaled),
              HasSubstr(" mm, scale 1.000000 (rig had no scale)\n"));

  const nlohmann::json json = FloorResultJson(*result);
  EXPECT_EQ(json["frames_used"], result->frames_used);
  EXPECT_EQ(json["fit_rms_mm"].get<double>(), 1000.0 * result->fit_rms_m);
  EXPECT_EQ(json["scale"].get<double>(), result->scale);
  ASSERT_EQ(json["marker_error_mm"].size(), 4u);
  EXPECT_EQ(json["marker_error_mm"][3].get<double>(), 1000.0 * result->marker_error_m[3]);
}

TEST(FloorTest, ASearchStoppedAtItsBoundUsesTheBestSoFarOrDoesNotConverge) {
  const Rig truth = TrueRig();
  const LFrameGeometry lframe = TestLFrame();
  LFrameGeometry with_strays = lframe;
  with_strays.markers_m.push_back({0.35, 0.25, 0.01});
  with_strays.markers_m.push_back({-0.3, 0.6, 0.01});
  const std::vector<BlobFrame> frames = MakeTake(truth, with_strays, {});
  FloorOptions options;
  options.max_search_nodes = 1;
  const auto none = CalibrateFloor(OldRig(truth, 1.0), frames, lframe, options);
  ASSERT_FALSE(none.ok());
  EXPECT_EQ(none.status().code(), ErrorCode::kNotConverged);
  EXPECT_THAT(none.status().message(), HasSubstr("took too long"));

  // Some bound stops the search after it found an assignment: that one is
  // used and the result says the search was cut short.
  bool stopped_with_result = false;
  for (long bound = 2; bound < 5000 && !stopped_with_result; ++bound) {
    options.max_search_nodes = bound;
    const auto result = CalibrateFloor(OldRig(truth, 1.0), frames, lframe, options);
    if (!result.ok() || result->termination != Termination::kIterationLimit) continue;
    stopped_with_result = true;
    EXPECT_THAT(result->BriefReport(), HasSubstr("(iteration limit)"));
  }
  EXPECT_TRUE(stopped_with_result);

  options.max_search_nodes = 0;
  EXPECT_EQ(CalibrateFloor(OldRig(truth, 1.0), frames, lframe, options).status().code(),
            ErrorCode::kInvalidArgument);
}

TEST(FloorTest, OptionsForARigSolveTheScaleOnlyWhenItIsUnknown) {
  Rig rig = TrueRig();
  EXPECT_FALSE(FloorOptionsForRig(rig).solve_scale);
  rig.provenance["scale"] = "wand";
  EXPECT_FALSE(FloorOptionsForRig(rig).solve_scale);
  rig.provenance["scale"] = "unknown";
  EXPECT_TRUE(FloorOptionsForRig(rig).solve_scale);
}

TEST(FloorTest, SolvingTheScaleGradesTheRig) {
  const Rig truth = TrueRig();
  Rig old_rig = OldRig(truth, 0.37);
  old_rig.quality["mean_ray_error_mm"] = 0.37 * 0.45;  // 0.45 mm once scaled
  old_rig.provenance["grade"] = "ungraded (no scale)";
  const LFrameGeometry lframe = TestLFrame();
  FloorOptions options;
  options.solve_scale = true;
  const auto result =
      CalibrateFloor(old_rig, MakeTake(truth, lframe, RealisticTake()), lframe, options);
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_EQ(result->rig.provenance.at("grade"), "excellent");
  EXPECT_EQ(result->rig.provenance.at("scale"), "L-frame lframe-test");
}

}  // namespace
}  // namespace mocap::calib
