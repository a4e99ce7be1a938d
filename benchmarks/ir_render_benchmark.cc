// IR renderer speed on the default virtual rig (six 1280x1024 cameras around
// a 4 x 4 x 2.5 m volume): 40 markers of 14 mm spread through the volume and
// moving (4 exposure samples of motion blur), a body-sized set of capsules
// in the middle, default options. One iteration renders the six frames of a
// frame set on one thread; the aim is well over 240 sets/s.
//
//   ./build/benchmarks/ir_render_benchmark --benchmark_min_time=0.2s
//
// Counters: items_per_second = frames per second; six_camera_sets_per_s;
// markers_per_frame (visible markers, as a check that the scene is in view).
// The background alone (the copy of the noise rows) is timed as
// BM_BackgroundOnly, so the cost of the blobs is the difference, and
// BM_MemcpySixFrames times plain whole-frame memcpy of the same bytes (the
// bound). Argument 1 or 2: bytes per pixel (GREY or Y16).
#include <benchmark/benchmark.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <random>
#include <utility>
#include <vector>

#include "mocap/simulators/ir_renderer.h"
#include "mocap/simulators/virtual_rig.h"

namespace {

using mocap::simulators::CameraFrameTruth;
using mocap::simulators::IrImage;
using mocap::simulators::IrRenderer;
using mocap::simulators::RenderOptions;
using mocap::simulators::SceneSnapshot;

constexpr int kMarkers = 40;
constexpr int kExposureSamples = 4;
constexpr double kExposureS = 0.002;

struct Setup {
  mocap::calib::Rig rig;
  SceneSnapshot mid;
  std::vector<SceneSnapshot> samples;
};

// Deterministic: markers uniform in the volume, each with a velocity of up
// to 2 m/s per axis (a fast limb); a standing body of capsules in the middle.
Setup MakeSetup() {
  Setup s;
  auto rig = mocap::simulators::MakeVirtualRig();
  if (!rig.ok()) {
    std::fprintf(stderr, "virtual rig: %s\n", rig.status().ToString().c_str());
    std::exit(1);
  }
  s.rig = *rig;
  std::mt19937 rng(20240601);
  std::uniform_real_distribution<double> xy(-1.8, 1.8), z(0.1, 2.3), speed(-2.0, 2.0);
  std::vector<Eigen::Vector3d> velocity_m_s;
  for (int m = 0; m < kMarkers; ++m) {
    s.mid.marker_in_world_m.emplace_back(xy(rng), xy(rng), z(rng));
    velocity_m_s.emplace_back(speed(rng), speed(rng), speed(rng));
  }
  const auto capsule = [](Eigen::Vector3d a, Eigen::Vector3d b, double r) {
    return mocap::simulators::Capsule{a, b, r};
  };
  s.mid.capsules = {
      capsule({0.0, 0.0, 0.95}, {0.0, 0.0, 1.45}, 0.15),  // torso
      capsule({0.0, 0.0, 1.55}, {0.0, 0.0, 1.7}, 0.1),    // head
      capsule({0.1, 0.0, 0.9}, {0.1, 0.0, 0.5}, 0.07),    // thighs
      capsule({-0.1, 0.0, 0.9}, {-0.1, 0.0, 0.5}, 0.07),
      capsule({0.1, 0.0, 0.5}, {0.1, 0.0, 0.08}, 0.05),  // shanks
      capsule({-0.1, 0.0, 0.5}, {-0.1, 0.0, 0.08}, 0.05),
      capsule({0.2, 0.0, 1.4}, {0.45, 0.0, 1.15}, 0.05),  // arms
      capsule({-0.2, 0.0, 1.4}, {-0.45, 0.0, 1.15}, 0.05),
      capsule({0.45, 0.0, 1.15}, {0.6, 0.1, 0.9}, 0.04),
      capsule({-0.45, 0.0, 1.15}, {-0.6, 0.1, 0.9}, 0.04),
  };
  for (int k = 0; k < kExposureSamples; ++k) {
    const double dt_s = ((k + 0.5) / kExposureSamples - 0.5) * kExposureS;
    SceneSnapshot sample = s.mid;
    for (int m = 0; m < kMarkers; ++m) {
      sample.marker_in_world_m[static_cast<std::size_t>(m)] +=
          velocity_m_s[static_cast<std::size_t>(m)] * dt_s;
    }
    s.samples.push_back(sample);
  }
  return s;
}

IrRenderer MakeRenderer(const Setup& s, const RenderOptions& options) {
  auto renderer = IrRenderer::Create(s.rig, options);
  if (!renderer.ok()) {
    std::fprintf(stderr, "renderer: %s\n", renderer.status().ToString().c_str());
    std::exit(1);
  }
  return std::move(renderer).value();
}

RenderOptions BenchmarkOptions() {
  RenderOptions options;  // defaults: Grey8, noise, strobes, 14 mm markers
  options.motion_blur_samples = kExposureSamples;
  return options;
}

void SetCounters(benchmark::State& state, std::int64_t frames, std::int64_t markers) {
  state.SetItemsProcessed(frames);
  state.counters["six_camera_sets_per_s"] =
      benchmark::Counter(static_cast<double>(frames) / 6.0, benchmark::Counter::kIsRate);
  state.counters["markers_per_frame"] =
      static_cast<double>(markers) / static_cast<double>(frames > 0 ? frames : 1);
}

void BM_RenderSixCameras(benchmark::State& state) {
  const Setup s = MakeSetup();
  const IrRenderer renderer = MakeRenderer(s, BenchmarkOptions());
  std::vector<IrImage> images(6);
  std::vector<CameraFrameTruth> truths(6);
  std::uint64_t frame = 0;
  std::int64_t frames = 0;
  std::int64_t markers = 0;
  for (auto _ : state) {
    for (int c = 0; c < 6; ++c) {
      renderer.Render(c, s.mid, s.samples, frame++, images[static_cast<std::size_t>(c)],
                      truths[static_cast<std::size_t>(c)]);
      markers += static_cast<std::int64_t>(truths[static_cast<std::size_t>(c)].markers.size());
    }
    benchmark::DoNotOptimize(images.data());
    benchmark::ClobberMemory();
    frames += 6;
  }
  SetCounters(state, frames, markers);
}
BENCHMARK(BM_RenderSixCameras)->Unit(benchmark::kMillisecond);

// The same with 16-bit frames (twice the bytes to copy).
void BM_RenderSixCamerasY16(benchmark::State& state) {
  const Setup s = MakeSetup();
  RenderOptions options = BenchmarkOptions();
  options.format = mocap::simulators::PixelFormat::kY16;
  const IrRenderer renderer = MakeRenderer(s, options);
  std::vector<IrImage> images(6);
  std::vector<CameraFrameTruth> truths(6);
  std::uint64_t frame = 0;
  std::int64_t frames = 0;
  std::int64_t markers = 0;
  for (auto _ : state) {
    for (int c = 0; c < 6; ++c) {
      renderer.Render(c, s.mid, s.samples, frame++, images[static_cast<std::size_t>(c)],
                      truths[static_cast<std::size_t>(c)]);
      markers += static_cast<std::int64_t>(truths[static_cast<std::size_t>(c)].markers.size());
    }
    benchmark::DoNotOptimize(images.data());
    benchmark::ClobberMemory();
    frames += 6;
  }
  SetCounters(state, frames, markers);
}
BENCHMARK(BM_RenderSixCamerasY16)->Unit(benchmark::kMillisecond);

// No markers, strobes or reflections: what the dark frame alone costs.
// Argument: bytes per pixel (1 = GREY, 2 = Y16).
void BM_BackgroundOnly(benchmark::State& state) {
  const Setup s = MakeSetup();
  RenderOptions options = BenchmarkOptions();
  options.strobe_ring_radius_m = 0.0;
  if (state.range(0) == 2) options.format = mocap::simulators::PixelFormat::kY16;
  const IrRenderer renderer = MakeRenderer(s, options);
  const SceneSnapshot empty;
  const SceneSnapshot samples[] = {empty};
  std::vector<IrImage> images(6);
  std::vector<CameraFrameTruth> truths(6);
  std::uint64_t frame = 0;
  std::int64_t frames = 0;
  for (auto _ : state) {
    for (int c = 0; c < 6; ++c) {
      renderer.Render(c, empty, samples, frame++, images[static_cast<std::size_t>(c)],
                      truths[static_cast<std::size_t>(c)]);
    }
    benchmark::DoNotOptimize(images.data());
    benchmark::ClobberMemory();
    frames += 6;
  }
  SetCounters(state, frames, 0);
}
BENCHMARK(BM_BackgroundOnly)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond);

// The bound for the background: six whole-frame memcpy calls from one
// source the size of the renderer's noise field (which the six cameras
// share), each at another offset, into six images.
void BM_MemcpySixFrames(benchmark::State& state) {
  const std::size_t frame_bytes = 1280u * 1024u * static_cast<std::size_t>(state.range(0));
  const std::size_t field_bytes = frame_bytes + frame_bytes / 4;
  const std::vector<std::uint8_t> source(field_bytes, 2);
  std::vector<std::vector<std::uint8_t>> images(6, std::vector<std::uint8_t>(frame_bytes));
  std::int64_t frames = 0;
  std::size_t offset = 0;
  for (auto _ : state) {
    for (int c = 0; c < 6; ++c) {
      std::memcpy(images[static_cast<std::size_t>(c)].data(), source.data() + offset, frame_bytes);
      offset = (offset + 40099) % (field_bytes - frame_bytes);
    }
    benchmark::DoNotOptimize(images.data());
    benchmark::ClobberMemory();
    frames += 6;
  }
  SetCounters(state, frames, 0);
}
BENCHMARK(BM_MemcpySixFrames)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond);

// Truth only (takes without images): visibility and projection.
void BM_TruthSixCameras(benchmark::State& state) {
  const Setup s = MakeSetup();
  RenderOptions options = BenchmarkOptions();
  options.noise.enabled = false;  // no noise field to build; truth ignores it
  const IrRenderer renderer = MakeRenderer(s, options);
  std::vector<CameraFrameTruth> truths(6);
  std::int64_t frames = 0;
  std::int64_t markers = 0;
  for (auto _ : state) {
    for (int c = 0; c < 6; ++c) {
      renderer.ComputeTruth(c, s.mid, truths[static_cast<std::size_t>(c)]);
      markers += static_cast<std::int64_t>(truths[static_cast<std::size_t>(c)].markers.size());
    }
    benchmark::DoNotOptimize(truths.data());
    frames += 6;
  }
  SetCounters(state, frames, markers);
}
BENCHMARK(BM_TruthSixCameras)->Unit(benchmark::kMicrosecond);

}  // namespace
