// Rig calibration against the simulator's ground truth: the virtual rig
// filming the simulated wand wave, projected exactly and then given known
// detection noise and outliers.
#include "mocap/calib/rig_calibration.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <limits>
#include <random>
#include <string>

#include "mocap/calib/geometry.h"
#include "mocap/simulators/props.h"
#include "mocap/simulators/virtual_rig.h"
#include "mocap/testing/matchers.h"
#include "mocap/testing/validation.h"

namespace mocap::calib {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kNoisePx = 0.1;  // per axis

struct WandData {
  Rig truth;
  WandGeometry wand;
  std::vector<MarkerObservation> observations;
  std::vector<bool> displaced;  // per observation: an injected outlier (> 3 px)
};

struct WandDataOptions {
  double duration_s = 20.0;
  double rate_hz = 60.0;
  double outlier_fraction = 0.0;
  int sparse_camera = -1;  // keep only `sparse_fraction` of its frames
  double sparse_fraction = 1.0;
  int blind_camera = -1;   // sees nothing
  int single_marker = -1;  // >= 0: only this wand marker, as marker 0
  std::uint32_t seed = 7;
};

WandData MakeWandData(const WandDataOptions& o) {
  WandData data;
  auto rig = simulators::MakeVirtualRig();
  EXPECT_TRUE(rig.ok());
  data.truth = rig.value();
  simulators::WandOptions wand_options;
  wand_options.duration_s = o.duration_s;
  wand_options.seed = o.seed;
  auto track = simulators::MakeWandTrack(wand_options);
  EXPECT_TRUE(track.ok());
  data.wand.marker_positions_m = wand_options.marker_positions_m;
  std::mt19937 rng(o.seed);
  std::normal_distribution<double> noise(0.0, kNoisePx);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  simulators::SceneSnapshot snapshot;
  const int frames = static_cast<int>(o.duration_s * o.rate_hz);
  for (int f = 0; f < frames; ++f) {
    track.value().SnapshotAt(f / o.rate_hz, snapshot);
    for (int c = 0; c < static_cast<int>(data.truth.cameras.size()); ++c) {
      if (c == o.blind_camera) continue;
      if (c == o.sparse_camera && unit(rng) > o.sparse_fraction) continue;
      const RigCamera& camera = data.truth.cameras[static_cast<std::size_t>(c)];
      for (int m = 0; m < static_cast<int>(snapshot.marker_in_world_m.size()); ++m) {
        if (o.single_marker >= 0 && m != o.single_marker) continue;
        const auto pixel = camera.model.Project(
            camera.cam_from_world * snapshot.marker_in_world_m[static_cast<std::size_t>(m)]);
        if (!pixel || !camera.model.InImage(*pixel)) continue;
        Eigen::Vector2d observed = *pixel + Eigen::Vector2d(noise(rng), noise(rng));
        bool displaced = false;
        if (unit(rng) < o.outlier_fraction) {
          const double angle = 2.0 * kPi * unit(rng);
          const double distance = 3.0 + 27.0 * unit(rng);
          observed += distance * Eigen::Vector2d(std::cos(angle), std::sin(angle));
          displaced = true;
        }
        data.observations.push_back({f, c, o.single_marker >= 0 ? 0 : m, observed});
        data.displaced.push_back(displaced);
      }
    }
  }
  return data;
}

// Initial cameras: the true models, poses unknown (identity).
std::vector<RigCamera> Unposed(const Rig& truth) {
  std::vector<RigCamera> cameras = truth.cameras;
  for (RigCamera& c : cameras) c.cam_from_world = RigidTransform::Identity();
  return cameras;
}

struct RigError {
  double worst_centre_m = 0.0;
  double worst_angle_deg = 0.0;
  double scale = 1.0;
};

// Aligns the solved rig to the truth (rigid, or similarity) by the camera
// centres and returns the worst camera centre and orientation errors.
RigError CompareRigs(const Rig& solved, const Rig& truth, bool with_scale) {
  std::vector<Eigen::Vector3d> a;
  std::vector<Eigen::Vector3d> b;
  for (std::size_t c = 0; c < truth.cameras.size(); ++c) {
    a.push_back(solved.cameras[c].cam_from_world.Inverse().translation_m());
    b.push_back(truth.cameras[c].cam_from_world.Inverse().translation_m());
  }
  const auto align = AlignPoints(a, b, with_scale);
  EXPECT_TRUE(align.has_value());
  RigError error;
  error.scale = align->scale;
  for (std::size_t c = 0; c < truth.cameras.size(); ++c) {
    error.worst_centre_m = std::max(error.worst_centre_m, (align->Apply(a[c]) - b[c]).norm());
    // cam_from_true = cam_from_solved * solved_from_true.
    const Eigen::Quaterniond solved_rotation =
        solved.cameras[c].cam_from_world.rotation() * align->rigid.rotation().conjugate();
    error.worst_angle_deg = std::max(
        error.worst_angle_deg,
        testing::RotationAngleRad(solved_rotation, truth.cameras[c].cam_from_world.rotation()) *
            180.0 / kPi);
  }
  return error;
}

RigSolveOptions QuietOptions() {
  RigSolveOptions options;
  options.threads = 2;
  return options;
}

TEST(RigCalibration, SixCameraWandWaveMatchesTruth) {
  const WandData data = MakeWandData({});
  auto result =
      CalibrateRigFromWand(Unposed(data.truth), data.observations, data.wand, QuietOptions());
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  const RigError error = CompareRigs(result->rig, data.truth, /*with_scale=*/false);
  EXPECT_LT(error.worst_centre_m, 0.001);
  EXPECT_LT(error.worst_angle_deg, 0.02);
  // RMS is per observation over both axes (OpenCV's convention): sqrt(2)
  // times the per-axis noise, less the few degrees of freedom solved.
  const double per_axis_rms = result->rms_reprojection_px / std::sqrt(2.0);
  EXPECT_NEAR(per_axis_rms, kNoisePx, 0.1 * kNoisePx);
  // The wand length spread and the ray error of free triangulation are set
  // by the detection noise (0.1 px is about 0.7 mm at 5 m for these
  // wide-angle cameras): the solved rig must do as well as the true rig on
  // the same detections.
  const PropFigures floor = MeasurePropFigures(data.truth, data.observations, &data.wand);
  ASSERT_TRUE(result->wand_length_std_mm.has_value());
  ASSERT_TRUE(floor.wand_length_std_mm.has_value());
  EXPECT_LT(*result->wand_length_std_mm, 1.03 * *floor.wand_length_std_mm);
  EXPECT_NEAR(*result->wand_length_mean_mm, 500.0, 0.1);
  EXPECT_EQ(*result->wand_length_nominal_mm, 500.0);
  EXPECT_GT(result->mean_ray_error_mm, 0.0);
  EXPECT_LT(result->mean_ray_error_mm, 1.03 * floor.mean_ray_error_mm);
  EXPECT_EQ(result->grade, GradeCalibration(result->mean_ray_error_mm, result->wand_length_std_mm));
  EXPECT_EQ(result->termination, Termination::kConverged);
  const std::string brief = result->BriefReport();
  EXPECT_THAT(brief, ::testing::HasSubstr("(converged)"));
  EXPECT_THAT(brief,
              ::testing::HasSubstr("grade " + std::string(CalibrationGradeName(result->grade))));
  EXPECT_EQ(brief.find('\n'), std::string::npos);
  EXPECT_TRUE(result->metric);
  EXPECT_GT(result->iterations, 0);
  ASSERT_EQ(result->cameras.size(), 6u);
  for (const auto& camera : result->cameras) {
    EXPECT_GT(camera.frames, 100) << camera.id.str();
    EXPECT_NEAR(camera.rms_reprojection_px / std::sqrt(2.0), kNoisePx, 0.15 * kNoisePx)
        << camera.id.str();
    EXPECT_GT(camera.coverage_fraction, 0.1) << camera.id.str();
  }
  EXPECT_EQ(result->rig.provenance.at("scale"), "wand");
  EXPECT_EQ(result->rig.quality.count("rms_reprojection_px"), 1u);
  // Gauge: the first camera is the world frame.
  EXPECT_LT(result->rig.cameras[0].cam_from_world.translation_m().norm(), 1e-12);
}

TEST(RigCalibration, OutliersAndASparseCameraAreHandled) {
  WandDataOptions options;
  options.outlier_fraction = 0.05;
  options.sparse_camera = 3;
  options.sparse_fraction = 0.05;  // about 60 frames
  const WandData data = MakeWandData(options);
  auto result =
      CalibrateRigFromWand(Unposed(data.truth), data.observations, data.wand, QuietOptions());
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  const RigError error = CompareRigs(result->rig, data.truth, /*with_scale=*/false);
  EXPECT_LT(error.worst_centre_m, 0.001);
  EXPECT_LT(error.worst_angle_deg, 0.02);
  std::int64_t displaced = 0;
  std::int64_t caught = 0;
  std::int64_t good = 0;
  std::int64_t good_flagged = 0;
  for (std::size_t i = 0; i < data.observations.size(); ++i) {
    if (data.displaced[i]) {
      ++displaced;
      caught += result->outlier[i] ? 1 : 0;
    } else {
      ++good;
      good_flagged += result->outlier[i] ? 1 : 0;
    }
  }
  ASSERT_GT(displaced, 100);
  EXPECT_GT(static_cast<double>(caught), 0.97 * static_cast<double>(displaced));
  EXPECT_LT(static_cast<double>(good_flagged), 0.002 * static_cast<double>(good));
  EXPECT_NEAR(result->rms_reprojection_px / std::sqrt(2.0), kNoisePx, 0.1 * kNoisePx);
  EXPECT_LT(result->cameras[3].frames, 120);
  EXPECT_GT(result->cameras[3].outliers, 0);
}

TEST(RigCalibration, SingleMarkerModeMatchesTruthUpToSimilarity) {
  WandDataOptions options;
  options.single_marker = 0;
  options.duration_s = 30.0;
  const WandData data = MakeWandData(options);
  auto result = CalibrateRigFromPoints(Unposed(data.truth), data.observations, QuietOptions());
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  EXPECT_FALSE(result->metric);
  EXPECT_EQ(result->rig.provenance.at("scale"), "unknown");
  const RigError error = CompareRigs(result->rig, data.truth, /*with_scale=*/true);
  EXPECT_LT(error.worst_centre_m, 0.001);
  EXPECT_LT(error.worst_angle_deg, 0.02);
  // A free point per frame takes 3 of its few residuals: the RMS expected is
  // the noise times sqrt((n - p) / n), n residuals, p parameters.
  std::int64_t inliers = 0;
  for (const auto& camera : result->cameras) inliers += camera.inliers;
  const double n = 2.0 * static_cast<double>(inliers);
  const double p = 3.0 * static_cast<double>(result->frames_used) + 6.0 * 5.0 - 1.0;
  EXPECT_NEAR(result->rms_reprojection_px / std::sqrt(2.0), kNoisePx * std::sqrt((n - p) / n),
              0.05 * kNoisePx);
}

TEST(RigCalibration, SingleMarkerModeTakesScaleFromACameraDistance) {
  WandDataOptions options;
  options.single_marker = 0;
  const WandData data = MakeWandData(options);
  RigSolveOptions solve = QuietOptions();
  solve.scale_cameras = std::make_pair(0, 3);
  solve.scale_distance_m = (data.truth.cameras[0].cam_from_world.Inverse().translation_m() -
                            data.truth.cameras[3].cam_from_world.Inverse().translation_m())
                               .norm();
  auto result = CalibrateRigFromPoints(Unposed(data.truth), data.observations, solve);
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  EXPECT_TRUE(result->metric);
  const RigError error = CompareRigs(result->rig, data.truth, /*with_scale=*/false);
  EXPECT_LT(error.worst_centre_m, 0.002);
}

TEST(RigCalibration, RefinesIntrinsicsFromAPerturbedStart) {
  WandDataOptions data_options;
  data_options.duration_s = 12.0;
  const WandData data = MakeWandData(data_options);
  std::vector<RigCamera> cameras = Unposed(data.truth);
  for (RigCamera& camera : cameras) {
    PinholeIntrinsics k = camera.model.intrinsics();
    k.fx_px *= 1.01;
    k.fy_px *= 0.99;
    k.cx_px += 4.0;
    camera.model = CameraModel(camera.model.width_px(), camera.model.height_px(), k,
                               camera.model.distortion());
  }
  RigSolveOptions options = QuietOptions();
  options.refine_intrinsics = true;
  auto result = CalibrateRigFromWand(cameras, data.observations, data.wand, options);
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  for (std::size_t c = 0; c < cameras.size(); ++c) {
    const PinholeIntrinsics& solved = result->rig.cameras[c].model.intrinsics();
    const PinholeIntrinsics& truth = data.truth.cameras[c].model.intrinsics();
    EXPECT_NEAR(solved.fx_px / truth.fx_px, 1.0, 0.002) << c;
    EXPECT_NEAR(solved.fy_px / truth.fy_px, 1.0, 0.002) << c;
    EXPECT_NEAR(solved.cx_px, truth.cx_px, 1.0) << c;
  }
  EXPECT_NEAR(result->rms_reprojection_px / std::sqrt(2.0), kNoisePx, 0.1 * kNoisePx);
  EXPECT_EQ(result->rig.provenance.at("intrinsics"), "refined");
}

TEST(RigCalibration, ACameraThatNeverSeesTheWandIsNamed) {
  WandDataOptions options;
  options.blind_camera = 4;
  options.duration_s = 8.0;
  const WandData data = MakeWandData(options);
  auto result =
      CalibrateRigFromWand(Unposed(data.truth), data.observations, data.wand, QuietOptions());
  ASSERT_FALSE(result.ok());
  EXPECT_NE(result.status().message().find("camera sim-4: never saw the wand"), std::string::npos)
      << result.status().ToString();
}

TEST(RigCalibration, ACameraWithTooFewFramesIsNamed) {
  WandDataOptions options;
  options.sparse_camera = 2;
  options.sparse_fraction = 0.01;
  options.duration_s = 8.0;
  const WandData data = MakeWandData(options);
  auto result =
      CalibrateRigFromWand(Unposed(data.truth), data.observations, data.wand, QuietOptions());
  ASSERT_FALSE(result.ok());
  EXPECT_NE(result.status().message().find("camera sim-2:"), std::string::npos)
      << result.status().ToString();
  EXPECT_NE(result.status().message().find("at least 20 needed"), std::string::npos);
}

TEST(RigCalibration, WrongWandLengthsAreReported) {
  WandDataOptions options;
  options.duration_s = 8.0;
  WandData data = MakeWandData(options);
  data.wand.marker_positions_m = {0.0, 0.25, 0.55};  // the real wand: 0.20, 0.50
  auto result =
      CalibrateRigFromWand(Unposed(data.truth), data.observations, data.wand, QuietOptions());
  ASSERT_FALSE(result.ok());
  EXPECT_NE(result.status().message().find("does not fit the wand file"), std::string::npos)
      << result.status().ToString();
}

TEST(RigCalibration, ACameraOutOfSyncIsDetected) {
  WandDataOptions options;
  options.duration_s = 8.0;
  WandData data = MakeWandData(options);
  for (MarkerObservation& o : data.observations) {
    if (o.camera == 2) o.frame += 1;  // camera 2 numbers its frames one late
  }
  auto result =
      CalibrateRigFromWand(Unposed(data.truth), data.observations, data.wand, QuietOptions());
  ASSERT_FALSE(result.ok());
  EXPECT_NE(result.status().message().find("out of sync"), std::string::npos)
      << result.status().ToString();
  EXPECT_NE(result.status().message().find("sim-2"), std::string::npos)
      << result.status().ToString();
}

TEST(RigCalibration, WrongIntrinsicsDoNotGiveARig) {
  WandDataOptions options;
  options.duration_s = 4.0;
  const WandData data = MakeWandData(options);
  std::vector<RigCamera> cameras = Unposed(data.truth);
  for (RigCamera& camera : cameras) {
    PinholeIntrinsics k = camera.model.intrinsics();
    k.fx_px *= 1.5;  // the wrong lens for every camera, and not refined
    k.fy_px *= 1.5;
    camera.model = CameraModel(camera.model.width_px(), camera.model.height_px(), k,
                               camera.model.distortion());
  }
  auto result = CalibrateRigFromWand(cameras, data.observations, data.wand, QuietOptions());
  ASSERT_FALSE(result.ok());
  EXPECT_NE(result.status().message().find("did not converge to a consistent rig"),
            std::string::npos)
      << result.status().ToString();
}

TEST(RigCalibration, BadInputIsRefused) {
  WandDataOptions options;
  options.duration_s = 4.0;
  WandData data = MakeWandData(options);
  const std::vector<RigCamera> cameras = Unposed(data.truth);
  // One camera only.
  EXPECT_FALSE(
      CalibrateRigFromWand(std::span(cameras).first(1), data.observations, data.wand).ok());
  // A camera index outside the rig.
  auto bad = data.observations;
  bad[5].camera = 9;
  auto result = CalibrateRigFromWand(cameras, bad, data.wand);
  ASSERT_FALSE(result.ok());
  EXPECT_NE(result.status().message().find("camera index 9"), std::string::npos);
  // A marker the wand does not have.
  bad = data.observations;
  bad[5].marker = 3;
  EXPECT_FALSE(CalibrateRigFromWand(cameras, bad, data.wand).ok());
  // A non-finite pixel.
  bad = data.observations;
  bad[5].pixel_px.x() = std::nan("");
  EXPECT_FALSE(CalibrateRigFromWand(cameras, bad, data.wand).ok());
  // Inconsistent options.
  RigSolveOptions solve;
  solve.lens_groups = {0, 0};
  EXPECT_FALSE(CalibrateRigFromWand(cameras, data.observations, data.wand, solve).ok());
}

// A frame seen by two cameras only whose markers triangulate behind one of
// them (as a wrong identification can): Ceres cannot evaluate those
// observations at its starting point and gives up on the whole problem
// unless they are left out of the first round.
TEST(RigCalibration, ATargetBehindACameraAtTheStartIsLeftOut) {
  WandDataOptions options;
  options.duration_s = 4.0;
  WandData data = MakeWandData(options);
  constexpr std::int64_t kFrame = 100;
  std::vector<MarkerObservation> observations;
  for (const MarkerObservation& o : data.observations) {
    if (o.frame != kFrame) observations.push_back(o);
  }
  const std::size_t injected = observations.size();
  // Points half a metre behind camera b along a wand-like line, seen by
  // camera a where they are; camera b's pixels are those of the points
  // mirrored through its centre, so both cameras' rays meet behind b.
  bool found = false;
  const int n = static_cast<int>(data.truth.cameras.size());
  for (int b = 0; b < n && !found; ++b) {
    const RigCamera& cam_b = data.truth.cameras[static_cast<std::size_t>(b)];
    const RigidTransform world_from_b = cam_b.cam_from_world.Inverse();
    const Eigen::Vector3d centre_b = world_from_b.translation_m();
    std::vector<Eigen::Vector3d> points;
    for (double x : data.wand.marker_positions_m) {
      points.push_back(world_from_b * Eigen::Vector3d(x - 0.25, 0.0, -0.5));
    }
    for (int a = 0; a < n && !found; ++a) {
      if (a == b) continue;
      const RigCamera& cam_a = data.truth.cameras[static_cast<std::size_t>(a)];
      std::vector<MarkerObservation> extra;
      for (int m = 0; m < static_cast<int>(points.size()); ++m) {
        const Eigen::Vector3d& p = points[static_cast<std::size_t>(m)];
        const auto in_a = cam_a.model.Project(cam_a.cam_from_world * p);
        const auto in_b = cam_b.model.Project(cam_b.cam_from_world * (2.0 * centre_b - p));
        if (!in_a || !cam_a.model.InImage(*in_a) || !in_b || !cam_b.model.InImage(*in_b)) break;
        extra.push_back({kFrame, a, m, *in_a});
        extra.push_back({kFrame, b, m, *in_b});
      }
      if (extra.size() != 2 * points.size()) continue;
      observations.insert(observations.end(), extra.begin(), extra.end());
      found = true;
    }
  }
  ASSERT_TRUE(found);
  auto result = CalibrateRigFromWand(Unposed(data.truth), observations, data.wand, QuietOptions());
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  const RigError error = CompareRigs(result->rig, data.truth, /*with_scale=*/false);
  EXPECT_LT(error.worst_centre_m, 0.002);  // a short take
  for (std::size_t i = injected; i < observations.size(); ++i) {
    EXPECT_TRUE(result->outlier[i] || !result->residual_px[i].allFinite()) << i;
  }
}

TEST(RigCalibration, ProgressIsReported) {
  WandDataOptions options;
  options.duration_s = 8.0;
  const WandData data = MakeWandData(options);
  RigSolveOptions solve = QuietOptions();
  int iterations = 0;
  int rounds_done = 0;
  solve.progress = [&](const SolveProgress& p) {
    if (p.stage == "solve") ++iterations;
    if (p.stage == "round done") ++rounds_done;
  };
  auto result = CalibrateRigFromWand(Unposed(data.truth), data.observations, data.wand, solve);
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  EXPECT_GT(iterations, 3);
  EXPECT_EQ(rounds_done, result->rounds);
}

TEST(RigCalibrationDeathTest, PropFiguresRefuseUseFlagsOfAnotherLength) {
  WandDataOptions options;
  options.duration_s = 1.0;
  const WandData data = MakeWandData(options);
  const bool use[2] = {true, true};  // read past its end before
  EXPECT_DEATH(MeasurePropFigures(data.truth, data.observations, &data.wand, use),
               "2 use flags for");
}

TEST(RigCalibration, GradeFollowsRayErrorAndWandSpread) {
  EXPECT_EQ(GradeCalibration(0.1, 0.1), CalibrationGrade::kExceptional);
  EXPECT_EQ(GradeCalibration(0.1, 0.5), CalibrationGrade::kExcellent);
  EXPECT_EQ(GradeCalibration(0.8, std::nullopt), CalibrationGrade::kGreat);
  EXPECT_EQ(GradeCalibration(1.2, 0.2), CalibrationGrade::kGood);
  EXPECT_EQ(GradeCalibration(2.0, 0.2), CalibrationGrade::kFair);
  EXPECT_EQ(GradeCalibration(5.0, 0.2), CalibrationGrade::kPoor);
  EXPECT_EQ(GradeCalibration(std::nan(""), std::nullopt), CalibrationGrade::kPoor);
}

TEST(RigCalibration, SingleMarkerObservationsKeepLoneBlobsOnly) {
  std::vector<BlobFrame> frames(2);
  frames[0].frame = 10;
  frames[0].views = {{0, {Eigen::Vector2d(1, 2)}},
                     {1, {Eigen::Vector2d(3, 4), Eigen::Vector2d(5, 6)}}};
  frames[1].frame = 11;
  frames[1].views = {{1, {Eigen::Vector2d(7, 8)}}, {2, {}}};
  const auto observations = SingleMarkerObservations(frames);
  ASSERT_EQ(observations.size(), 2u);
  EXPECT_EQ(observations[0].frame, 10);
  EXPECT_EQ(observations[0].camera, 0);
  EXPECT_EQ(observations[1].frame, 11);
  EXPECT_EQ(observations[1].camera, 1);
  EXPECT_EQ(observations[1].pixel_px, Eigen::Vector2d(7, 8));
}

// Several messages say the option in words ("outlier thresholds", "scale
// cameras") rather than by its field name; the test holds them to that.
TEST(RigCalibration, ValidateRigSolveOptionsNamesTheInvalidField) {
  using Spoil = testing::SpoiledField<RigSolveOptions>;
  static constexpr int kCameras = 3;
  const auto validate = [](const RigSolveOptions& o) {
    return ValidateRigSolveOptions(o, kCameras);
  };
  RigSolveOptions scaled;
  scaled.scale_cameras = std::make_pair(0, 2);
  scaled.scale_distance_m = 1.5;
  testing::ExpectErrorsNameFields(
      scaled, validate,
      {
          Spoil{"lens_groups",
                [](RigSolveOptions& o) {
                  o.lens_groups = {0, 1};
                }},
          Spoil{"outlier thresholds",
                [](RigSolveOptions& o) {
                  o.round_thresholds_px = {4.0, 0.0};
                }},
          Spoil{"outlier thresholds",
                [](RigSolveOptions& o) {
                  o.round_thresholds_px = {std::numeric_limits<double>::quiet_NaN()};
                }},
          Spoil{"outlier_sigmas", [](RigSolveOptions& o) { o.outlier_sigmas = 0.0; }},
          Spoil{"robust_loss_px", [](RigSolveOptions& o) { o.robust_loss_px = -1.0; }},
          Spoil{"max_inlier_rms_px", [](RigSolveOptions& o) { o.max_inlier_rms_px = 0.0; }},
          Spoil{"max_iterations", [](RigSolveOptions& o) { o.max_iterations = 0; }},
          Spoil{"min_frames_per_camera", [](RigSolveOptions& o) { o.min_frames_per_camera = 0; }},
          Spoil{"scale cameras",
                [](RigSolveOptions& o) { o.scale_cameras = std::make_pair(1, 1); }},
          Spoil{"scale cameras",
                [](RigSolveOptions& o) { o.scale_cameras = std::make_pair(0, kCameras); }},
          Spoil{"scale distance", [](RigSolveOptions& o) { o.scale_distance_m = 0.0; }},
      });
}

}  // namespace
}  // namespace mocap::calib
