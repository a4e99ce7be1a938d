// Throughput of the HTR reader and writer and of the analysis core's input
// (joint trajectories in the body frame) on a generated 30-segment motion,
// 10 s at 120 Hz: the size of one calisthenics exercise.
#include <benchmark/benchmark.h>

#include <cstdlib>

#include "mocap/core/htr.h"
#include "mocap/core/kinematics.h"
#include "mocap/testing/random_motion.h"

namespace {

const mocap::Motion& SampleMotion() {
  static const mocap::Motion motion = [] {
    mocap::testing::RandomMotionOptions options;
    options.num_segments = 30;
    options.num_frames = 1200;
    return mocap::testing::RandomMotion(42, options);
  }();
  return motion;
}

void BM_FormatHtr(benchmark::State& state) {
  std::size_t bytes = 0;
  for (auto _ : state) {
    auto text = mocap::FormatHtr(SampleMotion());
    if (!text.ok()) std::abort();
    bytes = text->size();
    benchmark::DoNotOptimize(text->data());
  }
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * bytes));
}
BENCHMARK(BM_FormatHtr)->Unit(benchmark::kMillisecond);

void BM_ParseHtr(benchmark::State& state) {
  const std::string text = *mocap::FormatHtr(SampleMotion());
  for (auto _ : state) {
    auto loaded = mocap::ParseHtr(text, "bench.htr");
    if (!loaded.ok()) std::abort();
    benchmark::DoNotOptimize(loaded->motion.num_frames());
  }
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * text.size()));
}
BENCHMARK(BM_ParseHtr)->Unit(benchmark::kMillisecond);

void BM_JointTrajectoriesRootFrame(benchmark::State& state) {
  for (auto _ : state) {
    auto t = mocap::ComputeJointTrajectories(SampleMotion(), mocap::TrajectoryFrame::kRoot);
    benchmark::DoNotOptimize(t->positions_m.data());
  }
  state.SetItemsProcessed(state.iterations() * SampleMotion().num_frames());
}
BENCHMARK(BM_JointTrajectoriesRootFrame)->Unit(benchmark::kMillisecond);

}  // namespace
