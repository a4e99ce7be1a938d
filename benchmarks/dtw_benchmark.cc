// DTW speed: the diagonal-sweep DTW of core against the obvious full-matrix
// implementation on the same random-walk 3-D sequences, and the threshold
// query (lower bounds, pruning, early abandon) on a clustering-like
// all-pairs workload against answering the same queries with the full DTW.
//
//   ./build/benchmarks/dtw_benchmark
//
// Counters: cells_per_s (DP cells per second), s_per_cell (printed with an SI
// prefix, "n" = ns, "p" = ps), and for the query skipped_cells (1 - cells
// computed / cells a full DTW fills) and, as fractions of the queries,
// no_by_bound (a lower bound above the threshold), yes_by_path (a path within
// it), abandoned (the DP gave up) and within (the answer was "yes").
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <random>
#include <vector>

#include "mocap/core/analysis/dtw.h"

namespace {

using mocap::analysis::DtwOptions;
using mocap::analysis::DtwQueryStats;
using mocap::analysis::PointSequence;

// A joint-like trajectory: a random walk with 1 cm steps per axis (metres).
PointSequence RandomWalk(std::mt19937& rng, int length) {
  std::normal_distribution<double> step(0.0, 0.01);
  PointSequence s(length, 3);
  s.row(0) << step(rng), step(rng), step(rng);
  for (int i = 1; i < length; ++i) {
    for (int k = 0; k < 3; ++k) s(i, k) = s(i - 1, k) + step(rng);
  }
  return s;
}

// The baseline: what one writes from the formula, with an (M+1) x (N+1)
// matrix of doubles, +inf borders and std::min.
double NaiveDtw(const PointSequence& a, const PointSequence& b) {
  const Eigen::Index m = a.rows();
  const Eigen::Index n = b.rows();
  const Eigen::Index cols = n + 1;
  std::vector<double> s((m + 1) * cols, std::numeric_limits<double>::infinity());
  s[0] = 0.0;
  for (Eigen::Index i = 1; i <= m; ++i) {
    for (Eigen::Index j = 1; j <= n; ++j) {
      double sum = 0.0;
      for (Eigen::Index k = 0; k < a.cols(); ++k) {
        const double diff = a(i - 1, k) - b(j - 1, k);
        sum += diff * diff;
      }
      s[i * cols + j] =
          std::sqrt(sum) +
          std::min(std::min(s[(i - 1) * cols + j], s[(i - 1) * cols + j - 1]), s[i * cols + j - 1]);
    }
  }
  return s[m * cols + n];
}

// Several pairs per size, cycled, so that one pair's branch pattern is not
// learnt by the predictor.
struct Pairs {
  std::vector<PointSequence> a, b;
};

Pairs MakePairs(int m, int n) {
  std::mt19937 rng(static_cast<std::uint32_t>(1000 * m + n));
  Pairs pairs;
  for (int p = 0; p < 8; ++p) {
    pairs.a.push_back(RandomWalk(rng, m));
    pairs.b.push_back(RandomWalk(rng, n));
  }
  return pairs;
}

void SetCellCounters(benchmark::State& state, std::int64_t cells_per_iteration) {
  const double cells = static_cast<double>(cells_per_iteration);
  state.counters["cells_per_s"] =
      benchmark::Counter(cells, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["s_per_cell"] = benchmark::Counter(
      cells, benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}

template <double (*kDtw)(const PointSequence&, const PointSequence&)>
void BM_FullDtw(benchmark::State& state) {
  const int m = static_cast<int>(state.range(0));
  const int n = static_cast<int>(state.range(1));
  const Pairs pairs = MakePairs(m, n);
  // Both implementations must agree, or the comparison means nothing.
  for (std::size_t p = 0; p < pairs.a.size(); ++p) {
    const double fast = mocap::analysis::DtwUnchecked(pairs.a[p], pairs.b[p]);
    const double naive = NaiveDtw(pairs.a[p], pairs.b[p]);
    if (std::abs(fast - naive) > 1e-9 * naive) {
      std::fprintf(stderr, "DTW mismatch: %.17g vs %.17g\n", fast, naive);
      std::abort();
    }
  }
  std::size_t p = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(kDtw(pairs.a[p], pairs.b[p]));
    p = (p + 1) % pairs.a.size();
  }
  SetCellCounters(state, static_cast<std::int64_t>(m) * n);
}

double CoreDtw(const PointSequence& a, const PointSequence& b) {
  return mocap::analysis::DtwUnchecked(a, b);
}

void SizeArgs(benchmark::internal::Benchmark* b) {
  b->Args({30, 30})->Args({100, 100})->Args({300, 300})->Args({60, 300});
}

BENCHMARK(BM_FullDtw<CoreDtw>)->Name("BM_Dtw")->Apply(SizeArgs);
BENCHMARK(BM_FullDtw<NaiveDtw>)->Name("BM_NaiveDtw")->Apply(SizeArgs);

// The clustering workload: 200 segments of 30-150 frames, every pair asked
// "within the threshold?", the threshold being the median pairwise distance.
struct Workload {
  std::vector<PointSequence> segments;
  DtwOptions options;
  double threshold = 0.0;
  std::int64_t within = 0;  // answers "yes", from the full DTW
};

const Workload& GetWorkload(bool normalize) {
  static Workload workloads[2];
  Workload& w = workloads[normalize ? 1 : 0];
  if (!w.segments.empty()) return w;
  std::mt19937 rng(42);
  std::uniform_int_distribution<int> length(30, 150);
  for (int s = 0; s < 200; ++s) w.segments.push_back(RandomWalk(rng, length(rng)));
  w.options.normalize_by_length = normalize;
  std::vector<double> distances;
  for (std::size_t i = 0; i < w.segments.size(); ++i) {
    for (std::size_t j = i + 1; j < w.segments.size(); ++j) {
      distances.push_back(mocap::analysis::DtwUnchecked(w.segments[i], w.segments[j], w.options));
    }
  }
  std::vector<double> sorted = distances;
  std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
  w.threshold = sorted[sorted.size() / 2];
  for (double d : distances) w.within += d <= w.threshold ? 1 : 0;
  return w;
}

void BM_AllPairsQuery(benchmark::State& state) {
  const Workload& w = GetWorkload(state.range(0) != 0);
  DtwQueryStats stats;
  for (auto _ : state) {
    std::int64_t within = 0;
    for (std::size_t i = 0; i < w.segments.size(); ++i) {
      for (std::size_t j = i + 1; j < w.segments.size(); ++j) {
        within +=
            mocap::analysis::DtwWithin(w.segments[i], w.segments[j], w.threshold, w.options, &stats)
                ? 1
                : 0;
      }
    }
    if (within != w.within) {
      std::fprintf(stderr, "DtwWithin disagrees with the full DTW: %lld vs %lld\n",
                   static_cast<long long>(within), static_cast<long long>(w.within));
      std::abort();
    }
  }
  const double queries = static_cast<double>(stats.queries);
  state.counters["pairs"] = static_cast<double>(stats.queries / state.iterations());
  state.counters["skipped_cells"] =
      1.0 - static_cast<double>(stats.cells_computed) / static_cast<double>(stats.cells_total);
  // decided_by_lower_bound counts every answer found before the DP; the
  // "yes" ones came from a path within the threshold.
  state.counters["no_by_bound"] =
      static_cast<double>(stats.decided_by_lower_bound - stats.decided_by_upper_bound) / queries;
  state.counters["yes_by_path"] = static_cast<double>(stats.decided_by_upper_bound) / queries;
  state.counters["abandoned"] = static_cast<double>(stats.abandoned_early) / queries;
  state.counters["within"] = static_cast<double>(w.within) / (queries / state.iterations());
}

// The same queries answered with the full DTW, for the speed-up.
void BM_AllPairsFullDtw(benchmark::State& state) {
  const Workload& w = GetWorkload(state.range(0) != 0);
  for (auto _ : state) {
    std::int64_t within = 0;
    for (std::size_t i = 0; i < w.segments.size(); ++i) {
      for (std::size_t j = i + 1; j < w.segments.size(); ++j) {
        within +=
            mocap::analysis::DtwUnchecked(w.segments[i], w.segments[j], w.options) <= w.threshold
                ? 1
                : 0;
      }
    }
    benchmark::DoNotOptimize(within);
  }
}

BENCHMARK(BM_AllPairsQuery)->ArgName("normalize")->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_AllPairsFullDtw)->ArgName("normalize")->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

}  // namespace
