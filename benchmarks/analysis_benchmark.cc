// The analysis core on the real CMU calisthenics (../shared/data): clustering
// all segments of one body part of 13_29, and a full library build over both
// sequences (what `mocap db build` does before writing). Peak memory is
// reported as a counter (getrusage max RSS of the process).
#include <benchmark/benchmark.h>
#include <sys/resource.h>

#include <cstdlib>
#include <string>

#include "mocap/core/analysis/labels.h"
#include "mocap/core/analysis/motion_library.h"
#include "mocap/core/asf_amc.h"

namespace {

using namespace mocap;            // NOLINT
using namespace mocap::analysis;  // NOLINT

std::string DataDir() {
  const char* shared = std::getenv("MOCAP_SHARED_DIR");
  return std::string(shared ? shared : "../shared") + "/data/cmu_calisthenics/";
}

bool LoadTake(const std::string& take, MotionTrajectories* out) {
  const std::string d = DataDir();
  auto motion = ReadAsfAmc(d + "13.asf", d + take + ".amc");
  if (!motion.ok()) return false;
  auto t = ExtractTrajectories(motion->motion, take, d + take + ".amc");
  if (!t.ok()) return false;
  auto labels = ReadFrameLabels(d + take + ".labels.txt", d + "BehaviorNames.txt", 12, t->num_frames);
  if (!labels.ok()) return false;
  t->labels = *labels;
  *out = std::move(*t);
  return true;
}

double MaxRssMb() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return usage.ru_maxrss / 1024.0;
}

void BM_ClusterLeftWrist13_29(benchmark::State& state) {
  MotionTrajectories take;
  if (!LoadTake("13_29", &take)) {
    state.SkipWithError("cmu_calisthenics not found; set MOCAP_SHARED_DIR");
    return;
  }
  LibraryOptions options = DefaultLibraryOptions();
  options.parts = {BodyPart::kLeftWrist};
  int segments = 0;
  for (auto _ : state) {
    auto library = MotionLibrary::Build({take}, options);
    if (!library.ok()) std::abort();
    segments = static_cast<int>(library->parts()[0].segments.size());
  }
  state.counters["segments"] = segments;
}
BENCHMARK(BM_ClusterLeftWrist13_29)->Unit(benchmark::kMillisecond);

void BM_FullBuildBothSequences(benchmark::State& state) {
  MotionTrajectories a;
  MotionTrajectories b;
  if (!LoadTake("13_29", &a) || !LoadTake("13_30", &b)) {
    state.SkipWithError("cmu_calisthenics not found; set MOCAP_SHARED_DIR");
    return;
  }
  for (auto _ : state) {
    auto library = MotionLibrary::Build({a, b}, DefaultLibraryOptions());
    if (!library.ok()) std::abort();
    benchmark::DoNotOptimize(library->parts().size());
  }
  state.counters["max_rss_MB"] = MaxRssMb();
}
BENCHMARK(BM_FullBuildBothSequences)->Unit(benchmark::kMillisecond);

}  // namespace
