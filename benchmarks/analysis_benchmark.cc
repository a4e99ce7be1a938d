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

// Pairwise DTW for the clustering below, counting what the threshold query
// saves during the paper's Fig. 6 clustering of real segments.
class CountingDtw : public PairwiseDistance {
 public:
  CountingDtw(const std::vector<PointSequence>* items, DtwOptions options)
      : items_(items), options_(std::move(options)) {}
  int size() const override { return static_cast<int>(items_->size()); }
  double Distance(int i, int j) override {
    return DtwUnchecked((*items_)[i], (*items_)[j], options_);
  }
  bool Within(int i, int j, double t) override {
    return DtwWithin((*items_)[i], (*items_)[j], t, options_, &stats_);
  }
  DtwQueryStats stats_;

 private:
  const std::vector<PointSequence>* items_;
  DtwOptions options_;
};

void BM_ClusteringThresholdQuerySavings(benchmark::State& state) {
  MotionTrajectories take;
  if (!LoadTake("13_29", &take)) {
    state.SkipWithError("cmu_calisthenics not found; set MOCAP_SHARED_DIR");
    return;
  }
  // Each paper part clustered on its own, as MotionLibrary::Build does.
  const LibraryOptions options = DefaultLibraryOptions();
  std::vector<std::vector<PointSequence>> parts;
  for (BodyPart part : kPaperBodyParts) {
    const PointSequence& trajectory = take.parts[static_cast<int>(part)];
    auto cut = SegmentTrajectory(trajectory, take.frame_rate_hz, options.segmentation);
    if (!cut.ok()) std::abort();
    parts.emplace_back();
    for (const FrameRange& r : cut->Segments()) {
      parts.back().push_back(trajectory.middleRows(r.begin, r.size()));
    }
  }
  double skipped = 0.0;
  double by_bound = 0.0;
  for (auto _ : state) {
    DtwQueryStats total;
    for (const auto& segments : parts) {
      CountingDtw distance(&segments, options.dtw);
      auto threshold = ThresholdFromNearestNeighbours(distance, options.threshold_quantile);
      auto clustering = ClusterItems(distance, {ClusteringMethod::kPaper, *threshold});
      if (!clustering.ok()) std::abort();
      total.queries += distance.stats_.queries;
      total.decided_by_lower_bound += distance.stats_.decided_by_lower_bound;
      total.cells_total += distance.stats_.cells_total;
      total.cells_computed += distance.stats_.cells_computed;
    }
    skipped = 1.0 - static_cast<double>(total.cells_computed) /
                        static_cast<double>(std::max<std::int64_t>(1, total.cells_total));
    by_bound = static_cast<double>(total.decided_by_lower_bound) /
               static_cast<double>(std::max<std::int64_t>(1, total.queries));
  }
  state.counters["cells_skipped"] = skipped;
  state.counters["decided_by_bounds"] = by_bound;
}
BENCHMARK(BM_ClusteringThresholdQuerySavings)->Unit(benchmark::kMillisecond);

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
