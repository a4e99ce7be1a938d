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
// Implementations may cache.
class PairwiseDistance {
 public:
  virtual ~PairwiseDistance() = default;
  virtual int size() const = 0;
  virtual double Distance(int i, int j) = 0;
  // Exactly Distance(i, j) <= threshold; may be answered faster.
  virtual bool Within(int i, int j, double threshold) { return Distance(i, j) <= threshold; }
};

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

// Items are presented in index order 0..n-1.
Result<Clustering> ClusterItems(PairwiseDistance& distance, const ClusteringOptions& options);

// Linkage for merging clusters.
enum class Linkage { kAverage, kComplete, kSingle };

// Agglomerative merging: repeatedly merges the two closest clusters while
// their linkage distance is <= merge_threshold. Returns the merged clustering
// (dense ids, ordered by smallest member).
Result<Clustering> MergeClustersHierarchical(PairwiseDistance& distance, const Clustering& clusters,
                                             Linkage linkage, double merge_threshold);

// Threshold from the data: the given quantile (0..1) of the nearest-neighbour
// distances (each item's distance to its nearest other item). Needs >= 2 items.
Result<double> ThresholdFromNearestNeighbours(PairwiseDistance& distance, double quantile);

// The medoid of a set of items: the member with the smallest sum of
// distances to the other members (lowest index on ties).
int Medoid(PairwiseDistance& distance, const std::vector<int>& members);

}  // namespace mocap::analysis
