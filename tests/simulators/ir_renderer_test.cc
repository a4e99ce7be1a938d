#include "mocap/simulators/ir_renderer.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "mocap/core/euler.h"
#include "mocap/simulators/virtual_rig.h"

namespace mocap::simulators {
namespace {

using ::testing::HasSubstr;

// One camera at the world origin looking along +Z (cam_from_world = identity).
calib::Rig OneCameraRig(int width_px, int height_px, double focal_px,
                        const calib::Distortion& distortion = {}) {
  calib::Rig rig;
  calib::RigCamera camera;
  camera.id = CameraId("test-0");
  camera.model = calib::CameraModel(
      width_px, height_px, {focal_px, focal_px, 0.5 * (width_px - 1), 0.5 * (height_px - 1)},
      distortion);
  rig.cameras.push_back(camera);
  return rig;
}

// Noise-free, no motion blur, no strobes: images are exact.
RenderOptions ExactOptions() {
  RenderOptions options;
  options.noise.enabled = false;
  options.motion_blur_samples = 1;
  options.strobe_ring_radius_m = 0.0;
  return options;
}

SceneSnapshot Scene(std::vector<Eigen::Vector3d> markers, std::vector<Capsule> capsules = {}) {
  SceneSnapshot scene;
  scene.marker_in_world_m = std::move(markers);
  scene.capsules = std::move(capsules);
  return scene;
}

IrRenderer MakeRenderer(const calib::Rig& rig, const RenderOptions& options) {
  auto renderer = IrRenderer::Create(rig, options);
  if (!renderer.ok()) {
    ADD_FAILURE() << renderer.status();
    std::abort();
  }
  return std::move(renderer).value();
}

// Renders a still scene (every exposure sample = mid-exposure).
void RenderStill(const IrRenderer& renderer, const SceneSnapshot& scene, std::uint64_t seed,
                 IrImage& image, CameraFrameTruth& truth, int camera = 0) {
  const SceneSnapshot samples[] = {scene};
  renderer.Render(camera, scene, samples, seed, image, truth);
}

struct Moments {
  Eigen::Vector2d centroid_px = Eigen::Vector2d::Zero();
  double sum_dn = 0.0;
  double peak_dn = 0.0;
  double var_x_px2 = 0.0;  // second central moments
  double var_y_px2 = 0.0;
};

// Intensity-weighted moments of (value - background) over pixels within
// `radius_px` of `centre_px`.
Moments MeasureBlob(const IrImage& image, const Eigen::Vector2d& centre_px, double radius_px,
                    double background_dn) {
  Moments m;
  Eigen::Vector2d weighted = Eigen::Vector2d::Zero();
  double xx = 0.0;
  double yy = 0.0;
  const int x0 = std::max(0, static_cast<int>(std::floor(centre_px.x() - radius_px)));
  const int x1 =
      std::min(image.width_px - 1, static_cast<int>(std::ceil(centre_px.x() + radius_px)));
  const int y0 = std::max(0, static_cast<int>(std::floor(centre_px.y() - radius_px)));
  const int y1 =
      std::min(image.height_px - 1, static_cast<int>(std::ceil(centre_px.y() + radius_px)));
  for (int y = y0; y <= y1; ++y) {
    for (int x = x0; x <= x1; ++x) {
      if (Eigen::Vector2d(x - centre_px.x(), y - centre_px.y()).norm() > radius_px) continue;
      const double v = image.At(x, y) - background_dn;
      m.sum_dn += v;
      m.peak_dn = std::max(m.peak_dn, v);
      weighted += v * Eigen::Vector2d(x, y);
      xx += v * x * x;
      yy += v * y * y;
    }
  }
  m.centroid_px = weighted / m.sum_dn;
  m.var_x_px2 = xx / m.sum_dn - m.centroid_px.x() * m.centroid_px.x();
  m.var_y_px2 = yy / m.sum_dn - m.centroid_px.y() * m.centroid_px.y();
  return m;
}

// A lens with visible barrel distortion and decentring.
calib::Distortion TestLens() {
  calib::Distortion d;
  d.k1 = -0.25;
  d.k2 = 0.08;
  d.p1 = 0.002;
  d.p2 = -0.0015;
  return d;
}

// Places `count` markers at random sub-pixel positions on a grid of cells
// (so blobs do not touch) at depths in [depth_min, depth_max], with
// diameters giving apparent radii in [radius_min, radius_max] px.
void RandomMarkers(std::mt19937& rng, const calib::CameraModel& model, int count, double depth_min,
                   double depth_max, double radius_min_px, double radius_max_px,
                   std::vector<Eigen::Vector3d>& markers, std::vector<double>& diameters_m) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const int cells_x = 4;
  const double cell_w = model.width_px() / double(cells_x);
  const double cell_h = model.height_px() / std::ceil(count / double(cells_x));
  markers.clear();
  diameters_m.clear();
  for (int i = 0; i < count; ++i) {
    const Eigen::Vector2d pixel((i % cells_x + 0.3 + 0.4 * unit(rng)) * cell_w,
                                (i / cells_x + 0.3 + 0.4 * unit(rng)) * cell_h);
    const auto ray = model.RayInCam(pixel);
    ASSERT_TRUE(ray.has_value());
    const double depth = depth_min + (depth_max - depth_min) * unit(rng);
    markers.push_back(*ray * (depth / ray->z()));
    const double radius_px = radius_min_px + (radius_max_px - radius_min_px) * unit(rng);
    diameters_m.push_back(2.0 * radius_px * depth / model.intrinsics().fx_px);
  }
}

TEST(IrRendererTest, NoiseFreeCentroidMatchesDistortedProjection) {
  const calib::Rig rig = OneCameraRig(320, 256, 300.0, TestLens());
  const calib::CameraModel& model = rig.cameras[0].model;
  std::mt19937 rng(7);
  IrImage image;
  CameraFrameTruth truth;
  int checked = 0;
  double worst_px = 0.0;
  for (int trial = 0; trial < 12; ++trial) {
    std::vector<Eigen::Vector3d> markers;
    RenderOptions options = ExactOptions();
    RandomMarkers(rng, model, 12, 2.0, 2.5, 2.0, 4.5, markers, options.marker_diameters_m);
    options.brightness_at_1m_dn = 500.0;  // peaks 80-125 DN: unsaturated
    const IrRenderer renderer = MakeRenderer(rig, options);
    RenderStill(renderer, Scene(markers), trial, image, truth);
    ASSERT_EQ(truth.markers.size(), markers.size());
    for (const MarkerTruth2d& t : truth.markers) {
      const Eigen::Vector3d& marker = markers[static_cast<std::size_t>(t.marker)];
      // Truth is the distorted projection of the centre.
      const auto expected = model.Project(marker);
      ASSERT_TRUE(expected.has_value());
      EXPECT_LT((t.centre_px - *expected).norm(), 1e-9);
      EXPECT_NEAR(t.depth_m, marker.z(), 1e-12);
      ASSERT_GE(t.radius_px, 1.8);  // barrel distortion shrinks blobs a little at the edges
      const Moments m = MeasureBlob(image, t.centre_px, t.radius_px + 4.0, 2.0);
      const double error_px = (m.centroid_px - t.centre_px).norm();
      worst_px = std::max(worst_px, error_px);
      EXPECT_LT(error_px, 0.02) << "marker at " << t.centre_px.transpose() << " radius "
                                << t.radius_px;
      ++checked;
    }
  }
  EXPECT_EQ(checked, 144);
  RecordProperty("worst_centroid_error_px", std::to_string(worst_px));
}

TEST(IrRendererTest, NoiseFreeCentroidHoldsForSharpAndWidePsf) {
  // Sharp PSFs switch to supersampling; a wide one spreads the blob.
  const calib::Rig rig = OneCameraRig(320, 256, 300.0, TestLens());
  std::mt19937 rng(11);
  IrImage image;
  CameraFrameTruth truth;
  for (const double sigma_px : {0.1, 0.3, 1.5}) {
    std::vector<Eigen::Vector3d> markers;
    RenderOptions options = ExactOptions();
    options.psf_sigma_px = sigma_px;
    options.format = PixelFormat::kY16;  // fine quantisation
    options.brightness_at_1m_dn = 500.0;
    RandomMarkers(rng, rig.cameras[0].model, 12, 2.0, 2.5, 2.0, 4.0, markers,
                  options.marker_diameters_m);
    const IrRenderer renderer = MakeRenderer(rig, options);
    RenderStill(renderer, Scene(markers), 1, image, truth);
    ASSERT_EQ(truth.markers.size(), markers.size());
    for (const MarkerTruth2d& t : truth.markers) {
      const Moments m = MeasureBlob(image, t.centre_px, t.radius_px + 5.0 * sigma_px + 2.0, 512.0);
      EXPECT_LT((m.centroid_px - t.centre_px).norm(), 0.02) << "sigma " << sigma_px;
    }
  }
}

TEST(IrRendererTest, NoisyCentroidWithinATenthOfAPixel) {
  const calib::Rig rig = OneCameraRig(320, 256, 300.0, TestLens());
  std::mt19937 rng(3);
  IrImage image;
  CameraFrameTruth truth;
  for (int trial = 0; trial < 6; ++trial) {
    std::vector<Eigen::Vector3d> markers;
    RenderOptions options;  // default noise
    options.motion_blur_samples = 1;
    options.strobe_ring_radius_m = 0.0;
    RandomMarkers(rng, rig.cameras[0].model, 12, 2.5, 3.0, 3.0, 5.0, markers,
                  options.marker_diameters_m);
    options.brightness_at_1m_dn = 1500.0;  // peaks 165-240 DN
    const IrRenderer renderer = MakeRenderer(rig, options);
    RenderStill(renderer, Scene(markers), 100 + trial, image, truth);
    ASSERT_EQ(truth.markers.size(), markers.size());
    for (const MarkerTruth2d& t : truth.markers) {
      const Moments m =
          MeasureBlob(image, t.centre_px, t.radius_px + 3.0, options.noise.black_level_dn);
      EXPECT_LT((m.centroid_px - t.centre_px).norm(), 0.1);
    }
  }
}

TEST(IrRendererTest, ApparentRadiusAndFluxFollowTheGeometry) {
  const double f_px = 400.0;
  const calib::Rig rig = OneCameraRig(320, 256, f_px);
  RenderOptions options = ExactOptions();
  options.format = PixelFormat::kY16;
  options.brightness_at_1m_dn = 200.0;
  options.marker_diameter_m = 0.04;
  const IrRenderer renderer = MakeRenderer(rig, options);
  IrImage image;
  CameraFrameTruth truth;
  // On the axis the disc radius is f tan(asin(r / d)).
  const double d = 2.0;
  RenderStill(renderer, Scene({{0.0, 0.0, d}}), 1, image, truth);
  ASSERT_EQ(truth.markers.size(), 1u);
  EXPECT_NEAR(truth.markers[0].radius_px, f_px * std::tan(std::asin(0.02 / d)), 1e-9);
  // Off axis the silhouette grows (perspective), by 1/cos^1.5 of the angle
  // for the equal-area circle of a pinhole.
  const Eigen::Vector3d off_axis(0.6, 0.0, d);
  CameraFrameTruth off_truth;
  renderer.ComputeTruth(0, Scene({off_axis}), off_truth);
  ASSERT_EQ(off_truth.markers.size(), 1u);
  const double cos_angle = d / off_axis.norm();
  EXPECT_NEAR(off_truth.markers[0].radius_px,
              f_px * 0.02 / off_axis.norm() / std::pow(cos_angle, 1.5), 0.01);
  // The blob carries the flux of a disc of the configured peak brightness.
  const Moments m =
      MeasureBlob(image, truth.markers[0].centre_px, truth.markers[0].radius_px + 5.0, 512.0);
  const double amplitude_dn = 200.0 * 256.0 / (d * d);
  const double radius_px = truth.markers[0].radius_px;
  EXPECT_NEAR(m.sum_dn / (amplitude_dn * kPi * radius_px * radius_px), 1.0, 0.01);
  // Keeping the flux exact lowers the plateau by about sigma^2 / R^2.
  EXPECT_GT(m.peak_dn / amplitude_dn, 0.95);
  EXPECT_LT(m.peak_dn / amplitude_dn, 1.0);
}

TEST(IrRendererTest, CapsuleBetweenCameraAndMarkerHidesIt) {
  const calib::Rig rig = OneCameraRig(320, 256, 400.0);
  RenderOptions options = ExactOptions();
  options.marker_diameter_m = 0.03;
  const IrRenderer renderer = MakeRenderer(rig, options);
  const Eigen::Vector3d marker(0.0, 0.0, 3.0);
  const Eigen::Vector2d centre(159.5, 127.5);
  IrImage image;
  CameraFrameTruth truth;
  // An arm across the line of sight at 1.5 m.
  Capsule arm{{-0.5, 0.0, 1.5}, {0.5, 0.0, 1.5}, 0.05};
  RenderStill(renderer, Scene({marker}, {arm}), 1, image, truth);
  EXPECT_TRUE(truth.markers.empty());
  const Moments hidden = MeasureBlob(image, centre, 8.0, 2.0);
  EXPECT_EQ(hidden.sum_dn, 0.0);
  EXPECT_EQ(hidden.peak_dn, 0.0);
  // Moved 20 cm down it no longer blocks.
  arm.a_in_world_m.y() = arm.b_in_world_m.y() = 0.2;
  RenderStill(renderer, Scene({marker}, {arm}), 1, image, truth);
  ASSERT_EQ(truth.markers.size(), 1u);
  EXPECT_GT(MeasureBlob(image, centre, 8.0, 2.0).peak_dn, 50.0);
  // A capsule behind the marker does not hide it either.
  const Capsule behind{{-0.5, 0.0, 3.5}, {0.5, 0.0, 3.5}, 0.1};
  renderer.ComputeTruth(0, Scene({marker}, {behind}), truth);
  EXPECT_EQ(truth.markers.size(), 1u);
}

TEST(IrRendererTest, NearerMarkerOnTheSameRayHidesTheFartherOne) {
  const calib::Rig rig = OneCameraRig(320, 256, 400.0);
  RenderOptions options = ExactOptions();
  options.marker_diameter_m = 0.02;
  const IrRenderer renderer = MakeRenderer(rig, options);
  CameraFrameTruth truth;
  renderer.ComputeTruth(0, Scene({{0.0, 0.0, 3.0}, {0.0, 0.0, 2.0}}), truth);
  ASSERT_EQ(truth.markers.size(), 1u);
  EXPECT_EQ(truth.markers[0].marker, 1);
  // Off the ray by more than its radius, the nearer marker hides nothing.
  renderer.ComputeTruth(0, Scene({{0.0, 0.0, 3.0}, {0.03, 0.0, 2.0}}), truth);
  EXPECT_EQ(truth.markers.size(), 2u);
}

TEST(IrRendererTest, MarkersBehindOutsideOrMissingAreAbsent) {
  const calib::Rig rig = OneCameraRig(320, 256, 400.0);
  const IrRenderer renderer = MakeRenderer(rig, ExactOptions());
  IrImage image;
  CameraFrameTruth truth;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  RenderStill(
      renderer,
      Scene(
          {{0.0, 0.0, -3.0}, {3.0, 0.0, 3.0}, {nan, nan, nan}, {0.0, -2.0, 3.0}, {0.5, 0.2, 3.0}}),
      1, image, truth);
  ASSERT_EQ(truth.markers.size(), 1u);  // only the last one is in view
  EXPECT_EQ(truth.markers[0].marker, 4);
  // The image is background except around that marker.
  const Eigen::Vector2d seen = truth.markers[0].centre_px;
  int lit = 0;
  for (int y = 0; y < image.height_px; ++y) {
    for (int x = 0; x < image.width_px; ++x) {
      if (image.At(x, y) != 2) {
        ++lit;
        EXPECT_LT((Eigen::Vector2d(x, y) - seen).norm(), truth.markers[0].radius_px + 4.0);
      }
    }
  }
  EXPECT_GT(lit, 5);
}

TEST(IrRendererTest, BrightnessFallsWithTheSquareOfDistance) {
  const calib::Rig rig = OneCameraRig(320, 256, 400.0);
  RenderOptions options = ExactOptions();
  options.format = PixelFormat::kY16;  // unsaturated at both distances
  options.brightness_at_1m_dn = 200.0;
  options.marker_diameter_m = 0.1;  // 10 and 5 px: flat tops
  const IrRenderer renderer = MakeRenderer(rig, options);
  IrImage image;
  CameraFrameTruth truth;
  Moments at[2];
  for (int i = 0; i < 2; ++i) {
    RenderStill(renderer, Scene({{0.0, 0.0, 2.0 * (i + 1)}}), 1, image, truth);
    ASSERT_EQ(truth.markers.size(), 1u);
    at[i] = MeasureBlob(image, truth.markers[0].centre_px, truth.markers[0].radius_px + 5.0, 512.0);
    EXPECT_LT(at[i].peak_dn + 512.0, 65535.0);
  }
  // Twice as far: a quarter of the surface brightness on a quarter of the area.
  EXPECT_NEAR(at[0].peak_dn / at[1].peak_dn, 4.0, 0.15);
  EXPECT_NEAR(at[0].sum_dn / at[1].sum_dn, 16.0, 0.3);
}

TEST(IrRendererTest, SaturatesAtTheFormatMaximum) {
  const calib::Rig rig = OneCameraRig(160, 128, 200.0);
  for (const auto& [format, max_dn] :
       {std::pair{PixelFormat::kGrey8, 255}, std::pair{PixelFormat::kY10, 1023},
        std::pair{PixelFormat::kY16, 65535}}) {
    RenderOptions options;  // default brightness: 2400 DN at 1 m saturates
    options.format = format;
    options.brightness_at_1m_dn = 100000.0;
    options.marker_diameter_m = 0.05;
    options.strobe_ring_radius_m = 0.0;
    const IrRenderer renderer = MakeRenderer(rig, options);
    IrImage image;
    CameraFrameTruth truth;
    RenderStill(renderer, Scene({{0.0, 0.0, 1.0}}), 1, image, truth);
    int saturated = 0;
    int highest = 0;
    for (int y = 0; y < image.height_px; ++y) {
      for (int x = 0; x < image.width_px; ++x) {
        highest = std::max(highest, image.At(x, y));
        saturated += image.At(x, y) == max_dn;
      }
    }
    EXPECT_EQ(highest, max_dn);
    // A 5 px disc, well inside the edge, is all at the maximum.
    EXPECT_GT(saturated, 60) << BitsPerPixel(format) << " bit";
  }
}

TEST(IrRendererTest, MotionBlurElongatesAlongTheMotion) {
  const calib::Rig rig = OneCameraRig(320, 256, 400.0);
  RenderOptions options = ExactOptions();
  options.format = PixelFormat::kY16;
  options.brightness_at_1m_dn = 200.0;
  options.marker_diameter_m = 0.03;  // 2 px radius at 3 m
  options.motion_blur_samples = 8;
  const IrRenderer renderer = MakeRenderer(rig, options);
  const Eigen::Vector3d mid(0.1, -0.05, 3.0);
  IrImage image;
  CameraFrameTruth truth;
  std::vector<SceneSnapshot> samples(8);
  double previous_var_x = 0.0;
  double still_var_y = 0.0;
  // Sweeps of 0, 1.5 and 3 cm along x during the exposure (0, 2 and 4 px).
  for (const double sweep_m : {0.0, 0.015, 0.03}) {
    for (int k = 0; k < 8; ++k) {
      samples[static_cast<std::size_t>(k)] =
          Scene({mid + Eigen::Vector3d(sweep_m * ((k + 0.5) / 8.0 - 0.5), 0.0, 0.0)});
    }
    renderer.Render(0, Scene({mid}), samples, 1, image, truth);
    ASSERT_EQ(truth.markers.size(), 1u);
    const Moments m = MeasureBlob(image, truth.markers[0].centre_px, 10.0, 512.0);
    EXPECT_LT((m.centroid_px - truth.markers[0].centre_px).norm(), 0.02) << sweep_m;
    EXPECT_GT(m.var_x_px2, previous_var_x + (sweep_m > 0.0 ? 0.3 : 0.0)) << sweep_m;
    if (sweep_m == 0.0) {
      still_var_y = m.var_y_px2;
      EXPECT_NEAR(m.var_x_px2, m.var_y_px2, 0.01);
    } else {
      EXPECT_NEAR(m.var_y_px2, still_var_y, 0.01);  // across the motion: unchanged
      // Along it: the disc's variance plus that of the sweep's 8 samples,
      // (L^2 / 12) (1 - 1/64) for a sweep of L px.
      const double sweep_px = sweep_m * 400.0 / 3.0;
      EXPECT_NEAR(m.var_x_px2 - still_var_y, sweep_px * sweep_px / 12.0 * (1.0 - 1.0 / 64.0), 0.02);
    }
    previous_var_x = m.var_x_px2;
  }
}

TEST(IrRendererTest, SameSeedSameImageOtherSeedOtherNoise) {
  const calib::Rig rig = OneCameraRig(256, 192, 300.0);
  RenderOptions options;
  options.marker_diameter_m = 0.03;
  const IrRenderer renderer = MakeRenderer(rig, options);
  const SceneSnapshot scene = Scene({{0.0, 0.0, 2.5}, {0.3, 0.1, 3.0}});
  IrImage a, b, c;
  CameraFrameTruth ta, tb, tc;
  RenderStill(renderer, scene, 42, a, ta);
  RenderStill(renderer, scene, 43, b, tb);
  const std::uint8_t* storage = a.data.data();
  RenderStill(renderer, scene, 42, a, ta);  // again, after another frame
  EXPECT_EQ(a.data.data(), storage);        // storage reused
  const IrRenderer copy = MakeRenderer(rig, options);
  RenderStill(copy, scene, 42, c, tc);  // a second renderer, same options
  EXPECT_EQ(a.data, c.data);
  ASSERT_EQ(a.data.size(), b.data.size());
  int differing = 0;
  for (std::size_t i = 0; i < a.data.size(); ++i) differing += a.data[i] != b.data[i];
  EXPECT_GT(differing, static_cast<int>(a.data.size() / 3));
  // Two cameras of one size share a noise field but not their frames.
  calib::Rig pair = rig;
  pair.cameras.push_back(rig.cameras[0]);
  pair.cameras[1].id = CameraId("test-1");
  const IrRenderer two = MakeRenderer(pair, options);
  IrImage first, second;
  RenderStill(two, scene, 42, first, ta, 0);
  RenderStill(two, scene, 42, second, tb, 1);
  int differing_cameras = 0;
  for (std::size_t i = 0; i < first.data.size(); ++i) {
    differing_cameras += first.data[i] != second.data[i];
  }
  EXPECT_GT(differing_cameras, static_cast<int>(first.data.size() / 3));
  // No row repeats the one above it.
  for (int y = 1; y < a.height_px; ++y) {
    const auto row = a.data.begin() + static_cast<std::ptrdiff_t>(y) * a.stride_bytes();
    EXPECT_FALSE(std::equal(row, row + a.stride_bytes(), row - a.stride_bytes())) << y;
  }
  // Truth does not depend on the noise.
  ASSERT_EQ(ta.markers.size(), 2u);
  ASSERT_EQ(tb.markers.size(), 2u);
  EXPECT_EQ(ta.markers[1].centre_px, tb.markers[1].centre_px);
  // The background is the configured dark frame: black level and read noise
  // (plus rounding's 1/12 DN^2).
  double sum = 0.0;
  double sum2 = 0.0;
  int n = 0;
  for (int y = 0; y < 40; ++y) {
    for (int x = 0; x < a.width_px; ++x) {
      const double v = a.At(x, y);
      sum += v;
      sum2 += v * v;
      ++n;
    }
  }
  const double mean = sum / n;
  EXPECT_NEAR(mean, options.noise.black_level_dn, 0.05);
  EXPECT_NEAR(std::sqrt(sum2 / n - mean * mean),
              std::sqrt(options.noise.read_noise_dn * options.noise.read_noise_dn + 1.0 / 12.0),
              0.05);
}

TEST(IrRendererTest, ShotNoiseVarianceGrowsWithSignal) {
  const calib::Rig rig = OneCameraRig(64, 64, 400.0);
  RenderOptions options;
  options.strobe_ring_radius_m = 0.0;
  options.marker_diameter_m = 0.1;      // 10 px radius at 2 m: a flat top
  options.brightness_at_1m_dn = 400.0;  // 100 DN at 2 m
  const IrRenderer renderer = MakeRenderer(rig, options);
  const SceneSnapshot scene = Scene({{0.0, 0.0, 2.0}});
  IrImage image;
  CameraFrameTruth truth;
  double sum = 0.0;
  double sum2 = 0.0;
  const int frames = 400;
  for (int frame = 0; frame < frames; ++frame) {
    RenderStill(renderer, scene, static_cast<std::uint64_t>(frame), image, truth);
    const double v = image.At(32, 32);
    sum += v;
    sum2 += v * v;
  }
  const double mean = sum / frames;
  const double variance = sum2 / frames - mean * mean;
  const double signal_dn = 100.0;
  EXPECT_NEAR(mean, options.noise.black_level_dn + signal_dn, 1.0);
  const double expected = options.noise.read_noise_dn * options.noise.read_noise_dn +
                          options.noise.shot_noise_dn2_per_dn * signal_dn;
  EXPECT_NEAR(variance, expected, 0.2 * expected);
}

// Where the rig's other cameras should appear in camera `c`: in front of it,
// inside its image, and facing it.
std::vector<Eigen::Vector2d> ExpectedStrobes(const calib::Rig& rig, std::size_t c) {
  std::vector<Eigen::Vector2d> expected;
  const calib::RigCamera& camera = rig.cameras[c];
  const Eigen::Vector3d centre = camera.cam_from_world.Inverse().translation_m();
  for (std::size_t k = 0; k < rig.cameras.size(); ++k) {
    if (k == c) continue;
    const Eigen::Vector3d other = rig.cameras[k].cam_from_world.Inverse().translation_m();
    if ((rig.cameras[k].cam_from_world * centre).z() <= 0.0) continue;
    const auto pixel = camera.model.Project(camera.cam_from_world * other);
    if (pixel && camera.model.InImage(*pixel)) expected.push_back(*pixel);
  }
  return expected;
}

TEST(IrRendererTest, CamerasSeeTheStrobesOfTheCamerasOpposite) {
  auto rig = MakeVirtualRig();
  ASSERT_TRUE(rig.ok()) << rig.status();
  RenderOptions options = ExactOptions();
  options.strobe_ring_radius_m = 0.04;
  const IrRenderer renderer = MakeRenderer(*rig, options);
  IrImage image;
  CameraFrameTruth truth;
  for (std::size_t c = 0; c < rig->cameras.size(); ++c) {
    const std::vector<Eigen::Vector2d> expected = ExpectedStrobes(*rig, c);
    ASSERT_GE(expected.size(), 1u) << "camera " << c;
    RenderStill(renderer, Scene({}), 1, image, truth, static_cast<int>(c));
    ASSERT_EQ(truth.strobes_px.size(), expected.size()) << "camera " << c;
    for (std::size_t i = 0; i < expected.size(); ++i) {
      EXPECT_LT((truth.strobes_px[i] - expected[i]).norm(), 1e-9);
      const Eigen::Vector2i pixel = expected[i].array().round().cast<int>();
      EXPECT_GT(image.At(pixel.x(), pixel.y()), 200) << "camera " << c;
    }
  }
  // The opposite camera (3) of camera 0, hidden behind a body.
  const Eigen::Vector3d camera0 = rig->cameras[0].cam_from_world.Inverse().translation_m();
  const Eigen::Vector3d camera3 = rig->cameras[3].cam_from_world.Inverse().translation_m();
  const Eigen::Vector3d between = 0.5 * (camera0 + camera3);
  const Capsule body{between - Eigen::Vector3d(0, 0, 0.5), between + Eigen::Vector3d(0, 0, 0.5),
                     0.15};
  CameraFrameTruth blocked;
  renderer.ComputeTruth(0, Scene({}, {body}), blocked);
  renderer.ComputeTruth(0, Scene({}), truth);
  EXPECT_EQ(blocked.strobes_px.size() + 1, truth.strobes_px.size());

  // Strobes off.
  options.strobe_ring_radius_m = 0.0;
  const IrRenderer dark = MakeRenderer(*rig, options);
  for (std::size_t c = 0; c < rig->cameras.size(); ++c) {
    RenderStill(dark, Scene({}), 1, image, truth, static_cast<int>(c));
    EXPECT_TRUE(truth.strobes_px.empty());
    for (const Eigen::Vector2d& p : ExpectedStrobes(*rig, c)) {
      const Eigen::Vector2i pixel = p.array().round().cast<int>();
      EXPECT_EQ(image.At(pixel.x(), pixel.y()), 2);
    }
  }
}

TEST(IrRendererTest, OnlyStrobesFacingTheCameraAreSeen) {
  // Camera 0 at the origin looking along +Z; cameras 1 and 2 on its axis at
  // 5 m, one looking back at it, one looking away (its LEDs face away).
  calib::Rig rig = OneCameraRig(320, 256, 400.0);
  const Eigen::Matrix3d turned =
      Eigen::AngleAxisd(kPi, Eigen::Vector3d::UnitY()).toRotationMatrix();
  calib::RigCamera facing = rig.cameras[0];
  facing.id = CameraId("facing");
  facing.cam_from_world = RigidTransform(turned, Eigen::Vector3d(0.0, 0.0, 0.0)) *
                          RigidTransform::FromTranslation({-0.2, 0.0, -5.0});
  calib::RigCamera away = rig.cameras[0];
  away.id = CameraId("away");
  away.cam_from_world = RigidTransform::FromTranslation({0.3, 0.0, -5.0});
  rig.cameras.push_back(facing);
  rig.cameras.push_back(away);
  const IrRenderer renderer = MakeRenderer(rig, RenderOptions{});
  CameraFrameTruth truth;
  renderer.ComputeTruth(0, Scene({}), truth);
  ASSERT_EQ(truth.strobes_px.size(), 1u);
  EXPECT_LT((truth.strobes_px[0] - Eigen::Vector2d(159.5 + 400.0 * 0.2 / 5.0, 127.5)).norm(), 1e-9);
  // Camera 2 has camera 0 behind it; camera 1 sees camera 0's ring.
  renderer.ComputeTruth(2, Scene({}), truth);
  EXPECT_TRUE(truth.strobes_px.empty());
  renderer.ComputeTruth(1, Scene({}), truth);
  EXPECT_EQ(truth.strobes_px.size(), 1u);
}

TEST(IrRendererTest, StaticReflectionsStayPutAndAreListed) {
  calib::Rig rig = OneCameraRig(320, 256, 300.0);
  rig.cameras.push_back(rig.cameras[0]);
  rig.cameras[1].id = CameraId("test-1");
  RenderOptions options;
  options.strobe_ring_radius_m = 0.0;
  options.static_reflections_per_camera = 5;
  options.reflection_radius_min_px = 2.0;
  options.reflection_radius_max_px = 3.0;
  const IrRenderer renderer = MakeRenderer(rig, options);
  IrImage image;
  CameraFrameTruth first;
  CameraFrameTruth truth;
  RenderStill(renderer, Scene({}), 1, image, first);
  ASSERT_EQ(first.reflections_px.size(), 5u);
  for (std::uint64_t frame = 2; frame < 5; ++frame) {
    RenderStill(renderer, Scene({{0.1 * frame, 0.0, 3.0}}), frame, image, truth);
    EXPECT_EQ(truth.reflections_px, first.reflections_px);
    for (const Eigen::Vector2d& p : truth.reflections_px) {
      EXPECT_TRUE(rig.cameras[0].model.InImage(p));
      const Eigen::Vector2i pixel = p.array().round().cast<int>();
      EXPECT_GT(image.At(pixel.x(), pixel.y()), 150);
    }
  }
  // Each camera has its own.
  renderer.ComputeTruth(1, Scene({}), truth);
  ASSERT_EQ(truth.reflections_px.size(), 5u);
  EXPECT_NE(truth.reflections_px, first.reflections_px);
}

TEST(IrRendererTest, DeepFormatsAreLittleEndianAndScaled) {
  EXPECT_EQ(BitsPerPixel(PixelFormat::kGrey8), 8);
  EXPECT_EQ(BitsPerPixel(PixelFormat::kY10), 10);
  EXPECT_EQ(BitsPerPixel(PixelFormat::kY16), 16);
  EXPECT_EQ(BytesPerPixel(PixelFormat::kGrey8), 1);
  EXPECT_EQ(BytesPerPixel(PixelFormat::kY10), 2);
  EXPECT_EQ(BytesPerPixel(PixelFormat::kY16), 2);
  const calib::Rig rig = OneCameraRig(96, 64, 200.0);
  const SceneSnapshot scene = Scene({{0.0, 0.0, 2.0}});
  std::vector<int> grey;
  for (const PixelFormat format : {PixelFormat::kGrey8, PixelFormat::kY10, PixelFormat::kY16}) {
    RenderOptions options = ExactOptions();
    options.format = format;
    options.marker_diameter_m = 0.06;
    options.brightness_at_1m_dn = 600.0;  // 150 DN at 2 m, unsaturated
    const IrRenderer renderer = MakeRenderer(rig, options);
    IrImage image;
    CameraFrameTruth truth;
    RenderStill(renderer, scene, 1, image, truth);
    const int bytes = BytesPerPixel(format);
    const int scale = 1 << (BitsPerPixel(format) - 8);
    ASSERT_EQ(image.format, format);
    ASSERT_EQ(image.stride_bytes(), 96 * bytes);
    ASSERT_EQ(image.data.size(), static_cast<std::size_t>(96 * 64 * bytes));
    // Black level 2 DN at 8-bit scale, low byte first.
    if (bytes == 2) {
      EXPECT_EQ(image.data[0], (2 * scale) & 0xff);
      EXPECT_EQ(image.data[1], (2 * scale) >> 8);
    }
    int highest = 0;
    for (int y = 0; y < 64; ++y) {
      for (int x = 0; x < 96; ++x) {
        const std::size_t i = (static_cast<std::size_t>(y) * 96 + x) * bytes;
        const int value = bytes == 1 ? image.data[i] : image.data[i] | (image.data[i + 1] << 8);
        ASSERT_EQ(image.At(x, y), value);
        highest = std::max(highest, value);
        if (format == PixelFormat::kGrey8) {
          grey.push_back(value);
        } else {
          // The same image at a finer scale.
          EXPECT_NEAR(value, grey[static_cast<std::size_t>(y) * 96 + x] * scale, 0.5 * scale + 1);
        }
      }
    }
    EXPECT_GT(highest, 140 * scale);
    EXPECT_LE(highest, (1 << BitsPerPixel(format)) - 1);
  }
}

TEST(IrRendererTest, RenderTruthEqualsComputeTruth) {
  auto rig = MakeVirtualRig({.distortion = TestLens()});
  ASSERT_TRUE(rig.ok()) << rig.status();
  RenderOptions options;
  options.noise.enabled = false;  // skip building six noise fields
  options.static_reflections_per_camera = 3;
  const IrRenderer renderer = MakeRenderer(*rig, options);
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> x(-1.8, 1.8), z(0.1, 2.2);
  std::vector<Eigen::Vector3d> markers;
  for (int i = 0; i < 30; ++i) markers.emplace_back(x(rng), x(rng), z(rng));
  const SceneSnapshot scene = Scene(markers, {{{0, 0, 0.2}, {0, 0, 1.6}, 0.15}});
  IrImage image;
  CameraFrameTruth rendered;
  CameraFrameTruth computed;
  int hidden = 0;
  for (int c = 0; c < 6; ++c) {
    RenderStill(renderer, scene, 9, image, rendered, c);
    renderer.ComputeTruth(c, scene, computed);
    ASSERT_EQ(rendered.markers.size(), computed.markers.size());
    for (std::size_t i = 0; i < rendered.markers.size(); ++i) {
      EXPECT_EQ(rendered.markers[i].marker, computed.markers[i].marker);
      EXPECT_EQ(rendered.markers[i].centre_px, computed.markers[i].centre_px);
      EXPECT_EQ(rendered.markers[i].radius_px, computed.markers[i].radius_px);
      EXPECT_EQ(rendered.markers[i].depth_m, computed.markers[i].depth_m);
    }
    EXPECT_EQ(rendered.strobes_px, computed.strobes_px);
    EXPECT_EQ(rendered.reflections_px, computed.reflections_px);
    hidden += 30 - static_cast<int>(computed.markers.size());
  }
  EXPECT_GT(hidden, 0);  // the body in the middle hides some markers
}

TEST(IrRendererTest, ValidateRejectsEachBadField) {
  EXPECT_TRUE(ValidateRenderOptions(RenderOptions{}).ok());
  struct Case {
    const char* field;
    void (*mutate)(RenderOptions&);
  };
  const Case cases[] = {
      {"format", [](RenderOptions& o) { o.format = static_cast<PixelFormat>(7); }},
      {"noise.black_level_dn", [](RenderOptions& o) { o.noise.black_level_dn = -1.0; }},
      {"noise.read_noise_dn", [](RenderOptions& o) { o.noise.read_noise_dn = std::nan(""); }},
      {"noise.shot_noise_dn2_per_dn",
       [](RenderOptions& o) { o.noise.shot_noise_dn2_per_dn = -0.1; }},
      {"psf_sigma_px", [](RenderOptions& o) { o.psf_sigma_px = 0.0; }},
      {"brightness_at_1m_dn", [](RenderOptions& o) { o.brightness_at_1m_dn = 0.0; }},
      {"motion_blur_samples", [](RenderOptions& o) { o.motion_blur_samples = 0; }},
      {"motion_blur_samples", [](RenderOptions& o) { o.motion_blur_samples = 65; }},
      {"strobe_ring_radius_m", [](RenderOptions& o) { o.strobe_ring_radius_m = -0.01; }},
      {"strobe_brightness_dn",
       [](RenderOptions& o) { o.strobe_brightness_dn = std::numeric_limits<double>::infinity(); }},
      {"static_reflections_per_camera",
       [](RenderOptions& o) { o.static_reflections_per_camera = -1; }},
      {"reflection_radius_min_px", [](RenderOptions& o) { o.reflection_radius_min_px = 0.0; }},
      {"reflection_radius_max_px", [](RenderOptions& o) { o.reflection_radius_max_px = 1.0; }},
      {"reflection_brightness_dn", [](RenderOptions& o) { o.reflection_brightness_dn = -5.0; }},
      {"marker_diameter_m", [](RenderOptions& o) { o.marker_diameter_m = 0.0; }},
      {"marker_diameters_m[1]",
       [](RenderOptions& o) {
         o.marker_diameters_m = {0.014, -1.0};
       }},
  };
  const calib::Rig rig = OneCameraRig(64, 48, 100.0);
  for (const Case& c : cases) {
    RenderOptions options;
    c.mutate(options);
    const Status status = ValidateRenderOptions(options);
    EXPECT_EQ(status.code(), ErrorCode::kInvalidArgument) << c.field;
    EXPECT_THAT(status.message(), HasSubstr(c.field));
    EXPECT_FALSE(IrRenderer::Create(rig, options).ok()) << c.field;
  }
  EXPECT_FALSE(IrRenderer::Create(calib::Rig{}, RenderOptions{}).ok());
}

}  // namespace
}  // namespace mocap::simulators
