// Marker detection speed and centroid accuracy.
//
//   ./build/benchmarks/marker_detection_benchmark --benchmark_min_time=0.5s
//
// Speed (BM_Detect_*): the frames of the default six-camera rig (1280x1024
// GREY), 40 markers of 14 mm spread through the volume and moving (motion
// blur), a body of capsules, other cameras' strobes, default noise; two
// frame sets (12 frames) rendered once outside the timed loops. Every
// pipeline runs in this process on the same frames, one frame per
// iteration, one thread (OpenCV's pool is set to 1 thread), at the threshold
// our automatic mode picks for the frame:
//   Ours                  MarkerDetector (weighted sub-pixel centroids)
//   CvContours            cv::threshold + cv::findContours + cv::moments per contour
//   CvConnectedComponents cv::threshold + cv::connectedComponentsWithStats
//   CvSimpleBlobDetector  cv::SimpleBlobDetector (two thresholds, no shape filters)
//   MaxScan               the brightest byte of the frame (AVX2 max): the memory bound
// Counters: Gpixel_per_s, bytes_per_second, blobs_per_frame.
//
// Accuracy (BM_CentroidAccuracy/radius_dpx/noise): one hand-built 640x480
// camera, 48 still markers per frame at random sub-pixel positions, apparent
// radius radius_dpx / 10 px, disc signal 150 DN, no strobes; noise 0 = none,
// 1 = low (read 0.4, shot 0.1), 2 = the simulator's default, 3 = high (black
// 6, read 2.5, shot 0.6). Counters: rms_px / max_px of our centroids against
// the renderer's truth, found (fraction matched within 1.5 px), and the same
// for the centroid of cv::moments of the thresholded contour (cv_*). The
// timing of these rows is meaningless (one iteration, rendering included).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#include <immintrin.h>
#endif

#include "mocap/capture/marker_detector.h"
#include "mocap/simulators/ir_renderer.h"
#include "mocap/simulators/virtual_rig.h"

namespace {

using mocap::capture::Blob;
using mocap::capture::DetectorOptions;
using mocap::capture::FrameFormat;
using mocap::capture::MarkerDetector;
using mocap::capture::PixelFormat;
using mocap::simulators::CameraFrameTruth;
using mocap::simulators::IrImage;
using mocap::simulators::IrRenderer;
using mocap::simulators::RenderOptions;
using mocap::simulators::SceneSnapshot;

constexpr int kMarkers = 40;
constexpr int kExposureSamples = 4;
constexpr double kExposureS = 0.002;
constexpr int kFrameSets = 2;

[[noreturn]] void Die(const char* what, const mocap::Status& status) {
  std::fprintf(stderr, "%s: %s\n", what, status.ToString().c_str());
  std::exit(1);
}

struct Frames {
  std::vector<IrImage> images;
  std::vector<int> thresholds_dn;  // our automatic threshold per frame
  std::vector<int> truth_markers;
  FrameFormat format;
};

// The same scene as ir_render_benchmark: markers uniform in the volume with
// velocities up to 2 m/s per axis, a standing body of capsules.
const Frames& SpeedFrames() {
  static const Frames frames = [] {
    Frames f;
    auto rig = mocap::simulators::MakeVirtualRig();
    if (!rig.ok()) Die("virtual rig", rig.status());
    std::mt19937 rng(20240601);
    std::uniform_real_distribution<double> xy(-1.8, 1.8), z(0.1, 2.3), speed(-2.0, 2.0);
    const auto capsule = [](Eigen::Vector3d a, Eigen::Vector3d b, double r) {
      return mocap::simulators::Capsule{a, b, r};
    };
    RenderOptions options;  // defaults: GREY, noise, strobes, 14 mm markers
    options.motion_blur_samples = kExposureSamples;
    auto renderer = IrRenderer::Create(*rig, options);
    if (!renderer.ok()) Die("renderer", renderer.status());
    for (int set = 0; set < kFrameSets; ++set) {
      SceneSnapshot mid;
      std::vector<Eigen::Vector3d> velocity_m_s;
      for (int m = 0; m < kMarkers; ++m) {
        mid.marker_in_world_m.emplace_back(xy(rng), xy(rng), z(rng));
        velocity_m_s.emplace_back(speed(rng), speed(rng), speed(rng));
      }
      mid.capsules = {
          capsule({0.0, 0.0, 0.95}, {0.0, 0.0, 1.45}, 0.15),
          capsule({0.0, 0.0, 1.55}, {0.0, 0.0, 1.7}, 0.1),
          capsule({0.1, 0.0, 0.9}, {0.1, 0.0, 0.5}, 0.07),
          capsule({-0.1, 0.0, 0.9}, {-0.1, 0.0, 0.5}, 0.07),
          capsule({0.2, 0.0, 1.4}, {0.45, 0.0, 1.15}, 0.05),
          capsule({-0.2, 0.0, 1.4}, {-0.45, 0.0, 1.15}, 0.05),
      };
      std::vector<SceneSnapshot> samples;
      for (int k = 0; k < kExposureSamples; ++k) {
        const double dt_s = ((k + 0.5) / kExposureSamples - 0.5) * kExposureS;
        SceneSnapshot sample = mid;
        for (int m = 0; m < kMarkers; ++m) {
          sample.marker_in_world_m[static_cast<std::size_t>(m)] +=
              velocity_m_s[static_cast<std::size_t>(m)] * dt_s;
        }
        samples.push_back(sample);
      }
      for (int camera = 0; camera < static_cast<int>(rig->cameras.size()); ++camera) {
        IrImage image;
        CameraFrameTruth truth;
        renderer->Render(camera, mid, samples, static_cast<std::uint64_t>(set * 100 + camera),
                         image, truth);
        f.truth_markers.push_back(static_cast<int>(truth.markers.size()));
        f.images.push_back(std::move(image));
      }
    }
    const IrImage& first = f.images.front();
    f.format = {first.width_px, first.height_px, first.format, first.stride_bytes()};
    auto detector = MarkerDetector::Create(f.format);
    if (!detector.ok()) Die("detector", detector.status());
    std::vector<Blob> blobs;
    for (const IrImage& image : f.images) {
      if (!detector->Detect(image.data, blobs).ok()) std::exit(1);
      f.thresholds_dn.push_back(detector->last_stats().threshold_dn);
    }
    cv::setNumThreads(1);
    return f;
  }();
  return frames;
}

cv::Mat Wrap(const IrImage& image) {
  return cv::Mat(image.height_px, image.width_px, CV_8UC1,
                 const_cast<std::uint8_t*>(image.data.data()),
                 static_cast<std::size_t>(image.stride_bytes()));
}

void SetSpeedCounters(benchmark::State& state, const Frames& f, std::int64_t blobs) {
  const auto frames = static_cast<double>(state.iterations());
  const double pixels = static_cast<double>(f.format.width_px) * f.format.height_px;
  state.SetBytesProcessed(state.iterations() * static_cast<std::int64_t>(f.images[0].data.size()));
  state.counters["Gpixel_per_s"] =
      benchmark::Counter(frames * pixels * 1e-9, benchmark::Counter::kIsRate);
  state.counters["blobs_per_frame"] = static_cast<double>(blobs) / std::max(1.0, frames);
}

void BM_Detect_Ours(benchmark::State& state) {
  const Frames& f = SpeedFrames();
  auto detector = MarkerDetector::Create(f.format);
  if (!detector.ok()) Die("detector", detector.status());
  std::vector<Blob> blobs;
  std::size_t i = 0;
  std::int64_t found = 0;
  for (auto _ : state) {
    const mocap::Status status = detector->Detect(f.images[i].data, blobs);
    if (!status.ok()) Die("detect", status);
    found += static_cast<std::int64_t>(blobs.size());
    benchmark::DoNotOptimize(blobs.data());
    i = (i + 1) % f.images.size();
  }
  SetSpeedCounters(state, f, found);
  std::int64_t truth = 0;
  for (int n : f.truth_markers) truth += n;
  state.counters["truth_markers_per_frame"] = static_cast<double>(truth) / f.images.size();
}
BENCHMARK(BM_Detect_Ours);

void BM_Detect_CvContours(benchmark::State& state) {
  const Frames& f = SpeedFrames();
  cv::Mat binary;
  std::vector<std::vector<cv::Point>> contours;
  std::vector<cv::Point2d> centroids;
  std::size_t i = 0;
  std::int64_t found = 0;
  for (auto _ : state) {
    cv::threshold(Wrap(f.images[i]), binary, f.thresholds_dn[i], 255, cv::THRESH_BINARY);
    cv::findContours(binary, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_SIMPLE);
    centroids.clear();
    for (const auto& contour : contours) {
      const cv::Moments m = cv::moments(contour);
      if (m.m00 > 0) centroids.emplace_back(m.m10 / m.m00, m.m01 / m.m00);
    }
    found += static_cast<std::int64_t>(centroids.size());
    benchmark::DoNotOptimize(centroids.data());
    i = (i + 1) % f.images.size();
  }
  SetSpeedCounters(state, f, found);
}
BENCHMARK(BM_Detect_CvContours);

void BM_Detect_CvConnectedComponents(benchmark::State& state) {
  const Frames& f = SpeedFrames();
  cv::Mat binary, labels, stats, centroids;
  std::size_t i = 0;
  std::int64_t found = 0;
  for (auto _ : state) {
    cv::threshold(Wrap(f.images[i]), binary, f.thresholds_dn[i], 255, cv::THRESH_BINARY);
    const int n = cv::connectedComponentsWithStats(binary, labels, stats, centroids, 8, CV_32S);
    found += n - 1;  // label 0 is the background
    benchmark::DoNotOptimize(centroids.data);
    i = (i + 1) % f.images.size();
  }
  SetSpeedCounters(state, f, found);
}
BENCHMARK(BM_Detect_CvConnectedComponents);

void BM_Detect_CvSimpleBlobDetector(benchmark::State& state) {
  const Frames& f = SpeedFrames();
  std::vector<cv::Ptr<cv::SimpleBlobDetector>> detectors;
  for (int threshold : f.thresholds_dn) {
    cv::SimpleBlobDetector::Params params;
    params.thresholdStep = 10;
    params.minThreshold = static_cast<float>(threshold);
    params.maxThreshold = static_cast<float>(threshold + 20);  // thresholds t and t + 10
    params.minRepeatability = 2;
    params.filterByColor = true;
    params.blobColor = 255;
    params.filterByArea = true;
    params.minArea = 2;
    params.maxArea = 5000;
    params.filterByCircularity = false;
    params.filterByInertia = false;
    params.filterByConvexity = false;
    detectors.push_back(cv::SimpleBlobDetector::create(params));
  }
  std::vector<cv::KeyPoint> keypoints;
  std::size_t i = 0;
  std::int64_t found = 0;
  for (auto _ : state) {
    detectors[i]->detect(Wrap(f.images[i]), keypoints);
    found += static_cast<std::int64_t>(keypoints.size());
    benchmark::DoNotOptimize(keypoints.data());
    i = (i + 1) % f.images.size();
  }
  SetSpeedCounters(state, f, found);
}
BENCHMARK(BM_Detect_CvSimpleBlobDetector);

// The brightest byte of the frame, as fast as one core reads memory.
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
__attribute__((target("avx2"))) std::uint8_t MaxByteAvx2(const std::uint8_t* p, std::size_t n) {
  __m256i m0 = _mm256_setzero_si256(), m1 = m0, m2 = m0, m3 = m0;
  std::size_t i = 0;
  for (; i + 128 <= n; i += 128) {
    const auto* v = reinterpret_cast<const __m256i*>(p + i);
    m0 = _mm256_max_epu8(m0, _mm256_loadu_si256(v));
    m1 = _mm256_max_epu8(m1, _mm256_loadu_si256(v + 1));
    m2 = _mm256_max_epu8(m2, _mm256_loadu_si256(v + 2));
    m3 = _mm256_max_epu8(m3, _mm256_loadu_si256(v + 3));
  }
  alignas(32) std::uint8_t lanes[32];
  _mm256_store_si256(reinterpret_cast<__m256i*>(lanes),
                     _mm256_max_epu8(_mm256_max_epu8(m0, m1), _mm256_max_epu8(m2, m3)));
  std::uint8_t m = *std::max_element(lanes, lanes + 32);
  for (; i < n; ++i) m = std::max(m, p[i]);
  return m;
}
#endif

std::uint8_t MaxByte(const std::uint8_t* p, std::size_t n) {
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
  if (__builtin_cpu_supports("avx2")) return MaxByteAvx2(p, n);
#endif
  return *std::max_element(p, p + n);
}

void BM_Detect_MaxScan(benchmark::State& state) {
  const Frames& f = SpeedFrames();
  std::size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(MaxByte(f.images[i].data.data(), f.images[i].data.size()));
    i = (i + 1) % f.images.size();
  }
  SetSpeedCounters(state, f, 0);
}
BENCHMARK(BM_Detect_MaxScan);


// ------------------------------------------------------------------ accuracy

mocap::calib::Rig AccuracyRig() {
  mocap::calib::Rig rig;
  mocap::calib::RigCamera camera;
  camera.id = mocap::CameraId("accuracy-0");
  camera.model = mocap::calib::CameraModel(640, 480, {600.0, 600.0, 319.5, 239.5}, {});
  rig.cameras.push_back(camera);
  return rig;
}

mocap::simulators::NoiseOptions NoisePreset(int level) {
  mocap::simulators::NoiseOptions noise;
  switch (level) {
    case 0:
      noise.enabled = false;
      break;
    case 1:
      noise.read_noise_dn = 0.4;
      noise.shot_noise_dn2_per_dn = 0.1;
      break;
    case 3:
      noise.black_level_dn = 6.0;
      noise.read_noise_dn = 2.5;
      noise.shot_noise_dn2_per_dn = 0.6;
      break;
    default:
      break;
  }
  return noise;
}

struct ErrorStats {
  double sum2 = 0.0;
  double max = 0.0;
  int found = 0;
  int total = 0;
  void Add(const Eigen::Vector2d& truth, const std::vector<Eigen::Vector2d>& candidates) {
    ++total;
    double best = 1e9;
    for (const Eigen::Vector2d& c : candidates) best = std::min(best, (c - truth).norm());
    if (best > 1.5) return;
    ++found;
    sum2 += best * best;
    max = std::max(max, best);
  }
  double rms() const { return found > 0 ? std::sqrt(sum2 / found) : 0.0; }
};

void BM_CentroidAccuracy(benchmark::State& state) {
  const double radius_px = state.range(0) / 10.0;
  const int noise_level = static_cast<int>(state.range(1));
  constexpr double kDepthM = 2.0;
  constexpr double kAmplitudeDn = 150.0;
  constexpr int kCellsX = 8;
  constexpr int kCellsY = 6;
  constexpr int kFramesPerCell = 4;
  const mocap::calib::Rig rig = AccuracyRig();
  const mocap::calib::CameraModel& model = rig.cameras[0].model;
  RenderOptions options;
  options.noise = NoisePreset(noise_level);
  options.motion_blur_samples = 1;
  options.strobe_ring_radius_m = 0.0;
  options.brightness_at_1m_dn = kAmplitudeDn * kDepthM * kDepthM;
  const FrameFormat format{640, 480, PixelFormat::kGrey8, 640};
  auto detector = MarkerDetector::Create(format);
  if (!detector.ok()) Die("detector", detector.status());
  std::mt19937 rng(static_cast<unsigned>(1000 * radius_px + noise_level));
  std::uniform_real_distribution<double> offset(0.3, 0.7);
  ErrorStats ours, contours;
  std::vector<Blob> blobs;
  std::vector<Eigen::Vector2d> ours_px, cv_px;
  cv::Mat binary;
  std::vector<std::vector<cv::Point>> cv_contours;
  for (int frame = 0; frame < kFramesPerCell; ++frame) {
    SceneSnapshot scene;
    options.marker_diameters_m.clear();
    for (int j = 0; j < kCellsY; ++j) {
      for (int i = 0; i < kCellsX; ++i) {
        const Eigen::Vector2d pixel((i + offset(rng)) * 640.0 / kCellsX,
                                    (j + offset(rng)) * 480.0 / kCellsY);
        const Eigen::Vector3d ray = *model.RayInCam(pixel);
        const Eigen::Vector3d point = ray * (kDepthM / ray.z());
        scene.marker_in_world_m.push_back(point);
        options.marker_diameters_m.push_back(
            2.0 * point.norm() * std::sin(std::atan(radius_px / model.intrinsics().fx_px)));
      }
    }
    auto renderer = IrRenderer::Create(rig, options);
    if (!renderer.ok()) Die("renderer", renderer.status());
    IrImage image;
    CameraFrameTruth truth;
    const SceneSnapshot samples[] = {scene};
    renderer->Render(0, scene, samples, static_cast<std::uint64_t>(frame + 1), image, truth);
    if (!detector->Detect(image.data, blobs).ok()) std::exit(1);
    ours_px.clear();
    for (const Blob& b : blobs) ours_px.push_back(b.centroid_px);
    cv::threshold(Wrap(image), binary, detector->last_stats().threshold_dn, 255,
                  cv::THRESH_BINARY);
    cv::findContours(binary, cv_contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
    cv_px.clear();
    for (const auto& contour : cv_contours) {
      const cv::Moments m = cv::moments(contour);
      if (m.m00 > 0) {
        cv_px.emplace_back(m.m10 / m.m00, m.m01 / m.m00);
      } else {  // degenerate (1-2 px) contour: the mean of its points
        Eigen::Vector2d sum = Eigen::Vector2d::Zero();
        for (const cv::Point& p : contour) sum += Eigen::Vector2d(p.x, p.y);
        cv_px.push_back(sum / static_cast<double>(contour.size()));
      }
    }
    for (const auto& marker : truth.markers) {
      ours.Add(marker.centre_px, ours_px);
      contours.Add(marker.centre_px, cv_px);
    }
  }
  for (auto _ : state) benchmark::DoNotOptimize(ours.total);
  state.counters["rms_px"] = ours.rms();
  state.counters["max_px"] = ours.max;
  state.counters["found"] = static_cast<double>(ours.found) / std::max(1, ours.total);
  state.counters["cv_rms_px"] = contours.rms();
  state.counters["cv_max_px"] = contours.max;
  state.counters["cv_found"] = static_cast<double>(contours.found) / std::max(1, contours.total);
}
BENCHMARK(BM_CentroidAccuracy)
    ->ArgNames({"radius_dpx", "noise"})
    ->ArgsProduct({{15, 20, 30, 40, 60}, {0, 1, 2, 3}})
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond);

}  // namespace
