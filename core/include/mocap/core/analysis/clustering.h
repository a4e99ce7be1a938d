// Clustering of segments by a distance with a threshold, as the paper's
// Fig. 6 (nearest-neighbour with re-assignment), plain leader clustering for
// comparison, hierarchical agglomerative merging of clusters (the paper's
// future work) and a threshold chosen from the data.
#pragma once

#include <cstdint>
#include <string_view>
#include <vector>

#include "mocap/core/status.h"

namespace mocap::analysis {

// Distances between items 0..size()-1 (DTW between segments in practice).
// Implementations may cache. The functions below assume a symmetric,
// non-negative distance (DTW is both) and may ask for (i, j) or (j, i); +inf is
// allowed (a Sakoe-Chiba band that admits no path), NaN is not.
class PairwiseDistance {
 public:
  virtual ~PairwiseDistance() = default;
  virtual int size() const = 0;
  virtual double Distance(int i, int j) = 0;
  // Exactly Distance(i, j) <= threshold; may be answered faster.
  virtual bool Within(int i, int j, double threshold) { return Distance(i, j) <= threshold; }
};

// Both methods present items in index order and first look for x's nearest
// already-clustered item y with D(x, y) <= T (ties: lower index).
//
// kPaper, Fig. 6. Step 3: x joins y's cluster if x is within T of every
// member. Otherwise step 4: x starts a new cluster, and the clustered items
// within T of x, in ascending D(x, .) (ties: lower index), are offered one by
// one the move into it. "Distance from an item to a cluster" is the average
// distance to the cluster's members other than itself (+inf for a cluster it
// is alone in). An item moves if it is strictly closer to the new cluster
// than to its current one and within T of every member the new cluster has
// at that moment; each offer sees the moves before it (sequential). The
// within-T guard is ours: without it step 4 would build clusters that step 3
// refuses. It makes the invariant of kPaper: every pair of items in a cluster
// is within T (cluster diameter <= T).
//
// kLeader, the baseline for order dependence: x joins y's cluster, with no
// all-members check and no re-assignment (the paper's method without steps 3
// and 4; sequential single linkage, which chains).
enum class ClusteringMethod {
  kPaper,   // Fig. 6 steps 1-5, including the step-4 re-assignment
  kLeader,  // plain leader clustering: join the nearest cluster if within T
};
std::string_view ClusteringMethodName(ClusteringMethod method);

struct ClusteringOptions {
  ClusteringMethod method = ClusteringMethod::kPaper;
  double threshold = 0.0;  // T, in the distance's unit; must be > 0
};

struct Clustering {
  std::vector<int> cluster_of;  // per item, 0..num_clusters-1, dense
  int num_clusters = 0;
  std::vector<std::vector<int>> Members() const;  // items per cluster, ascending
};

// Queries ClusterItems sent to the PairwiseDistance (answers it already knew
// are not sent again), and what step 4 did.
struct ClusteringStats {
  std::int64_t distance_calls = 0;     // PairwiseDistance::Distance
  std::int64_t within_calls = 0;       // PairwiseDistance::Within
  std::int64_t new_cluster_steps = 0;  // times step 4 ran (kPaper)
  std::int64_t items_moved = 0;        // items step 4 moved to the new cluster
};

// Items are presented in index order 0..n-1. Asks Within() once per pair and
// Distance() once per pair within T (the values for the nearest item and the
// step-4 averages). `stats` may be null. Errors: threshold not > 0 (or NaN).
Result<Clustering> ClusterItems(PairwiseDistance& distance, const ClusteringOptions& options,
                                ClusteringStats* stats = nullptr);

// Linkage for merging clusters.
enum class Linkage { kAverage, kComplete, kSingle };

// One merge, as a dendrogram row (scipy's linkage-matrix convention): ids
// below K (the input's num_clusters) are input clusters, K + s is the cluster
// made by step s.
struct MergeStep {
  int first = 0;  // the smaller of the two ids merged
  int second = 0;
  double linkage = 0.0;  // their linkage distance when merged
  int size = 0;          // items in the merged cluster
};

// Agglomerative merging: repeatedly merges the two closest clusters while
// their linkage distance is <= merge_threshold (ties: broken by the lowest
// input cluster ids). Linkage over member pairs: mean, max or min of D. Returns the merged
// clustering (dense ids, ordered by smallest member); `steps` (may be null)
// receives the merges in order. Errors: merge_threshold < 0 or NaN, clusters
// not a dense clustering of distance.size() items.
Result<Clustering> MergeClustersHierarchical(PairwiseDistance& distance, const Clustering& clusters,
                                             Linkage linkage, double merge_threshold,
                                             std::vector<MergeStep>* steps = nullptr);

// Threshold from the data: the given quantile (0..1) of the nearest-neighbour
// distances (each item's distance to its nearest other item), interpolated
// linearly between order statistics. Needs >= 2 items. The result can be 0
// (items with duplicates); ClusterItems rejects that threshold.
Result<double> ThresholdFromNearestNeighbours(PairwiseDistance& distance, double quantile);

// The medoid of a set of items: the member with the smallest sum of
// distances to the other members (lowest index on ties). `members` must not
// be empty (checked: aborts).
int Medoid(PairwiseDistance& distance, const std::vector<int>& members);

}  // namespace mocap::analysis
