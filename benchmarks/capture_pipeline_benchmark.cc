// Latency of the capture pipeline: from the last frame of a set arriving to
// the set being ready (detections of all its frames done), six simulated
// cameras of 1280x1024 delivering in real time at 120 fps, as a live session.
// Reported as counters (median and 99th percentile, microseconds).
#include <chrono>
#include <memory>
#include <thread>

#include <benchmark/benchmark.h>

#include "mocap/capture/pipeline.h"
#include "mocap/simulators/props.h"
#include "mocap/simulators/simulated_camera.h"
#include "mocap/simulators/virtual_rig.h"

namespace {

using namespace mocap;

void BM_PipelineLatencySixCameras(benchmark::State& state) {
  const double seconds = 2.0;
  auto rig = simulators::MakeVirtualRig();
  simulators::WandOptions wand;
  wand.duration_s = seconds;
  auto track = simulators::MakeWandTrack(wand);
  simulators::SimulationOptions sim;
  sim.timing.frame_rate_hz = 120.0;
  auto take = simulators::SimulatedFrameSource::Create(rig.value(), track.value(), sim);
  if (!take.ok()) {
    state.SkipWithError(take.status().ToString().c_str());
    return;
  }
  std::shared_ptr<const simulators::SimulatedFrameSource> shared(std::move(take).value());
  capture::PipelineStats stats;
  for (auto _ : state) {
    auto cameras = simulators::MakeSimulatedCameras(shared, simulators::Pacing::kRealTime);
    std::vector<std::unique_ptr<capture::FrameSource>> sources;
    for (auto& camera : cameras.value()) sources.push_back(std::move(camera));
    capture::PipelineOptions options;
    options.sync.frame_rate_hz = 120.0;
    auto pipeline = capture::CapturePipeline::Create(std::move(sources), options,
                                                     [](const capture::FrameSet&) { return Status::Ok(); });
    if (!pipeline.ok() || !(*pipeline)->Start().ok()) {
      state.SkipWithError("pipeline did not start");
      return;
    }
    while (!(*pipeline)->finished()) std::this_thread::sleep_for(std::chrono::milliseconds(10));
    (*pipeline)->Stop();
    stats = (*pipeline)->Stats();
  }
  std::int64_t drops = 0;
  for (const auto& camera : stats.cameras) drops += camera.queue_drops;
  state.counters["latency_median_us"] = stats.latency_median_us;
  state.counters["latency_p99_us"] = stats.latency_p99_us;
  state.counters["sets"] = static_cast<double>(stats.sets);
  state.counters["partial_sets"] = static_cast<double>(stats.sync.partial_sets);
  state.counters["queue_drops"] = static_cast<double>(drops);
}
BENCHMARK(BM_PipelineLatencySixCameras)->Iterations(1)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
