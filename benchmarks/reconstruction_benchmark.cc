// Reconstruction speed on simulated performer takes (six cameras, the
// 39-marker performer, 0.1 px detection noise, hardware sync).
//  - BM_RealtimeFrameSet: one frame set to labelled 3-D markers (rays,
//    correspondence, tracking, labelling), timed set by set over 10 s of
//    the routine at 120 fps; counters: median and 99th percentile latency
//    (us) and markers per set.
//  - BM_OfflineTake: a whole 10 s take at 240 fps reconstructed on one core,
//    markers only (tracking, labelling, gap filling) and with the skeleton
//    solved; counter x_realtime = take seconds / wall seconds.
#include <algorithm>
#include <chrono>
#include <vector>

#include <benchmark/benchmark.h>

#include "mocap/reconstruct/reconstruction.h"
#include "mocap/testing/performer_scene.h"

namespace {

using namespace mocap;

const testing::PerformerScene& Scene(double fps) {
  static testing::PerformerScene scene120 = [] {
    testing::PerformerSceneOptions options;
    options.start_s = 2.0;
    options.seconds = 10.0;
    options.fps = 120.0;
    return testing::MakePerformerScene(options).value();
  }();
  static testing::PerformerScene scene240 = [] {
    testing::PerformerSceneOptions options;
    options.start_s = 40.0;
    options.seconds = 10.0;
    options.fps = 240.0;
    return testing::MakePerformerScene(options).value();
  }();
  return fps > 200 ? scene240 : scene120;
}

void BM_RealtimeFrameSet(benchmark::State& state) {
  const testing::PerformerScene& scene = Scene(120.0);
  std::vector<double> latencies_us;
  double markers = 0.0;
  for (auto _ : state) {
    auto reconstructor = reconstruct::RealtimeReconstructor::Create(scene.rig, scene.marker_set, {});
    if (!reconstructor.ok()) {
      state.SkipWithError(reconstructor.status().ToString().c_str());
      return;
    }
    reconstruct::LabelledFrame out;
    latencies_us.clear();
    markers = 0.0;
    for (std::size_t f = 0; f < scene.frames.size(); ++f) {
      const auto start = std::chrono::steady_clock::now();
      reconstructor.value().Process(scene.frames[f], scene.times_s[f], out);
      const auto stop = std::chrono::steady_clock::now();
      latencies_us.push_back(std::chrono::duration<double, std::micro>(stop - start).count());
      markers += static_cast<double>(out.points.size());
      benchmark::DoNotOptimize(out.labels.data());
    }
  }
  std::sort(latencies_us.begin(), latencies_us.end());
  state.counters["median_us"] = latencies_us[latencies_us.size() / 2];
  state.counters["p99_us"] = latencies_us[latencies_us.size() * 99 / 100];
  state.counters["max_us"] = latencies_us.back();
  state.counters["markers_per_set"] = markers / static_cast<double>(scene.frames.size());
  state.counters["sets"] = static_cast<double>(scene.frames.size());
}
BENCHMARK(BM_RealtimeFrameSet)->Unit(benchmark::kMillisecond)->Iterations(3);

void BM_OfflineTake(benchmark::State& state) {
  const bool skeleton = state.range(0) != 0;
  const testing::PerformerScene& scene = Scene(240.0);
  reconstruct::ReconstructionOptions options;
  options.solve_skeleton = skeleton;
  double seconds = 0.0;
  int runs = 0;
  for (auto _ : state) {
    const auto start = std::chrono::steady_clock::now();
    auto result = reconstruct::ReconstructTake(scene.rig, scene.marker_set, scene.frames,
                                               scene.times_s, 240.0, options);
    seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    ++runs;
    if (!result.ok()) {
      state.SkipWithError(result.status().ToString().c_str());
      return;
    }
    benchmark::DoNotOptimize(result.value().trajectories.positions_m.data());
  }
  const double take_s = static_cast<double>(scene.frames.size()) / 240.0;
  state.counters["x_realtime"] = take_s / (seconds / runs);
  state.counters["take_s"] = take_s;
  state.SetLabel(skeleton ? "markers + skeleton" : "markers only");
}
BENCHMARK(BM_OfflineTake)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->Iterations(3);

}  // namespace
