// Dynamic time warping as the paper's formula (2): the sum, along one warping
// path shared by all dimensions, of the Euclidean distances between points
// ("dependent" multivariate DTW, the EU column of
// ../shared/reference/dtw_reference_values.md):
//   S(1,1) = d(1,1),  S(i,j) = d(i,j) + min(S(i-1,j), S(i-1,j-1), S(i,j-1)),
//   D(A,B) = S(M,N),  d(i,j) = |a_i - b_j|.
#pragma once

#include <cstdint>
#include <optional>
#include <vector>

#include "mocap/core/analysis/point_sequence.h"
#include "mocap/core/status.h"

namespace mocap::analysis {

struct DtwOptions {
  // Sakoe-Chiba band: cells with |i - j| <= radius only (tslearn's
  // sakoe_chiba_radius convention). When the lengths differ by more than the
  // radius no path exists and the distance is +inf. nullopt: no band.
  std::optional<int> sakoe_chiba_radius;
  // Divide D by (M + N), so long and short segments compare fairly. Off in
  // the paper.
  bool normalize_by_length = false;
  // Per-dimension weights w_k >= 0: d(i,j) = sqrt(sum_k w_k (a_ik - b_jk)^2).
  // Empty: all 1 (the paper). Larger weight on one axis addresses the
  // paper's Fig. 10 error (a difference on one axis hidden in the 3-D sum).
  std::vector<double> axis_weights;
};

// Checks: both sequences non-empty, same number of dimensions (>= 1), all
// values finite, weights (if any) one per dimension, finite and >= 0, radius
// >= 0.
Status ValidateDtwInput(const PointSequence& a, const PointSequence& b,
                        const DtwOptions& options);

// D(A, B) per the options; error on invalid input.
Result<double> Dtw(const PointSequence& a, const PointSequence& b,
                   const DtwOptions& options = {});

// Counters of the threshold query, for benchmarks and reports.
struct DtwQueryStats {
  std::int64_t queries = 0;
  std::int64_t decided_by_lower_bound = 0;  // answered before the DP ran
  // Of those, answered "yes": a path of the band (or T = +inf) already costs
  // at most T. The others were answered "no" by a lower bound above T.
  std::int64_t decided_by_upper_bound = 0;
  // The DP stopped early: no cell could still lead to a path within T.
  std::int64_t abandoned_early = 0;
  std::int64_t cells_total = 0;             // cells a full DTW would fill
  std::int64_t cells_computed = 0;          // cells actually filled
};

// Exactly "Dtw(a, b, options) <= threshold" for valid input (same answer as
// the full DTW, including ties), but faster: lower bounds first (endpoint
// distances, which every path pays; per-dimension envelope bounds), an upper
// bound (the cost of the path nearest the diagonal), then the DP, pruned of
// cells that cannot lie on a path within the threshold and abandoned when no
// cell is left. `stats` may be null. Input must satisfy ValidateDtwInput
// (checked only in debug builds).
bool DtwWithin(const PointSequence& a, const PointSequence& b, double threshold,
               const DtwOptions& options = {}, DtwQueryStats* stats = nullptr);

// The unchecked full DTW used by the clustering hot path (input must be
// valid). Returns +inf if the band admits no path.
double DtwUnchecked(const PointSequence& a, const PointSequence& b,
                    const DtwOptions& options = {});

}  // namespace mocap::analysis
