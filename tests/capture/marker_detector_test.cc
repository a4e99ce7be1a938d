#include "mocap/capture/marker_detector.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "mocap/simulators/ir_renderer.h"
#include "mocap/testing/allocation_counter.h"

namespace mocap::capture {
namespace {

using simulators::CameraFrameTruth;
using simulators::IrImage;
using simulators::IrRenderer;
using simulators::RenderOptions;
using simulators::SceneSnapshot;
using ::testing::HasSubstr;

// One camera at the world origin looking along +Z.
calib::Rig OneCameraRig(int width_px, int height_px, double focal_px = 300.0) {
  calib::Rig rig;
  calib::RigCamera camera;
  camera.id = CameraId("test-0");
  camera.model = calib::CameraModel(
      width_px, height_px, {focal_px, focal_px, 0.5 * (width_px - 1), 0.5 * (height_px - 1)}, {});
  rig.cameras.push_back(camera);
  return rig;
}

// Noise-free, no motion blur, no strobes.
RenderOptions ExactOptions(PixelFormat format = PixelFormat::kGrey8) {
  RenderOptions options;
  options.format = format;
  options.noise.enabled = false;
  options.motion_blur_samples = 1;
  options.strobe_ring_radius_m = 0.0;
  return options;
}

constexpr double kDepthM = 2.0;

struct Rendered {
  IrImage image;
  CameraFrameTruth truth;
  FrameFormat format() const {
    return {image.width_px, image.height_px, image.format, image.stride_bytes()};
  }
  std::span<const std::uint8_t> pixels() const { return image.data; }
};

// Markers whose images are centred on `centres_px` with apparent radii
// `radii_px`, at kDepthM, the disc's signal `amplitude_dn` (8-bit scale).
Rendered RenderMarkers(const calib::Rig& rig, RenderOptions options,
                       const std::vector<Eigen::Vector2d>& centres_px,
                       const std::vector<double>& radii_px, double amplitude_dn,
                       std::uint64_t seed = 1) {
  const calib::CameraModel& model = rig.cameras[0].model;
  SceneSnapshot scene;
  options.marker_diameters_m.clear();
  for (std::size_t i = 0; i < centres_px.size(); ++i) {
    const Eigen::Vector3d ray = *model.RayInCam(centres_px[i]);
    const Eigen::Vector3d point = ray * (kDepthM / ray.z());
    scene.marker_in_world_m.push_back(point);
    const double distance_m = point.norm();
    options.marker_diameters_m.push_back(
        2.0 * distance_m * std::sin(std::atan(radii_px[i] / model.intrinsics().fx_px)));
  }
  options.brightness_at_1m_dn = amplitude_dn * kDepthM * kDepthM;
  auto renderer = IrRenderer::Create(rig, options);
  EXPECT_TRUE(renderer.ok()) << renderer.status();
  Rendered r;
  const SceneSnapshot samples[] = {scene};
  renderer->Render(0, scene, samples, seed, r.image, r.truth);
  return r;
}

// Sub-pixel centres spread over a grid of cells, so blobs do not touch.
std::vector<Eigen::Vector2d> GridCentres(std::mt19937& rng, int width_px, int height_px,
                                         int cells_x, int cells_y) {
  std::uniform_real_distribution<double> unit(0.35, 0.65);
  std::vector<Eigen::Vector2d> centres;
  for (int j = 0; j < cells_y; ++j) {
    for (int i = 0; i < cells_x; ++i) {
      centres.emplace_back((i + unit(rng)) * width_px / cells_x,
                           (j + unit(rng)) * height_px / cells_y);
    }
  }
  return centres;
}

MarkerDetector MakeDetector(const FrameFormat& format, const DetectorOptions& options = {}) {
  auto detector = MarkerDetector::Create(format, options);
  if (!detector.ok()) {
    ADD_FAILURE() << detector.status();
    std::abort();
  }
  return std::move(detector).value();
}

// Distance from each truth marker to the nearest blob.
std::vector<double> Errors(const CameraFrameTruth& truth, const std::vector<Blob>& blobs) {
  std::vector<double> errors;
  for (const auto& marker : truth.markers) {
    double best = 1e9;
    for (const Blob& blob : blobs)
      best = std::min(best, (blob.centroid_px - marker.centre_px).norm());
    errors.push_back(best);
  }
  return errors;
}

double Rms(const std::vector<double>& values) {
  double sum = 0.0;
  for (double v : values) sum += v * v;
  return values.empty() ? 0.0 : std::sqrt(sum / values.size());
}

// A synthetic 8-bit image (for shapes the renderer does not make).
struct Canvas {
  int width_px;
  int height_px;
  std::vector<std::uint8_t> data;
  Canvas(int w, int h, int background_dn) : width_px(w), height_px(h), data(w * h, background_dn) {}
  void Set(int x, int y, int v) { data[static_cast<std::size_t>(y) * width_px + x] = v; }
  void Fill(int x0, int y0, int x1, int y1, int v) {
    for (int y = y0; y < y1; ++y) {
      for (int x = x0; x < x1; ++x) Set(x, y, v);
    }
  }
  // A Gaussian spot of peak `amplitude_dn` above the background; where
  // spots overlap the brighter value wins.
  void Spot(double cx, double cy, double sigma_px, double amplitude_dn, int background_dn) {
    for (int y = 0; y < height_px; ++y) {
      for (int x = 0; x < width_px; ++x) {
        const double r2 = (x - cx) * (x - cx) + (y - cy) * (y - cy);
        if (r2 > 25.0 * sigma_px * sigma_px) continue;
        const double v = background_dn + amplitude_dn * std::exp(-0.5 * r2 / (sigma_px * sigma_px));
        const int old = data[static_cast<std::size_t>(y) * width_px + x];
        Set(x, y, std::max(old, std::min(255, static_cast<int>(std::lround(v)))));
      }
    }
  }
  FrameFormat format() const { return {width_px, height_px, PixelFormat::kGrey8, width_px}; }
};

TEST(MarkerDetectorTest, NoiseFreeCentroidsMatchTruth) {
  const calib::Rig rig = OneCameraRig(320, 240);
  std::mt19937 rng(7);
  const std::vector<Eigen::Vector2d> centres = GridCentres(rng, 320, 240, 5, 4);
  std::vector<double> radii;
  for (std::size_t i = 0; i < centres.size(); ++i) radii.push_back(2.0 + 4.0 * (i % 5) / 4.0);
  const Rendered r = RenderMarkers(rig, ExactOptions(), centres, radii, 200.0);
  ASSERT_EQ(r.truth.markers.size(), centres.size());
  MarkerDetector detector = MakeDetector(r.format());
  std::vector<Blob> blobs;
  ASSERT_TRUE(detector.Detect(r.pixels(), blobs).ok());
  EXPECT_EQ(blobs.size(), r.truth.markers.size());
  EXPECT_NEAR(detector.last_stats().background_dn, 2.0, 0.05);  // the black level
  for (std::size_t i = 0; i < r.truth.markers.size(); ++i) {
    EXPECT_LT(Errors(r.truth, blobs)[i], 0.02) << "radius " << r.truth.markers[i].radius_px;
  }
  for (const Blob& blob : blobs) {
    EXPECT_GT(blob.roundness, 0.9f);
    EXPECT_GT(blob.area_px, 10.0f);
    EXPECT_GT(blob.sum, blob.peak);
  }
}

TEST(MarkerDetectorTest, DefaultNoiseRmsBelowFiveHundredthsOfAPixel) {
  const calib::Rig rig = OneCameraRig(320, 240);
  std::mt19937 rng(11);
  std::vector<double> errors;
  MarkerDetector detector = MakeDetector({320, 240, PixelFormat::kGrey8, 320});
  std::vector<Blob> blobs;
  for (std::uint64_t frame = 0; frame < 4; ++frame) {
    const std::vector<Eigen::Vector2d> centres = GridCentres(rng, 320, 240, 5, 4);
    std::vector<double> radii(centres.size());
    std::uniform_real_distribution<double> radius(3.0, 6.0);
    for (double& v : radii) v = radius(rng);
    RenderOptions options = ExactOptions();
    options.noise = {};  // default noise
    const Rendered r = RenderMarkers(rig, options, centres, radii, 150.0, frame + 1);
    ASSERT_TRUE(detector.Detect(r.pixels(), blobs).ok());
    EXPECT_EQ(blobs.size(), r.truth.markers.size());
    const std::vector<double> e = Errors(r.truth, blobs);
    errors.insert(errors.end(), e.begin(), e.end());
  }
  EXPECT_LT(Rms(errors), 0.05);
  EXPECT_LT(*std::max_element(errors.begin(), errors.end()), 0.15);
}

TEST(MarkerDetectorTest, CountsOneBlobPerVisibleMarkerWithStrobesAndBlurOff) {
  const calib::Rig rig = OneCameraRig(320, 240);
  std::mt19937 rng(3);
  RenderOptions options = ExactOptions();
  options.noise = {};
  std::vector<Eigen::Vector2d> centres = GridCentres(rng, 320, 240, 6, 5);
  centres.emplace_back(-20.0, 50.0);  // outside the image: not visible, not drawn
  const std::vector<double> radii(centres.size(), 1.5);
  const Rendered r = RenderMarkers(rig, options, centres, radii, 150.0);
  ASSERT_EQ(r.truth.markers.size(), 30u);
  MarkerDetector detector = MakeDetector(r.format());
  std::vector<Blob> blobs;
  ASSERT_TRUE(detector.Detect(r.pixels(), blobs).ok());
  EXPECT_EQ(blobs.size(), r.truth.markers.size());
  for (double e : Errors(r.truth, blobs)) EXPECT_LT(e, 0.15);
}

TEST(MarkerDetectorTest, AreaAndRoundnessFiltersRejectOddBlobs) {
  Canvas canvas(200, 100, 2);
  canvas.Spot(30.3, 40.6, 1.5, 150.0, 2);  // a marker: kept
  canvas.Fill(60, 20, 61, 40, 200);        // a line, 1 x 20 px: not round
  canvas.Fill(100, 10, 180, 90, 200);      // 80 x 80 px: too big
  canvas.Set(10, 80, 200);                 // a hot pixel: too small
  DetectorOptions options;
  options.min_area_px = 3.0;
  options.max_area_px = 500.0;
  options.min_roundness = 0.5;
  MarkerDetector detector = MakeDetector(canvas.format(), options);
  std::vector<Blob> blobs;
  ASSERT_TRUE(detector.Detect(canvas.data, blobs).ok());
  ASSERT_EQ(blobs.size(), 1u);
  EXPECT_NEAR(blobs[0].centroid_px.x(), 30.3, 0.02);
  EXPECT_NEAR(blobs[0].centroid_px.y(), 40.6, 0.02);
  EXPECT_EQ(detector.last_stats().candidates, 4);
  EXPECT_EQ(detector.last_stats().rejected_area, 2);
  EXPECT_EQ(detector.last_stats().rejected_roundness, 1);
  EXPECT_FLOAT_EQ(blobs[0].peak, canvas.data[41 * 200 + 30]);  // the pixel nearest the centre

  // Without the filters all four come out; the line's roundness is low.
  options.min_area_px = 0.0;
  options.max_area_px = 1e6;
  options.min_roundness = 0.0;
  MarkerDetector open = MakeDetector(canvas.format(), options);
  ASSERT_TRUE(open.Detect(canvas.data, blobs).ok());
  ASSERT_EQ(blobs.size(), 4u);
  const auto line = std::find_if(blobs.begin(), blobs.end(), [](const Blob& b) {
    return std::abs(b.centroid_px.x() - 60.0) < 0.5;
  });
  ASSERT_NE(line, blobs.end());
  EXPECT_LT(line->roundness, 0.1f);
  EXPECT_EQ(line->area_px, 20.0f);
  EXPECT_NEAR(line->centroid_px.y(), 29.5, 1e-9);
}

TEST(MarkerDetectorTest, FixedAndAutomaticThresholds) {
  // A dim and a bright spot on a background of 30 DN with noise.
  Canvas canvas(256, 128, 30);
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0.0, 1.0);
  for (auto& v : canvas.data) v = static_cast<std::uint8_t>(std::lround(30 + noise(rng)));
  canvas.Spot(60.2, 60.7, 1.2, 40.0, 30);    // peak ~70
  canvas.Spot(180.6, 50.1, 1.2, 150.0, 30);  // peak ~180

  DetectorOptions fixed;
  fixed.threshold_mode = ThresholdMode::kFixed;
  fixed.threshold_dn = 100.0;
  MarkerDetector fixed_detector = MakeDetector(canvas.format(), fixed);
  std::vector<Blob> blobs;
  ASSERT_TRUE(fixed_detector.Detect(canvas.data, blobs).ok());
  EXPECT_EQ(fixed_detector.last_stats().threshold_dn, 100);
  ASSERT_EQ(blobs.size(), 1u);
  EXPECT_NEAR(blobs[0].centroid_px.x(), 180.6, 0.05);

  DetectorOptions automatic;  // background + max(6 sigma, 12 DN)
  MarkerDetector auto_detector = MakeDetector(canvas.format(), automatic);
  ASSERT_TRUE(auto_detector.Detect(canvas.data, blobs).ok());
  const DetectionStats& stats = auto_detector.last_stats();
  EXPECT_NEAR(stats.background_dn, 30.0, 0.1);
  EXPECT_NEAR(stats.noise_dn, std::sqrt(1.0 + 1.0 / 12.0), 0.15);  // rounding adds 1/12
  EXPECT_EQ(stats.threshold_dn, static_cast<int>(std::floor(stats.background_dn + 12.0)));
  ASSERT_EQ(blobs.size(), 2u);
  EXPECT_NEAR(blobs[0].centroid_px.x(), 180.6, 0.05);  // row-major: the upper one first
  EXPECT_NEAR(blobs[1].centroid_px.x(), 60.2, 0.1);

  // A fixed threshold below the background floods the frame: an error, not a crash.
  fixed.threshold_dn = 25.0;
  fixed.max_runs = 64;
  MarkerDetector flooded = MakeDetector(canvas.format(), fixed);
  const Status status = flooded.Detect(canvas.data, blobs);
  EXPECT_FALSE(status.ok());
  EXPECT_THAT(status.message(), HasSubstr("runs of lit pixels"));

  // More noise raises the automatic threshold (k sigma above the floor).
  automatic.noise_sigmas = 20.0;
  MarkerDetector strict = MakeDetector(canvas.format(), automatic);
  ASSERT_TRUE(strict.Detect(canvas.data, blobs).ok());
  EXPECT_GT(strict.last_stats().threshold_dn, stats.threshold_dn + 5);
}

TEST(MarkerDetectorTest, RegionsOfInterestExcludeOutsideBlobs) {
  Canvas canvas(300, 100, 2);
  canvas.Spot(20.4, 30.2, 1.2, 150.0, 2);
  canvas.Spot(150.7, 70.3, 1.2, 150.0, 2);
  canvas.Spot(270.1, 20.9, 1.2, 150.0, 2);
  DetectorOptions options;
  options.regions_of_interest = {{0, 0, 100, 100}, {240, 0, 60, 50}};
  MarkerDetector detector = MakeDetector(canvas.format(), options);
  std::vector<Blob> blobs;
  ASSERT_TRUE(detector.Detect(canvas.data, blobs).ok());
  ASSERT_EQ(blobs.size(), 2u);
  EXPECT_NEAR(blobs[0].centroid_px.x(), 270.1, 0.02);
  EXPECT_NEAR(blobs[1].centroid_px.x(), 20.4, 0.02);

  // A blob cut by a region's edge keeps only the inside part (less round).
  options.regions_of_interest = {{0, 0, 151, 100}};
  options.min_roundness = 0.0;
  MarkerDetector cut = MakeDetector(canvas.format(), options);
  ASSERT_TRUE(cut.Detect(canvas.data, blobs).ok());
  ASSERT_EQ(blobs.size(), 2u);
  EXPECT_LT(blobs[1].centroid_px.x(), 150.7);

  options.regions_of_interest = {{250, 0, 60, 50}};
  EXPECT_FALSE(MarkerDetector::Create(canvas.format(), options).ok());
}

TEST(MarkerDetectorTest, StaticMaskLearnedFromEmptyFramesRemovesReflections) {
  const calib::Rig rig = OneCameraRig(320, 240);
  RenderOptions options = ExactOptions();
  options.noise = {};
  options.static_reflections_per_camera = 6;
  options.seed = 17;
  // The empty volume, a few frames.
  const FrameFormat format{320, 240, PixelFormat::kGrey8, 320};
  DetectorOptions detector_options;
  auto learner = StaticMaskLearner::Create(format, detector_options);
  ASSERT_TRUE(learner.ok()) << learner.status();
  EXPECT_FALSE(learner->Finish().ok());  // no frames yet
  std::vector<Eigen::Vector2d> reflections;
  for (std::uint64_t seed = 1; seed <= 4; ++seed) {
    const Rendered empty = RenderMarkers(rig, options, {}, {}, 150.0, seed);
    ASSERT_TRUE(learner->Add(empty.pixels()).ok());
    reflections = empty.truth.reflections_px;
  }
  ASSERT_EQ(reflections.size(), 6u);
  auto mask = learner->Finish();
  ASSERT_TRUE(mask.ok()) << mask.status();
  for (const Eigen::Vector2d& r : reflections) {
    EXPECT_TRUE(
        mask->IsMasked(static_cast<int>(std::lround(r.x())), static_cast<int>(std::lround(r.y()))));
  }
  EXPECT_LT(mask->masked_count(), 320 * 240 / 20);

  // Markers away from the reflections.
  std::mt19937 rng(2);
  std::vector<Eigen::Vector2d> centres;
  for (const Eigen::Vector2d& c : GridCentres(rng, 320, 240, 6, 4)) {
    bool clear = true;
    for (const Eigen::Vector2d& r : reflections) clear &= (c - r).norm() > 15.0;
    if (clear) centres.push_back(c);
  }
  ASSERT_GE(centres.size(), 10u);
  const Rendered scene =
      RenderMarkers(rig, options, centres, std::vector<double>(centres.size(), 3.0), 150.0, 9);
  MarkerDetector detector = MakeDetector(format, detector_options);
  std::vector<Blob> blobs;
  ASSERT_TRUE(detector.Detect(scene.pixels(), blobs).ok());
  EXPECT_EQ(blobs.size(), centres.size() + reflections.size());
  ASSERT_TRUE(detector.SetStaticMask(*mask).ok());
  ASSERT_TRUE(detector.Detect(scene.pixels(), blobs).ok());
  EXPECT_EQ(blobs.size(), centres.size());
  for (double e : Errors(scene.truth, blobs)) EXPECT_LT(e, 0.05);

  // The mask survives its byte string; corruption is caught.
  const std::string bytes = mask->Serialize();
  EXPECT_LT(bytes.size(), 1000u);
  auto restored = StaticMask::Deserialize(bytes);
  ASSERT_TRUE(restored.ok()) << restored.status();
  EXPECT_EQ(*restored, *mask);
  std::string corrupt = bytes;
  corrupt[bytes.size() / 2] ^= 0x10;
  EXPECT_FALSE(StaticMask::Deserialize(corrupt).ok());
  EXPECT_FALSE(StaticMask::Deserialize(bytes.substr(0, bytes.size() - 1)).ok());
  EXPECT_FALSE(StaticMask::Deserialize("hello").ok());
  auto empty = StaticMask::Deserialize(StaticMask().Serialize());
  ASSERT_TRUE(empty.ok());
  EXPECT_TRUE(empty->empty());

  // A mask of another size does not fit; an empty one clears.
  EXPECT_FALSE(detector.SetStaticMask(*StaticMask::Create(10, 10)).ok());
  ASSERT_TRUE(detector.SetStaticMask(StaticMask()).ok());
  ASSERT_TRUE(detector.Detect(scene.pixels(), blobs).ok());
  EXPECT_EQ(blobs.size(), centres.size() + reflections.size());
}

TEST(MarkerDetectorTest, SplitsTwoTouchingMarkers) {
  const calib::Rig rig = OneCameraRig(160, 120);
  RenderOptions options = ExactOptions();
  options.noise = {};
  for (const double radius : {3.0, 4.0}) {
    const Eigen::Vector2d a(70.3, 60.4);
    const Eigen::Vector2d direction = Eigen::Vector2d(1.0, 0.6).normalized();
    const std::vector<Eigen::Vector2d> centres = {a, a + 2.0 * radius * direction};
    const Rendered r = RenderMarkers(rig, options, centres, {radius, radius}, 150.0);
    ASSERT_EQ(r.truth.markers.size(), 2u);
    DetectorOptions detector_options;
    detector_options.min_roundness = 0.0;
    MarkerDetector merged = MakeDetector(r.format(), detector_options);
    std::vector<Blob> blobs;
    ASSERT_TRUE(merged.Detect(r.pixels(), blobs).ok());
    ASSERT_EQ(blobs.size(), 1u) << "radius " << radius;
    EXPECT_LT(blobs[0].roundness, 0.6f);

    detector_options.split_merged_blobs = true;
    detector_options.min_roundness = 0.5;
    MarkerDetector splitter = MakeDetector(r.format(), detector_options);
    ASSERT_TRUE(splitter.Detect(r.pixels(), blobs).ok());
    ASSERT_EQ(blobs.size(), 2u) << "radius " << radius;
    EXPECT_EQ(splitter.last_stats().splits, 1);
    for (double e : Errors(r.truth, blobs)) EXPECT_LT(e, 0.15) << "radius " << radius;
  }

  // A single marker, even a motion-blurred (elongated) one, stays whole.
  RenderOptions blurred = ExactOptions();
  blurred.noise = {};
  const Rendered one = RenderMarkers(rig, blurred, {{80.2, 60.7}}, {3.0}, 150.0);
  DetectorOptions detector_options;
  detector_options.split_merged_blobs = true;
  MarkerDetector splitter = MakeDetector(one.format(), detector_options);
  std::vector<Blob> blobs;
  ASSERT_TRUE(splitter.Detect(one.pixels(), blobs).ok());
  EXPECT_EQ(blobs.size(), 1u);
  Canvas streak(120, 60, 2);
  for (int i = 0; i <= 16; ++i) streak.Spot(40.0 + i * 0.5, 30.0, 1.5, 120.0, 2);
  MarkerDetector streak_detector = MakeDetector(streak.format(), detector_options);
  // A ridge with round ends: no dip along it.
  ASSERT_TRUE(streak_detector.Detect(streak.data, blobs).ok());
  EXPECT_EQ(streak_detector.last_stats().splits, 0);
}

TEST(MarkerDetectorTest, SixteenBitFormats) {
  const calib::Rig rig = OneCameraRig(320, 240);
  std::mt19937 rng(13);
  const std::vector<Eigen::Vector2d> centres = GridCentres(rng, 320, 240, 4, 3);
  const std::vector<double> radii(centres.size(), 3.0);
  for (const PixelFormat format : {PixelFormat::kY10, PixelFormat::kY16}) {
    const Rendered r = RenderMarkers(rig, ExactOptions(format), centres, radii, 200.0);
    ASSERT_EQ(r.image.stride_bytes(), 640);
    MarkerDetector detector = MakeDetector(r.format());
    std::vector<Blob> blobs;
    ASSERT_TRUE(detector.Detect(r.pixels(), blobs).ok());
    const double gain = std::ldexp(1.0, BitsPerPixel(format) - 8);
    EXPECT_NEAR(detector.last_stats().background_dn, 2.0 * gain, 0.05 * gain);
    EXPECT_EQ(detector.last_stats().threshold_dn, static_cast<int>((2.0 + 12.0) * gain));
    ASSERT_EQ(blobs.size(), centres.size()) << PixelFormatName(format);
    for (double e : Errors(r.truth, blobs)) EXPECT_LT(e, 0.02) << PixelFormatName(format);
    for (const Blob& b : blobs) EXPECT_GT(b.peak, 100.0 * gain);

    // The same with default noise, through a Frame.
    RenderOptions noisy = ExactOptions(format);
    noisy.noise = {};
    const Rendered n = RenderMarkers(rig, noisy, centres, radii, 200.0, 3);
    Frame frame;
    frame.camera = 4;
    frame.format = n.format();
    frame.pixels = n.pixels();
    ASSERT_TRUE(detector.Detect(frame, blobs).ok());
    ASSERT_EQ(blobs.size(), centres.size());
    EXPECT_LT(Rms(Errors(n.truth, blobs)), 0.05);
  }
}

// Rows padded past the width (stride > width): the padding is never read as pixels.
TEST(MarkerDetectorTest, IgnoresRowPadding) {
  const int width = 100;
  const int stride = 160;
  std::vector<std::uint8_t> data(static_cast<std::size_t>(stride) * 50, 255);
  for (int y = 0; y < 50; ++y) std::fill_n(data.begin() + y * stride, width, 2);
  data[static_cast<std::size_t>(20) * stride + 50] = 200;
  data[static_cast<std::size_t>(20) * stride + 51] = 200;
  DetectorOptions options;
  options.min_area_px = 1.0;
  options.min_roundness = 0.3;
  MarkerDetector detector = MakeDetector({width, 50, PixelFormat::kGrey8, stride}, options);
  std::vector<Blob> blobs;
  ASSERT_TRUE(detector.Detect(data, blobs).ok());
  ASSERT_EQ(blobs.size(), 1u);
  EXPECT_NEAR(blobs[0].centroid_px.x(), 50.5, 1e-9);
  // The last row may end at the width (a buffer without the final padding).
  ASSERT_TRUE(
      detector.Detect(std::span<const std::uint8_t>(data.data(), 49 * stride + width), blobs).ok());
}

// Agreement with a slow obvious implementation: 8-connected flood fill of
// random binary images, sizes crossing the 64-pixel words, 8 and 16 bit.
TEST(MarkerDetectorTest, ComponentsAgreeWithFloodFill) {
  std::mt19937 rng(99);
  for (const PixelFormat format : {PixelFormat::kGrey8, PixelFormat::kY16}) {
    for (const int width : {1, 63, 64, 65, 130, 200}) {
      const int height = 37;
      const int bytes = BytesPerPixel(format);
      std::bernoulli_distribution lit(0.3);
      std::vector<std::uint8_t> lit_map(static_cast<std::size_t>(width) * height);
      for (auto& v : lit_map) v = lit(rng);
      std::vector<std::uint8_t> data(lit_map.size() * bytes);
      for (std::size_t i = 0; i < lit_map.size(); ++i) {
        const int value = lit_map[i] ? (bytes == 1 ? 200 : 50000) : 0;
        data[i * bytes] = static_cast<std::uint8_t>(value & 0xff);
        if (bytes == 2) data[i * bytes + 1] = static_cast<std::uint8_t>(value >> 8);
      }
      // Flood fill: area and mean position per component, in row-major
      // order of first pixels.
      std::vector<int> label(lit_map.size(), -1);
      std::vector<std::pair<int, Eigen::Vector2d>> expected;
      for (int start = 0; start < width * height; ++start) {
        if (!lit_map[start] || label[start] >= 0) continue;
        std::vector<int> stack = {start};
        label[start] = static_cast<int>(expected.size());
        int area = 0;
        Eigen::Vector2d sum = Eigen::Vector2d::Zero();
        while (!stack.empty()) {
          const int p = stack.back();
          stack.pop_back();
          ++area;
          sum += Eigen::Vector2d(p % width, p / width);
          for (int dy = -1; dy <= 1; ++dy) {
            for (int dx = -1; dx <= 1; ++dx) {
              const int x = p % width + dx;
              const int y = p / width + dy;
              if (x < 0 || y < 0 || x >= width || y >= height) continue;
              const int q = y * width + x;
              if (lit_map[q] && label[q] < 0) {
                label[q] = label[start];
                stack.push_back(q);
              }
            }
          }
        }
        expected.emplace_back(area, sum / area);
      }
      DetectorOptions options;
      options.threshold_mode = ThresholdMode::kFixed;
      options.threshold_dn = 100.0;
      options.min_area_px = 0.0;
      options.max_area_px = 1e9;
      options.min_roundness = 0.0;
      options.centroid_margin_px = 0;
      MarkerDetector detector = MakeDetector({width, height, format, width * bytes}, options);
      std::vector<Blob> blobs;
      ASSERT_TRUE(detector.Detect(data, blobs).ok());
      ASSERT_EQ(blobs.size(), expected.size()) << "width " << width;
      for (std::size_t i = 0; i < blobs.size(); ++i) {
        EXPECT_EQ(blobs[i].area_px, expected[i].first) << "width " << width << " blob " << i;
        EXPECT_LT((blobs[i].centroid_px - expected[i].second).norm(), 1e-6);
      }
    }
  }
}

TEST(MarkerDetectorTest, BadInputReturnsErrors) {
  const FrameFormat format{64, 48, PixelFormat::kGrey8, 64};
  EXPECT_FALSE(MarkerDetector::Create({0, 0, PixelFormat::kGrey8, 0}).ok());
  EXPECT_FALSE(MarkerDetector::Create({64, 48, PixelFormat::kY16, 64}).ok());  // stride too short

  MarkerDetector detector = MakeDetector(format);
  std::vector<Blob> blobs(3);
  std::vector<std::uint8_t> short_buffer(64 * 47);
  Status status = detector.Detect(short_buffer, blobs);
  EXPECT_EQ(status.code(), ErrorCode::kInvalidArgument);
  EXPECT_THAT(status.message(), HasSubstr("shorter"));
  EXPECT_TRUE(blobs.empty());

  std::vector<std::uint8_t> pixels(64 * 48, 2);
  Frame frame;
  frame.camera = 3;
  frame.format = {32, 48, PixelFormat::kGrey8, 64};
  frame.pixels = pixels;
  status = detector.Detect(frame, blobs);
  EXPECT_THAT(status.message(), HasSubstr("camera 3"));
  EXPECT_THAT(status.message(), HasSubstr("32x48 GREY"));
  frame.format = format;
  frame.pixels = std::span<const std::uint8_t>(pixels).first(100);
  status = detector.Detect(frame, blobs);
  EXPECT_THAT(status.message(), HasSubstr("camera 3"));
  frame.pixels = pixels;
  EXPECT_TRUE(detector.Detect(frame, blobs).ok());
  EXPECT_TRUE(blobs.empty());

  const auto expect_field_error = [&](const char* field, auto set) {
    DetectorOptions options;
    set(options);
    const Status s = ValidateDetectorOptions(options);
    EXPECT_FALSE(s.ok()) << field;
    EXPECT_THAT(s.message(), HasSubstr(field));
    EXPECT_FALSE(MarkerDetector::Create(format, options).ok()) << field;
  };
  expect_field_error("threshold_dn", [](DetectorOptions& o) { o.threshold_dn = -1.0; });
  expect_field_error("threshold_dn", [](DetectorOptions& o) { o.threshold_dn = NAN; });
  expect_field_error("noise_sigmas", [](DetectorOptions& o) { o.noise_sigmas = -2.0; });
  expect_field_error("min_contrast_dn", [](DetectorOptions& o) { o.min_contrast_dn = 300.0; });
  expect_field_error("background_sample_rows",
                     [](DetectorOptions& o) { o.background_sample_rows = 0; });
  expect_field_error("background_sample_step_px",
                     [](DetectorOptions& o) { o.background_sample_step_px = 0; });
  expect_field_error("min_area_px", [](DetectorOptions& o) { o.min_area_px = -1.0; });
  expect_field_error("max_area_px", [](DetectorOptions& o) {
    o.min_area_px = 10.0;
    o.max_area_px = 5.0;
  });
  expect_field_error("min_roundness", [](DetectorOptions& o) { o.min_roundness = 1.5; });
  expect_field_error("centroid_margin_px", [](DetectorOptions& o) { o.centroid_margin_px = -1; });
  expect_field_error("split_min_dip", [](DetectorOptions& o) { o.split_min_dip = 0.0; });
  expect_field_error("split_max_roundness",
                     [](DetectorOptions& o) { o.split_max_roundness = 0.0; });
  expect_field_error("regions_of_interest[1]", [](DetectorOptions& o) {
    o.regions_of_interest = {{0, 0, 10, 10}, {5, 5, 0, 10}};
  });
  expect_field_error("max_runs", [](DetectorOptions& o) { o.max_runs = 0; });
  expect_field_error("max_blobs", [](DetectorOptions& o) { o.max_blobs = 0; });

  StaticMaskOptions mask_options;
  mask_options.min_lit_fraction = 0.0;
  EXPECT_THAT(ValidateStaticMaskOptions(mask_options).message(), HasSubstr("min_lit_fraction"));
  EXPECT_FALSE(StaticMaskLearner::Create(format, {}, mask_options).ok());
  EXPECT_FALSE(StaticMask::Create(0, 5).ok());
}

TEST(MarkerDetectorTest, TooManyBlobsIsAnError) {
  Canvas canvas(64, 64, 2);
  for (int y = 2; y < 64; y += 4) {
    for (int x = 2; x < 64; x += 4) canvas.Fill(x, y, x + 2, y + 2, 200);
  }
  DetectorOptions options;
  options.max_blobs = 10;
  MarkerDetector detector = MakeDetector(canvas.format(), options);
  std::vector<Blob> blobs;
  EXPECT_THAT(detector.Detect(canvas.data, blobs).message(), HasSubstr("max_blobs"));
  options.max_blobs = 256;
  MarkerDetector roomy = MakeDetector(canvas.format(), options);
  ASSERT_TRUE(roomy.Detect(canvas.data, blobs).ok());
  EXPECT_EQ(blobs.size(), 256u);
}

TEST(MarkerDetectorTest, NoAllocationInSteadyState) {
  if (!testing::AllocationCountingAvailable())
    GTEST_SKIP() << "allocations are not counted under sanitizers";
  const calib::Rig rig = OneCameraRig(320, 240);
  std::mt19937 rng(21);
  RenderOptions options = ExactOptions();
  options.noise = {};
  options.static_reflections_per_camera = 3;
  std::vector<Rendered> frames;
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    const std::vector<Eigen::Vector2d> centres = GridCentres(rng, 320, 240, 5, 4);
    frames.push_back(RenderMarkers(rig, options, centres,
                                   std::vector<double>(centres.size(), 2.5 + seed), 150.0, seed));
  }
  DetectorOptions detector_options;
  detector_options.split_merged_blobs = true;
  detector_options.regions_of_interest = {{0, 0, 320, 200}, {100, 200, 120, 40}};
  MarkerDetector detector = MakeDetector(frames[0].format(), detector_options);
  auto mask = StaticMask::Create(320, 240);
  ASSERT_TRUE(mask.ok());
  mask->Set(10, 10);
  ASSERT_TRUE(detector.SetStaticMask(*mask).ok());
  std::vector<Blob> blobs;
  ASSERT_TRUE(detector.Detect(frames[0].pixels(), blobs).ok());  // warm-up
  const std::size_t capacity = blobs.capacity();
  const testing::ScopedAllocationCounter allocations;
  std::size_t found = 0;
  for (int i = 0; i < 30; ++i) {
    const Status status = detector.Detect(frames[i % 3].pixels(), blobs);
    found += blobs.size();
    if (!status.ok()) ADD_FAILURE() << status;
  }
  EXPECT_EQ(allocations.count(), 0);
  EXPECT_EQ(blobs.capacity(), capacity);
  EXPECT_GT(found, 30u * 10u);
}

}  // namespace
}  // namespace mocap::capture
