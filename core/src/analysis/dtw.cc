// DTW as the paper's formula (2), computed along anti-diagonals.
//
// Why anti-diagonals: along a row, S(i,j) needs S(i,j-1), so a row-major DP
// is one long add+min dependency chain (about 4 cycles a cell whatever the
// SIMD width). The cells of one anti-diagonal k = i + j depend only on the
// diagonals k-1 and k-2, so a whole diagonal is computed with SIMD, and the
// per-cell cost becomes the throughput of sub/mul/add/sqrt/min. A is stored
// column-wise (one array per dimension) and B the same but reversed, so that
// along a diagonal both a_i and b_{k-i} are contiguous loads.
//
// Exactness: every cell is S = fl(d + min(three predecessors)); min is exact,
// so the value of a cell does not depend on the order cells are visited, and
// the full DTW and the pruned threshold query produce bit-identical values for
// every cell they both fill. The distance d(i,j) of a cell is always computed
// by the same SIMD instruction sequence (whole vectors only), so even a build
// that contracts mul+add into FMA gives each cell one value.
#include "mocap/core/analysis/dtw.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
// AVX (4 doubles) chosen at run time: the build targets baseline x86-64
// (SSE2), and the sqrt per cell, the main cost, has twice the throughput on
// 256-bit vectors. No FMA: a fused multiply-add would round differently from
// the SSE2 path, and DTW values should not depend on the machine.
#define MOCAP_DTW_AVX 1
#include <immintrin.h>
#define MOCAP_DTW_TARGET_AVX __attribute__((target("avx")))
#endif

namespace mocap::analysis {
namespace {

using Index = Eigen::Index;
constexpr double kInf = std::numeric_limits<double>::infinity();

// Slack on every pruning decision, so that pruning never changes an answer.
// A bound and the DP add the same non-negative terms in different orders
// (and the normalised query compares fl(D / (M + N)) <= T, not D against
// T * (M + N)); such sums of n terms differ by at most n units in the last
// place, relatively, so the threshold on the raw DP is widened by that much
// (with a floor), plus an absolute amount for subnormal values. The slack
// only makes pruning a little less eager.
double RelativeSlack(Index m, Index n) {
  return std::max(1e-12, 4.0 * std::numeric_limits<double>::epsilon() * static_cast<double>(m + n));
}
constexpr double kAbsoluteSlack = 1e-300;

// ---------------------------------------------------------------------------
// SIMD back ends. Every operation is the IEEE one lane by lane, so all back
// ends give bit-identical cell values.

#if defined(__SSE2__)
struct SimdSse2 {
  using V = __m128d;
  static constexpr int kWidth = 2;
  static V Load(const double* p) { return _mm_loadu_pd(p); }
  static void Store(double* p, V v) { _mm_storeu_pd(p, v); }
  static V Set1(double x) { return _mm_set1_pd(x); }
  static V Add(V a, V b) { return _mm_add_pd(a, b); }
  static V Sub(V a, V b) { return _mm_sub_pd(a, b); }
  static V Mul(V a, V b) { return _mm_mul_pd(a, b); }
  static V Min(V a, V b) { return _mm_min_pd(a, b); }
  static V Sqrt(V a) { return _mm_sqrt_pd(a); }
};
using SimdBaseline = SimdSse2;
#else
struct SimdScalar {
  using V = double;
  static constexpr int kWidth = 1;
  static V Load(const double* p) { return *p; }
  static void Store(double* p, V v) { *p = v; }
  static V Set1(double x) { return x; }
  static V Add(V a, V b) { return a + b; }
  static V Sub(V a, V b) { return a - b; }
  static V Mul(V a, V b) { return a * b; }
  static V Min(V a, V b) { return b < a ? b : a; }
  static V Sqrt(V a) { return std::sqrt(a); }
};
using SimdBaseline = SimdScalar;
#endif

#if defined(MOCAP_DTW_AVX)
// Only ever inlined into the MOCAP_DTW_TARGET_AVX entry points below.
struct SimdAvx {
  using V = __m256d;
  static constexpr int kWidth = 4;
  MOCAP_DTW_TARGET_AVX static V Load(const double* p) { return _mm256_loadu_pd(p); }
  MOCAP_DTW_TARGET_AVX static void Store(double* p, V v) { _mm256_storeu_pd(p, v); }
  MOCAP_DTW_TARGET_AVX static V Set1(double x) { return _mm256_set1_pd(x); }
  MOCAP_DTW_TARGET_AVX static V Add(V a, V b) { return _mm256_add_pd(a, b); }
  MOCAP_DTW_TARGET_AVX static V Sub(V a, V b) { return _mm256_sub_pd(a, b); }
  MOCAP_DTW_TARGET_AVX static V Mul(V a, V b) { return _mm256_mul_pd(a, b); }
  MOCAP_DTW_TARGET_AVX static V Min(V a, V b) { return _mm256_min_pd(a, b); }
  MOCAP_DTW_TARGET_AVX static V Sqrt(V a) { return _mm256_sqrt_pd(a); }
};

// MOCAP_DTW_SIMD=baseline in the environment forces the SSE2 kernels, to
// check on an AVX machine what a machine without AVX computes (the same).
bool CpuHasAvx() {
  static const bool has_avx = [] {
    const char* forced = std::getenv("MOCAP_DTW_SIMD");
    if (forced != nullptr && std::string_view(forced) == "baseline") return false;
    return __builtin_cpu_supports("avx") != 0;
  }();
  return has_avx;
}
#endif

// The widest vector of any back end, in doubles. The last vector of a
// diagonal reads and writes up to kMaxWidth - 1 rows past the band, so every
// buffer the sweep touches is padded by kMaxWidth.
constexpr int kMaxWidth = 4;

// ---------------------------------------------------------------------------
// Scalar point distance on row-major sequences, used by the lower bounds.
// Same operation order as the sweep: sum over k ascending of
// w_k * (diff * diff).

double PointDistance(const double* x, const double* y, int dims, const double* w) {
  double acc = 0.0;
  for (int k = 0; k < dims; ++k) {
    const double diff = x[k] - y[k];
    const double sq = diff * diff;
    acc = k == 0 ? (w ? w[0] * sq : sq) : acc + (w ? w[k] * sq : sq);
  }
  return std::sqrt(acc);
}

// max(a, b) as one instruction: a data-dependent branch here mispredicts,
// and compilers do not always pick maxsd for the ternary.
inline double Max(double a, double b) {
#if defined(__SSE2__)
  return _mm_cvtsd_f64(_mm_max_sd(_mm_set_sd(a), _mm_set_sd(b)));
#else
  return a > b ? a : b;
#endif
}

// ---------------------------------------------------------------------------
// Per-thread scratch, grown on demand, so a call allocates nothing once the
// thread has seen its longest sequences.

struct Workspace {
  std::vector<double> a_columns;   // dims * a_stride
  std::vector<double> b_columns;   // dims * b_stride, each column reversed
  std::vector<double> diagonals;   // 3 * diagonal_stride
  std::vector<double> envelope;    // lower and upper envelope, 2 * dims * rows
  std::vector<Index> deque;        // sliding min/max indices
  std::vector<double> rows_after;  // see PruneBounds
  std::vector<double> cols_after;
};

Workspace& ThreadWorkspace() {
  thread_local Workspace workspace;
  return workspace;
}

// The two sequences laid out for the diagonal sweep. Rows i index the
// shorter sequence ("a", m points) so that the diagonals are at most m long.
struct Prepared {
  Index m = 0;
  Index n = 0;
  Index radius = 0;  // band radius; m + n when there is no band
  int dims = 0;
  const double* a = nullptr;  // a[k * a_stride + i] = coordinate k of a_i
  const double* b = nullptr;  // b[k * b_stride + t] = coordinate k of b_{n-1-t}
  Index a_stride = 0;
  Index b_stride = 0;
  const double* weights = nullptr;  // dims values, or null for all 1
};

// Whether the weights can be dropped: w == 1 gives bit-identical distances
// (1 * x == x), and the unweighted kernel is faster.
bool AllOnes(const std::vector<double>& weights) {
  return std::all_of(weights.begin(), weights.end(), [](double w) { return w == 1.0; });
}

Index EffectiveRadius(const DtwOptions& options, Index m, Index n) {
  if (!options.sakoe_chiba_radius) return m + n;
  return std::min<Index>(*options.sakoe_chiba_radius, m + n);
}

// Cells inside the band: what a full DTW fills.
std::int64_t BandCells(Index m, Index n, Index radius) {
  if (radius >= std::max(m, n)) return static_cast<std::int64_t>(m) * n;
  std::int64_t cells = 0;
  for (Index i = 0; i < m; ++i) {
    const Index lo = std::max<Index>(0, i - radius);
    const Index hi = std::min<Index>(n - 1, i + radius);
    if (hi >= lo) cells += hi - lo + 1;
  }
  return cells;
}

Prepared Prepare(const PointSequence& x, const PointSequence& y, const DtwOptions& options,
                 Workspace& ws) {
  const bool swap = x.rows() > y.rows();
  const PointSequence& a = swap ? y : x;
  const PointSequence& b = swap ? x : y;
  Prepared p;
  p.m = a.rows();
  p.n = b.rows();
  p.dims = static_cast<int>(a.cols());
  p.radius = EffectiveRadius(options, p.m, p.n);
  // The padding is read by the extra lanes of a diagonal's last vector,
  // whose results are discarded, so it is left as it is (finite: zeros or
  // old coordinates) rather than cleared on every call.
  p.a_stride = p.m + kMaxWidth;
  p.b_stride = p.n + kMaxWidth;
  ws.a_columns.resize(static_cast<std::size_t>(p.dims * p.a_stride));
  ws.b_columns.resize(static_cast<std::size_t>(p.dims * p.b_stride));
  p.a = ws.a_columns.data();
  p.b = ws.b_columns.data();
  for (int k = 0; k < p.dims; ++k) {
    double* ac = ws.a_columns.data() + k * p.a_stride;
    for (Index i = 0; i < p.m; ++i) ac[i] = a(i, k);
    double* bc = ws.b_columns.data() + k * p.b_stride;
    for (Index j = 0; j < p.n; ++j) bc[p.n - 1 - j] = b(j, k);
  }
  p.weights = options.axis_weights.empty() || AllOnes(options.axis_weights)
                  ? nullptr
                  : options.axis_weights.data();
  return p;
}

// Fills rows [lo, hi] of diagonal k into cur (cur[i] = S(i, k - i)) from
// prev1 and prev2, the diagonals k-1 and k-2; t0 + i is the reversed-B index
// of b_{k-i}. Only whole vectors are computed and stored: the extra lanes of
// the last one read padding, and rows hi+1 .. hi+kWidth are reset to +inf
// afterwards (cheaper than a partial store). (Aligning the vectors to fixed
// row blocks, so that loads of the previous diagonal match its stores, was
// measured slower: the lane shuffles cost more than store forwarding.)
//
// A macro, expanded once per SIMD back end, because the AVX body must sit in
// a function compiled for AVX: a target attribute cannot be a template
// parameter, and clang rejects 256-bit vector values passed to or returned
// from helpers in a function without AVX, even when they would be inlined.
#define MOCAP_DTW_FILL_DIAGONAL(S)                                                   \
  /* Locals, not p.*: stores through cur could alias them as far as the */           \
  /* compiler knows, which would reload them in every iteration. */                  \
  const int dims = kDims > 0 ? kDims : p.dims;                                       \
  const double* const a = p.a;                                                       \
  const double* const b = p.b + t0;                                                  \
  const Index a_stride = p.a_stride;                                                 \
  const Index b_stride = p.b_stride;                                                 \
  constexpr int kFixedDims = kDims > 0 ? kDims : 1;                                  \
  S::V weight[kFixedDims];                                                           \
  for (int k = 0; k < kFixedDims; ++k) {                                             \
    weight[k] = S::Set1(kWeighted ? p.weights[k] : 1.0);                             \
  }                                                                                  \
  for (Index i = lo; i <= hi; i += S::kWidth) {                                      \
    S::V diff = S::Sub(S::Load(a + i), S::Load(b + i));                              \
    S::V acc = S::Mul(diff, diff);                                                   \
    if constexpr (kWeighted) acc = S::Mul(weight[0], acc);                           \
    for (int k = 1; k < dims; ++k) {                                                 \
      diff = S::Sub(S::Load(a + k * a_stride + i), S::Load(b + k * b_stride + i));   \
      S::V sq = S::Mul(diff, diff);                                                  \
      if constexpr (kWeighted) {                                                     \
        sq = S::Mul(kDims > 0 ? weight[k % kFixedDims] : S::Set1(p.weights[k]), sq); \
      }                                                                              \
      acc = S::Add(acc, sq);                                                         \
    }                                                                                \
    const S::V up = S::Load(prev1 + i - 1);   /* S(i-1, j) */                        \
    const S::V left = S::Load(prev1 + i);     /* S(i, j-1) */                        \
    const S::V diag = S::Load(prev2 + i - 1); /* S(i-1, j-1) */                      \
    S::Store(cur + i, S::Add(S::Sqrt(acc), S::Min(S::Min(up, left), diag)));         \
  }                                                                                  \
  S::Store(cur + hi + 1, S::Set1(kInf));

struct BaselineFiller {
  template <int kDims, bool kWeighted>
  static void Fill(const Prepared& p, Index lo, Index hi, Index t0, const double* prev1,
                   const double* prev2, double* cur) {
    MOCAP_DTW_FILL_DIAGONAL(SimdBaseline)
  }
};

#if defined(MOCAP_DTW_AVX)
struct AvxFiller {
  template <int kDims, bool kWeighted>
  MOCAP_DTW_TARGET_AVX static void Fill(const Prepared& p, Index lo, Index hi, Index t0,
                                        const double* prev1, const double* prev2, double* cur) {
    MOCAP_DTW_FILL_DIAGONAL(SimdAvx)
  }
};
#endif

#undef MOCAP_DTW_FILL_DIAGONAL

// A range [lo, hi] of rows on a diagonal; empty when lo > hi. The empty
// default is far out on both sides so that min/max of neighbouring spans
// (with +-1) ignore it.
struct Span {
  static constexpr Index kFar = std::numeric_limits<Index>::max() / 4;
  Index lo = kFar;
  Index hi = -kFar;
  bool empty() const { return lo > hi; }
};

// What the pruned sweep needs: the threshold on the raw DP and, for the rows
// and columns of the DP, lower bounds of what a path still pays after a cell
// (i, j): it visits every row after i and every column after j, so it pays
// at least rows_after[i + 1] and at least cols_after[j + 1].
struct PruneBounds {
  double limit = kInf;
  const double* rows_after = nullptr;  // m + 1 values, rows_after[m] = 0
  const double* cols_after = nullptr;  // n + 1 values, cols_after[n] = 0
};

struct DpResult {
  double value = kInf;  // S(M, N), or +inf when abandoned
  std::int64_t cells = 0;
  bool abandoned = false;
};

// The DP over the band. With kPrune, a cell is dead when its value plus what
// any path still pays after it exceeds the limit (the cumulative lower bound
// of the UCR suite, per cell). The dead cells at both ends of a diagonal are
// trimmed: the next diagonal fills only rows with a live predecessor, and
// the sweep stops when two consecutive diagonals have no live cell (a path
// steps from diagonal k to k+1 or k+2, so it cannot jump over two). This is
// exact for the threshold query: if D <= limit, every cell of an optimal path
// stays live and is filled with its true value (its optimal predecessor is
// live, so it is filled, and the others hold values >= their true ones);
// every cell holds a value >= its true one, so a pruned S(M,N) is either
// exact or > limit.
template <class Filler, int kDims, bool kWeighted, bool kPrune>
DpResult DiagonalDp(const Prepared& p, Workspace& ws, const PruneBounds& bounds) {
  // long-function: the DTW kernel's hot sweep (benchmarks/dtw_benchmark); its
  // buffer rotation and pruning state stay in registers as one loop.
  const Index m = p.m;
  const Index n = p.n;
  const Index r = p.radius;
  // Each diagonal buffer holds rows -kMaxWidth .. m + kMaxWidth - 1: a border
  // before row 0 (row -1 is read as the predecessor of row 0), and the
  // overhang of the last vector. Row 0 of each is 32-byte aligned.
  const Index stride = m + 2 * kMaxWidth + (kMaxWidth - m % kMaxWidth) % kMaxWidth;
  ws.diagonals.assign(static_cast<std::size_t>(3 * stride + kMaxWidth), kInf);
  double* base = ws.diagonals.data();
  base += (kMaxWidth - (reinterpret_cast<std::uintptr_t>(base) / sizeof(double)) % kMaxWidth) %
          kMaxWidth;
  double* cur = base + kMaxWidth;
  double* prev1 = cur + stride;    // diagonal k - 1
  double* prev2 = prev1 + stride;  // diagonal k - 2
  // Rows written on the diagonal each buffer holds (everything else is +inf),
  // and the live rows of the two previous diagonals.
  Span written_cur, written_prev1, written_prev2;
  Span live1;
  // S(0,0) = d(0,0): a zero "diagonal predecessor" (row -1 of diagonal -2)
  // for the first cell only.
  Span live2{-1, -1};
  prev2[-1] = 0.0;

  DpResult result;
  const Index last = m + n - 2;
  for (Index k = 0; k <= last; ++k) {
    // Band cells of this diagonal: 0 <= i < m, 0 <= j = k - i < n,
    // |i - j| = |2i - k| <= r.
    Span rows{std::max({Index{0}, k - (n - 1), (k - r + 1) >> 1}),
              std::min({m - 1, k, (k + r) >> 1})};
    if constexpr (kPrune) {
      rows.lo = std::max(rows.lo, std::min(live1.lo, live2.lo + 1));
      rows.hi = std::min(rows.hi, std::max(live1.hi + 1, live2.hi + 1));
    }
    // Restore +inf where this buffer's old diagonal (k - 3) was and the new
    // one is not, so that only rows of diagonal k are finite. Without
    // pruning, a non-empty band row range moves by at most one row per
    // diagonal and never back, so the reads of later diagonals reach at most
    // one row beyond it: the +inf at lo - 1 and hi + 1 stored with the fill
    // is enough. (Empty diagonals, every other one for radius 0, are
    // cleared in full.)
    if ((kPrune || rows.empty()) && !written_cur.empty()) {
      const Index clear_hi = rows.empty() ? written_cur.hi : std::min(written_cur.hi, rows.lo - 1);
      for (Index i = written_cur.lo; i <= clear_hi; ++i) cur[i] = kInf;
      const Index clear_lo = rows.empty() ? clear_hi + 1 : std::max(written_cur.lo, rows.hi + 1);
      for (Index i = clear_lo; i <= written_cur.hi; ++i) cur[i] = kInf;
    }
    written_cur = rows;

    if (!rows.empty()) {
      // n - 1 - k: the reversed-B index of row 0 on this diagonal.
      Filler::template Fill<kDims, kWeighted>(p, rows.lo, rows.hi, n - 1 - k, prev1, prev2, cur);
      if constexpr (!kPrune) cur[rows.lo - 1] = kInf;
      result.cells += rows.hi - rows.lo + 1;
    }
    if (k == 0) prev2[-1] = kInf;

    Span live = rows;
    if constexpr (kPrune) {
      const double* const rows_after = bounds.rows_after;
      const double* const cols_after = bounds.cols_after;
      const double limit = bounds.limit;
      auto dead = [&](Index i) {
        return cur[i] + std::max(rows_after[i + 1], cols_after[k - i + 1]) > limit;
      };
      while (live.lo <= live.hi && dead(live.lo)) ++live.lo;
      while (live.hi >= live.lo && dead(live.hi)) --live.hi;
      if (live.empty() && live1.empty()) {
        result.abandoned = k < last;
        return result;  // value stays +inf
      }
    }
    if (k == last) {
      result.value = rows.empty() ? kInf : cur[m - 1];
      return result;
    }
    // Rotate: the buffer of diagonal k - 2 is overwritten by diagonal k + 1.
    double* const recycled = prev2;
    prev2 = prev1;
    prev1 = cur;
    cur = recycled;
    const Span recycled_written = written_prev2;
    written_prev2 = written_prev1;
    written_prev1 = written_cur;
    written_cur = recycled_written;
    live2 = live1;
    live1 = live;
  }
  return result;
}

// The kernels, one per SIMD back end. `flatten` inlines the diagonal filler
// into the sweep (for AVX, only a caller compiled for AVX may inline it).
template <int kDims, bool kWeighted, bool kPrune>
__attribute__((flatten)) DpResult BaselineDp(const Prepared& p, Workspace& ws,
                                             const PruneBounds& bounds) {
  return DiagonalDp<BaselineFiller, kDims, kWeighted, kPrune>(p, ws, bounds);
}

#if defined(MOCAP_DTW_AVX)
template <int kDims, bool kWeighted, bool kPrune>
MOCAP_DTW_TARGET_AVX __attribute__((flatten)) DpResult AvxDp(const Prepared& p, Workspace& ws,
                                                             const PruneBounds& bounds) {
  return DiagonalDp<AvxFiller, kDims, kWeighted, kPrune>(p, ws, bounds);
}
#endif

template <int kDims, bool kWeighted, bool kPrune>
DpResult BestDp(const Prepared& p, Workspace& ws, const PruneBounds& bounds) {
#if defined(MOCAP_DTW_AVX)
  if (CpuHasAvx()) return AvxDp<kDims, kWeighted, kPrune>(p, ws, bounds);
#endif
  return BaselineDp<kDims, kWeighted, kPrune>(p, ws, bounds);
}

template <bool kPrune>
DpResult DispatchDp(const Prepared& p, Workspace& ws, const PruneBounds& bounds) {
  const bool weighted = p.weights != nullptr;
  switch (p.dims) {
    case 1:
      return weighted ? BestDp<1, true, kPrune>(p, ws, bounds)
                      : BestDp<1, false, kPrune>(p, ws, bounds);
    case 2:
      return weighted ? BestDp<2, true, kPrune>(p, ws, bounds)
                      : BestDp<2, false, kPrune>(p, ws, bounds);
    case 3:
      return weighted ? BestDp<3, true, kPrune>(p, ws, bounds)
                      : BestDp<3, false, kPrune>(p, ws, bounds);
    default:
      return weighted ? BestDp<0, true, kPrune>(p, ws, bounds)
                      : BestDp<0, false, kPrune>(p, ws, bounds);
  }
}

double Normalize(double raw, Index m, Index n, const DtwOptions& options) {
  return options.normalize_by_length ? raw / static_cast<double>(m + n) : raw;
}

// ---------------------------------------------------------------------------
// Bounds for the threshold query.

// The envelope of y seen from each row i of x: lower/upper[k * rows + i] =
// min/max of y(j, k) over the band window j in [i - r, i + r]. When every
// window is all of y (no band, or a wide one) one box is kept: `row_step` is
// 0 and the entries are lower/upper[k].
struct Envelope {
  const double* lower = nullptr;
  const double* upper = nullptr;
  Index row_step = 0;  // 1, or 0 for one global box
  Index dim_step = 0;
};

Envelope ComputeEnvelope(const PointSequence& y, Index rows, Index r, Workspace& ws) {
  const Index n = y.rows();
  const int dims = static_cast<int>(y.cols());
  Envelope env;
  if (r >= std::max(rows, n)) {
    ws.envelope.resize(static_cast<std::size_t>(2 * dims));
    double* lower = ws.envelope.data();
    double* upper = lower + dims;
    // Row by row: the per-dimension min/max chains are independent (a
    // column-wise reduction would be one serial chain per column).
    const double* yp = y.data();
    for (int k = 0; k < dims; ++k) lower[k] = upper[k] = yp[k];
    for (Index j = 1; j < n; ++j) {
      const double* point = yp + j * dims;
      for (int k = 0; k < dims; ++k) {
        lower[k] = std::min(lower[k], point[k]);
        upper[k] = std::max(upper[k], point[k]);
      }
    }
    env.lower = lower;
    env.upper = upper;
    env.row_step = 0;
    env.dim_step = 1;
    return env;
  }
  ws.envelope.resize(static_cast<std::size_t>(2 * dims * rows));
  ws.deque.resize(static_cast<std::size_t>(2 * n));
  double* lower = ws.envelope.data();
  double* upper = lower + dims * rows;
  Index* min_q = ws.deque.data();
  Index* max_q = min_q + n;
  for (int k = 0; k < dims; ++k) {
    // Monotone deques (Lemire's streaming min/max): both window ends only
    // move right as i grows, so each index is pushed and popped once.
    Index min_head = 0, min_tail = 0, max_head = 0, max_tail = 0;
    Index next = 0;  // next y index to push
    for (Index i = 0; i < rows; ++i) {
      const Index window_hi = std::min(n - 1, i + r);
      for (; next <= window_hi; ++next) {
        const double v = y(next, k);
        while (min_tail > min_head && y(min_q[min_tail - 1], k) >= v) --min_tail;
        min_q[min_tail++] = next;
        while (max_tail > max_head && y(max_q[max_tail - 1], k) <= v) --max_tail;
        max_q[max_tail++] = next;
      }
      const Index window_lo = i - r;
      // Never empty: the band is feasible (|rows - n| <= r), so i - r < n.
      assert(window_lo < n);
      while (min_q[min_head] < window_lo) ++min_head;
      while (max_q[max_head] < window_lo) ++max_head;
      lower[k * rows + i] = y(min_q[min_head], k);
      upper[k * rows + i] = y(max_q[max_head], k);
    }
  }
  env.lower = lower;
  env.upper = upper;
  env.row_step = 1;
  env.dim_step = rows;
  return env;
}

// Lower bounds of what a path pays in each row of x (x rows, y columns): row
// 0 pays d(0,0) (and d(0, ny-1) too if it is the only row), the last row
// d(mx-1, ny-1), and every row i between at least one cell of its band
// window, which costs at least the distance from x_i to the envelope of y
// over that window (|v - y_jk| >= the gap from v to [lo, hi], also after
// rounding). Fills after[i] = the sum over rows >= i (after[mx] = 0) and
// returns after[0], a lower bound of the whole DTW.
template <int kDims>
double RowBoundsImpl(const PointSequence& x, const PointSequence& y, Index r, const double* w,
                     Workspace& ws, std::vector<double>& after_storage) {
  const Index mx = x.rows();
  const Index ny = y.rows();
  const int dims = kDims > 0 ? kDims : static_cast<int>(x.cols());
  after_storage.resize(static_cast<std::size_t>(mx + 1));
  double* const after = after_storage.data();
  after[mx] = 0.0;
  after[0] = PointDistance(x.row(0).data(), y.row(0).data(), dims, w);
  if (mx == 1) {
    if (ny > 1) after[0] += PointDistance(x.row(0).data(), y.row(ny - 1).data(), dims, w);
    return after[0];
  }
  after[mx - 1] = PointDistance(x.row(mx - 1).data(), y.row(ny - 1).data(), dims, w);
  if (mx > 2) {
    const Envelope env = ComputeEnvelope(y, mx, r, ws);
    const double* const xp = x.data();
    for (Index i = 1; i + 1 < mx; ++i) {
      double acc = 0.0;
#pragma GCC unroll 4
      for (int k = 0; k < dims; ++k) {
        const double v = xp[i * dims + k];
        const Index e = k * env.dim_step + i * env.row_step;
        // The gap from v to [lower, upper], 0 inside.
        const double gap = Max(0.0, Max(env.lower[e] - v, v - env.upper[e]));
        const double sq = gap * gap;
        acc += w ? w[k] * sq : sq;
      }
      after[i] = std::sqrt(acc);
    }
  }
  for (Index i = mx - 1; i >= 0; --i) after[i] += after[i + 1];
  return after[0];
}

// Three dimensions (joint positions) get a loop the compiler unrolls.
double RowBounds(const PointSequence& x, const PointSequence& y, Index r, const double* w,
                 Workspace& ws, std::vector<double>& after) {
  return x.cols() == 3 ? RowBoundsImpl<3>(x, y, r, w, ws, after)
                       : RowBoundsImpl<0>(x, y, r, w, ws, after);
}

// An upper bound of the raw DTW (rows m <= cols n): the cost of the path
// nearest the straight line from (0,0) to (m-1,n-1), one cell per column,
// added in path order. The DP's D is at most this in floating point too
// (each S is fl(d + min(...)) and fl is monotone, so S of every cell on the
// path is at most the path's sum up to it). +inf if the path leaves the band;
// stops early (returning a value > stop) once the sum exceeds `stop`.
double LinearPathCost(const PointSequence& rows, const PointSequence& cols, Index r,
                      const double* w, double stop) {
  const Index m = rows.rows();
  const Index n = cols.rows();
  const int dims = static_cast<int>(rows.cols());
  if (n == 1) return PointDistance(rows.row(0).data(), cols.row(0).data(), dims, w);
  double sum = 0.0;
  for (Index j = 0; j < n && sum <= stop; ++j) {
    // Rounded; steps by 0 or 1 since m <= n, from 0 to m - 1.
    const Index i = (j * (m - 1) + (n - 1) / 2) / (n - 1);
    if (std::abs(i - j) > r) return kInf;
    sum += PointDistance(rows.row(i).data(), cols.row(j).data(), dims, w);
  }
  return sum;
}

// For messages: NaN, +inf, -inf, or the value with 6 significant digits.
std::string FormatValue(double v) {
  if (std::isnan(v)) return "NaN";
  if (std::isinf(v)) return v > 0 ? "+inf" : "-inf";
  char text[32];
  std::snprintf(text, sizeof(text), "%g", v);
  return text;
}

Status ValidateSequence(const PointSequence& s, const char* name) {
  if (s.rows() == 0) return InvalidArgumentError(std::string("sequence ") + name + " is empty");
  if (s.cols() == 0) {
    return InvalidArgumentError(std::string("sequence ") + name + " has no dimensions (0 columns)");
  }
  for (Index i = 0; i < s.rows(); ++i) {
    for (Index k = 0; k < s.cols(); ++k) {
      if (!std::isfinite(s(i, k))) {
        return InvalidArgumentError(std::string(name) + " row " + std::to_string(i) + " column " +
                                    std::to_string(k) + " is " + FormatValue(s(i, k)) +
                                    " (0-based indices)");
      }
    }
  }
  return Status::Ok();
}

}  // namespace

Status ValidateDtwInput(const PointSequence& a, const PointSequence& b, const DtwOptions& options) {
  MOCAP_RETURN_IF_ERROR(ValidateSequence(a, "A"));
  MOCAP_RETURN_IF_ERROR(ValidateSequence(b, "B"));
  if (a.cols() != b.cols()) {
    return InvalidArgumentError("A has " + std::to_string(a.cols()) + " dimensions, B has " +
                                std::to_string(b.cols()));
  }
  const auto& w = options.axis_weights;
  if (!w.empty()) {
    if (static_cast<Index>(w.size()) != a.cols()) {
      return InvalidArgumentError("axis_weights has " + std::to_string(w.size()) + " values for " +
                                  std::to_string(a.cols()) + " dimensions");
    }
    for (std::size_t k = 0; k < w.size(); ++k) {
      if (!std::isfinite(w[k]) || w[k] < 0) {
        return InvalidArgumentError("axis_weights[" + std::to_string(k) + "] is " +
                                    FormatValue(w[k]) + "; weights must be finite and >= 0");
      }
    }
  }
  if (options.sakoe_chiba_radius && *options.sakoe_chiba_radius < 0) {
    return InvalidArgumentError("sakoe_chiba_radius is " +
                                std::to_string(*options.sakoe_chiba_radius) + "; it must be >= 0");
  }
  return Status::Ok();
}

Result<double> Dtw(const PointSequence& a, const PointSequence& b, const DtwOptions& options) {
  MOCAP_RETURN_IF_ERROR(ValidateDtwInput(a, b, options));
  return DtwUnchecked(a, b, options);
}

double DtwUnchecked(const PointSequence& a, const PointSequence& b, const DtwOptions& options) {
  assert(ValidateDtwInput(a, b, options).ok());
  const Index m = a.rows();
  const Index n = b.rows();
  if (std::abs(m - n) > EffectiveRadius(options, m, n)) return kInf;
  Workspace& ws = ThreadWorkspace();
  const Prepared p = Prepare(a, b, options, ws);
  return Normalize(DispatchDp<false>(p, ws, PruneBounds{}).value, m, n, options);
}

bool DtwWithin(const PointSequence& a, const PointSequence& b, double threshold,
               const DtwOptions& options, DtwQueryStats* stats) {
  assert(ValidateDtwInput(a, b, options).ok());
  const Index m = a.rows();
  const Index n = b.rows();
  const Index r = EffectiveRadius(options, m, n);
  DtwQueryStats local;
  DtwQueryStats& s = stats ? *stats : local;
  ++s.queries;
  s.cells_total += BandCells(m, n, r);

  // Answers that need no DP: D >= 0 is never <= a negative (or NaN)
  // threshold, anything is <= +inf, and a band that admits no path gives
  // D = +inf.
  if (!(threshold >= 0.0) || threshold == kInf || std::abs(m - n) > r) {
    ++s.decided_by_lower_bound;
    if (threshold == kInf) ++s.decided_by_upper_bound;
    return threshold == kInf;
  }
  const double scale = options.normalize_by_length ? static_cast<double>(m + n) : 1.0;
  PruneBounds bounds;
  bounds.limit = threshold * scale * (1.0 + RelativeSlack(m, n)) + kAbsoluteSlack;
  const int dims = static_cast<int>(a.cols());
  const double* w = options.axis_weights.empty() || AllOnes(options.axis_weights)
                        ? nullptr
                        : options.axis_weights.data();

  // Cheapest first: both corner cells are on every path (one cell if 1x1).
  double corners = PointDistance(a.row(0).data(), b.row(0).data(), dims, w);
  if (m + n > 2) corners += PointDistance(a.row(m - 1).data(), b.row(n - 1).data(), dims, w);
  if (corners > bounds.limit) {
    ++s.decided_by_lower_bound;
    return false;
  }
  // In the orientation of the DP: rows = the shorter sequence, as Prepare
  // chooses.
  const bool swap = m > n;
  const PointSequence& rows = swap ? b : a;
  const PointSequence& cols = swap ? a : b;
  // A path within the threshold answers "yes". The slack (which the raw
  // comparison does not need) covers the rounding of fl(D / (M + N)).
  const double yes_limit = threshold * scale * (1.0 - RelativeSlack(m, n));
  if (LinearPathCost(rows, cols, r, w, yes_limit) <= yes_limit) {
    ++s.decided_by_lower_bound;
    ++s.decided_by_upper_bound;
    return true;
  }
  // Then the envelope bounds; they also feed the pruning.
  Workspace& ws = ThreadWorkspace();
  if (RowBounds(rows, cols, r, w, ws, ws.rows_after) > bounds.limit ||
      RowBounds(cols, rows, r, w, ws, ws.cols_after) > bounds.limit) {
    ++s.decided_by_lower_bound;
    return false;
  }
  bounds.rows_after = ws.rows_after.data();
  bounds.cols_after = ws.cols_after.data();

  const Prepared p = Prepare(rows, cols, options, ws);
  const DpResult dp = DispatchDp<true>(p, ws, bounds);
  s.cells_computed += dp.cells;
  if (dp.abandoned) ++s.abandoned_early;
  return Normalize(dp.value, m, n, options) <= threshold;
}

}  // namespace mocap::analysis
