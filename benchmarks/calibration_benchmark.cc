// Wand calibration of six cameras from 3000 wand frames (25 s at 120 fps):
// wand identification, initialisation and the bundle adjustment with its
// outlier rounds, from the virtual rig's exact projections plus 0.1 px noise
// (per axis) and 2% displaced detections. Counters: iterations, rounds,
// reprojection RMS, and the worst camera centre error against the truth.
#include <cmath>
#include <memory>
#include <span>
#include <random>

#include <benchmark/benchmark.h>

#include "mocap/calib/geometry.h"
#include "mocap/calib/rig_calibration.h"
#include "mocap/calib/wand_identification.h"
#include "mocap/simulators/props.h"
#include "mocap/simulators/virtual_rig.h"

namespace {

using namespace mocap;

struct Scene {
  calib::Rig truth;
  calib::WandGeometry wand;
  std::vector<calib::BlobFrame> frames;
};

Scene MakeScene(int frame_count, double rate_hz) {
  Scene scene;
  scene.truth = simulators::MakeVirtualRig().value();
  simulators::WandOptions options;
  options.duration_s = frame_count / rate_hz;
  auto track = simulators::MakeWandTrack(options).value();
  scene.wand.marker_positions_m = options.marker_positions_m;
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, 0.1);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  simulators::SceneSnapshot snapshot;
  for (int f = 0; f < frame_count; ++f) {
    track.SnapshotAt(f / rate_hz, snapshot);
    calib::BlobFrame frame;
    frame.frame = f;
    for (std::size_t c = 0; c < scene.truth.cameras.size(); ++c) {
      const auto& camera = scene.truth.cameras[c];
      calib::CameraBlobs view;
      view.camera = static_cast<int>(c);
      for (const auto& marker : snapshot.marker_in_world_m) {
        auto pixel = camera.model.Project(camera.cam_from_world * marker);
        if (!pixel || !camera.model.InImage(*pixel)) continue;
        Eigen::Vector2d observed = *pixel + Eigen::Vector2d(noise(rng), noise(rng));
        if (unit(rng) < 0.02) observed += Eigen::Vector2d(5.0 + 20.0 * unit(rng), 5.0 * unit(rng));
        view.blobs_px.push_back(observed);
      }
      frame.views.push_back(std::move(view));
    }
    scene.frames.push_back(std::move(frame));
  }
  return scene;
}

void BM_WandCalibrationSixCameras(benchmark::State& state) {
  const Scene scene = MakeScene(static_cast<int>(state.range(0)), 120.0);
  std::vector<calib::RigCamera> cameras = scene.truth.cameras;
  for (auto& camera : cameras) camera.cam_from_world = RigidTransform::Identity();
  calib::RigSolveOptions options;
  options.threads = static_cast<int>(state.range(1));
  calib::RigCalibrationResult last;
  for (auto _ : state) {
    const calib::WandIdentification found =
        calib::IdentifyWand(scene.frames, static_cast<int>(cameras.size()), scene.wand);
    auto result = calib::CalibrateRigFromWand(cameras, found.observations, scene.wand, options);
    if (!result.ok()) {
      state.SkipWithError(result.status().ToString().c_str());
      return;
    }
    last = std::move(result).value();
  }
  std::vector<Eigen::Vector3d> a, b;
  for (std::size_t c = 0; c < cameras.size(); ++c) {
    a.push_back(last.rig.cameras[c].cam_from_world.Inverse().translation_m());
    b.push_back(scene.truth.cameras[c].cam_from_world.Inverse().translation_m());
  }
  const auto align = calib::AlignPoints(a, b, false);
  double worst_mm = 0.0;
  for (std::size_t c = 0; c < a.size(); ++c) worst_mm = std::max(worst_mm, 1000.0 * (align->Apply(a[c]) - b[c]).norm());
  state.counters["iterations"] = last.iterations;
  state.counters["rounds"] = last.rounds;
  state.counters["rms_px"] = last.rms_reprojection_px;
  state.counters["worst_centre_mm"] = worst_mm;
  state.counters["frames"] = static_cast<double>(last.frames_used);
  // The same figures with the true rig on the same detections: the floor the
  // detection noise sets.
  const calib::WandIdentification found =
      calib::IdentifyWand(scene.frames, static_cast<int>(cameras.size()), scene.wand);
  std::unique_ptr<bool[]> inlier(new bool[last.outlier.size()]);
  for (std::size_t i = 0; i < last.outlier.size(); ++i) inlier[i] = !last.outlier[i];
  const calib::PropFigures truth = calib::MeasurePropFigures(
      scene.truth, found.observations, &scene.wand, std::span<const bool>(inlier.get(), last.outlier.size()));
  state.counters["ray_mm"] = last.mean_ray_error_mm;
  state.counters["truth_ray_mm"] = truth.mean_ray_error_mm;
  state.counters["wand_std_mm"] = last.wand_length_std_mm.value_or(0.0);
  state.counters["truth_wand_std_mm"] = truth.wand_length_std_mm.value_or(0.0);
}
BENCHMARK(BM_WandCalibrationSixCameras)
    ->Args({3000, 1})
    ->Args({3000, 2})
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1)
    ->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
