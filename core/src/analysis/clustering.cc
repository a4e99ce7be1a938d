#include "mocap/core/analysis/clustering.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <iostream>
#include <limits>
#include <string>
#include <unordered_map>
#include <utility>

namespace mocap::analysis {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Misuse of the API (not an expected failure): abort with the reason.
void Check(bool condition, const char* what) {
  MOCAP_CHECK(condition, std::string("clustering: ") + what);
}

// Dense ids in order of each cluster's smallest member: scanning items in
// index order meets every cluster first at its smallest member. `labels` are
// working ids in [0, label_bound).
Clustering Normalized(const std::vector<int>& labels, int label_bound) {
  std::vector<int> dense_of(label_bound, -1);
  Clustering out;
  out.cluster_of.resize(labels.size());
  for (std::size_t i = 0; i < labels.size(); ++i) {
    int& dense = dense_of[labels[i]];
    if (dense < 0) dense = out.num_clusters++;
    out.cluster_of[i] = dense;
  }
  return out;
}

// Sends each pair to the PairwiseDistance at most once and counts what it
// sends. Step 2 asks Within(x, y) for every earlier y and Distance(x, y) for
// those within T, so once both items of a pair have been through step 2 the
// memo knows the distance of the pair if it is within T, and a pair it does
// not know is not. Step 4 asks only about such pairs (co-members and members
// of the new cluster are within T of each other), so it costs no new queries.
// Memory: one entry per pair within T.
class QueryMemo {
 public:
  QueryMemo(PairwiseDistance& distance, double threshold, ClusteringStats& stats)
      : distance_(distance), threshold_(threshold), stats_(stats) {}

  // Step 2, for a pair not seen before.
  bool Within(int i, int j) {
    ++stats_.within_calls;
    return distance_.Within(i, j, threshold_);
  }

  // For a pair whose later item has been through step 2.
  bool SeenWithin(int i, int j) const { return known_.contains(Key(i, j)); }

  double Distance(int i, int j) {
    const auto [it, inserted] = known_.try_emplace(Key(i, j), 0.0);
    if (inserted) {
      ++stats_.distance_calls;
      it->second = distance_.Distance(i, j);
    }
    return it->second;
  }

 private:
  // The distance is symmetric, so (i, j) and (j, i) share an entry.
  static std::uint64_t Key(int i, int j) {
    if (i > j) std::swap(i, j);
    return (static_cast<std::uint64_t>(static_cast<std::uint32_t>(i)) << 32) |
           static_cast<std::uint32_t>(j);
  }

  PairwiseDistance& distance_;
  double threshold_;
  ClusteringStats& stats_;
  std::unordered_map<std::uint64_t, double> known_;
};

// Working state of ClusterItems: clusters keep their working id while they
// exist; one emptied by step 4 stays as an empty list and its id is never
// reused, so Normalized() can renumber at the end.
struct WorkingClusters {
  std::vector<int> cluster_of;            // per clustered item; -1 = not yet
  std::vector<std::vector<int>> members;  // per working id, in joining order

  void NewCluster(int item) {
    cluster_of[item] = static_cast<int>(members.size());
    members.push_back({item});
  }
  void Join(int item, int cluster) {
    cluster_of[item] = cluster;
    members[cluster].push_back(item);
  }
  void Move(int item, int to) {
    std::vector<int>& from = members[cluster_of[item]];
    from.erase(std::find(from.begin(), from.end(), item));
    Join(item, to);
  }
};

// Average distance from `item` to the members of `cluster` other than itself;
// +inf when there are none, so an item alone in its cluster always prefers a
// cluster it is within T of (two near singletons should not stay apart).
double DistanceToCluster(QueryMemo& memo, int item, const std::vector<int>& cluster) {
  double sum = 0.0;
  int count = 0;
  for (int m : cluster) {
    if (m == item) continue;
    sum += memo.Distance(item, m);
    ++count;
  }
  return count == 0 ? kInf : sum / count;
}

// Step 4 after x has started cluster `fresh`. `near` holds (D(x, y), y) for
// every clustered y within T of x. The average over other members was chosen
// over the nearest member (one close item would hold y in, or pull it into, a
// cluster it otherwise fits badly; step 3 too looks at every member) and over
// the medoid (one item standing for the cluster, to recompute after every
// move); it is what the paper's Fig. 7 compares: A leaves {A, B} for {C}
// because D(A, C) < D(A, B). Offers go nearest-first so the items most
// like x shape the new cluster, and sequentially so each decision sees the
// clusters as they are; both orders are fixed by the distances, not by the
// input order. The within-T guard keeps step 3's invariant (see the header).
void ReassignToNewCluster(QueryMemo& memo, int fresh, std::vector<std::pair<double, int>>& near,
                          WorkingClusters& clusters, ClusteringStats& stats) {
  std::sort(near.begin(), near.end());
  for (const std::pair<double, int>& offer : near) {
    const int y = offer.second;
    const std::vector<int>& target = clusters.members[fresh];
    const bool fits =
        std::all_of(target.begin(), target.end(), [&](int m) { return memo.SeenWithin(y, m); });
    if (!fits) continue;
    const double to_new = DistanceToCluster(memo, y, target);
    const double to_current = DistanceToCluster(memo, y, clusters.members[clusters.cluster_of[y]]);
    // Strict: on a tie y stays, so re-assignment never moves items for nothing.
    if (to_new < to_current) {
      clusters.Move(y, fresh);
      ++stats.items_moved;
    }
  }
}

}  // namespace

std::string_view ClusteringMethodName(ClusteringMethod method) {
  switch (method) {
    case ClusteringMethod::kPaper:
      return "paper";
    case ClusteringMethod::kLeader:
      return "leader";
  }
  return "?";
}

std::vector<std::vector<int>> Clustering::Members() const {
  std::vector<std::vector<int>> members(num_clusters);
  for (std::size_t i = 0; i < cluster_of.size(); ++i) {
    Check(cluster_of[i] >= 0 && cluster_of[i] < num_clusters,
          "Clustering::Members: cluster id out of range");
    members[cluster_of[i]].push_back(static_cast<int>(i));
  }
  return members;
}

Result<Clustering> ClusterItems(PairwiseDistance& distance, const ClusteringOptions& options,
                                ClusteringStats* stats) {
  const double threshold = options.threshold;
  if (!(threshold > 0.0)) {
    return InvalidArgumentError("clustering threshold must be > 0, got " +
                                std::to_string(threshold));
  }
  if (options.method != ClusteringMethod::kPaper && options.method != ClusteringMethod::kLeader) {
    return InvalidArgumentError("unknown clustering method " +
                                std::to_string(static_cast<int>(options.method)));
  }
  const int n = distance.size();
  if (n < 0) return InvalidArgumentError("distance has negative size");

  ClusteringStats local_stats;
  ClusteringStats& counts = stats != nullptr ? *stats : local_stats;
  counts = {};
  QueryMemo memo(distance, threshold, counts);
  WorkingClusters clusters;
  clusters.cluster_of.assign(n, -1);

  std::vector<char> within_x(n, 0);
  std::vector<std::pair<double, int>> near;  // (D(x, y), y) for y within T
  for (int x = 0; x < n; ++x) {
    // Step 2. Within() first: far pairs (most of them) never need the value.
    near.clear();
    for (int y = 0; y < x; ++y) {
      within_x[y] = memo.Within(x, y);
      if (within_x[y]) near.emplace_back(memo.Distance(x, y), y);
    }
    // Steps 1 and 5.
    if (near.empty()) {
      clusters.NewCluster(x);
      continue;
    }
    const int nearest = std::min_element(near.begin(), near.end())->second;
    const int candidate = clusters.cluster_of[nearest];
    const std::vector<int>& mates = clusters.members[candidate];
    // Step 3 (kLeader skips the all-members check).
    if (options.method == ClusteringMethod::kLeader ||
        std::all_of(mates.begin(), mates.end(), [&](int m) { return within_x[m] != 0; })) {
      clusters.Join(x, candidate);
      continue;
    }
    // Step 4.
    clusters.NewCluster(x);
    ++counts.new_cluster_steps;
    ReassignToNewCluster(memo, clusters.cluster_of[x], near, clusters, counts);
  }
  return Normalized(clusters.cluster_of, static_cast<int>(clusters.members.size()));
}

namespace {

// Items per input cluster, or the error naming what is wrong with the input.
Result<std::vector<int>> ValidatedClusterSizes(int n, const Clustering& clusters, Linkage linkage,
                                               double merge_threshold) {
  if (!(merge_threshold >= 0.0)) {
    return InvalidArgumentError("merge threshold must be >= 0, got " +
                                std::to_string(merge_threshold));
  }
  if (linkage != Linkage::kAverage && linkage != Linkage::kComplete &&
      linkage != Linkage::kSingle) {
    return InvalidArgumentError("unknown linkage " + std::to_string(static_cast<int>(linkage)));
  }
  if (static_cast<int>(clusters.cluster_of.size()) != n) {
    return InvalidArgumentError("clustering has " + std::to_string(clusters.cluster_of.size()) +
                                " items, distance has " + std::to_string(n));
  }
  const int k = clusters.num_clusters;
  if (k < 0) return InvalidArgumentError("negative num_clusters");
  std::vector<int> size(k, 0);
  for (int i = 0; i < n; ++i) {
    const int c = clusters.cluster_of[i];
    if (c < 0 || c >= k) {
      return InvalidArgumentError("item " + std::to_string(i) + " has cluster id " +
                                  std::to_string(c) + ", outside 0.." + std::to_string(k - 1));
    }
    ++size[c];
  }
  for (int c = 0; c < k; ++c) {
    if (size[c] == 0) return InvalidArgumentError("cluster " + std::to_string(c) + " is empty");
  }
  return size;
}

// Symmetric k x k linkage distances between cluster slots.
struct LinkageMatrix {
  int k = 0;
  std::vector<double> values;  // row-major

  double& At(int a, int b) { return values[static_cast<std::size_t>(a) * k + b]; }
};

// Linkage matrix between input clusters, from all cross-cluster pairs.
// Every pair is needed (average linkage uses them all), so Distance() it is.
LinkageMatrix InitialLinkage(PairwiseDistance& distance, const Clustering& clusters,
                             Linkage linkage, const std::vector<int>& size) {
  const int n = distance.size();
  const int k = clusters.num_clusters;
  LinkageMatrix link{k, std::vector<double>(static_cast<std::size_t>(k) * k, 0.0)};
  for (int a = 0; a < k; ++a) {
    for (int b = 0; b < k; ++b) {
      if (a == b) continue;
      if (linkage == Linkage::kSingle) link.At(a, b) = kInf;
      if (linkage == Linkage::kComplete) link.At(a, b) = -kInf;
    }
  }
  for (int i = 0; i < n; ++i) {
    for (int j = i + 1; j < n; ++j) {
      int a = clusters.cluster_of[i];
      int b = clusters.cluster_of[j];
      if (a == b) continue;
      if (a > b) std::swap(a, b);
      const double d = distance.Distance(i, j);
      double& l = link.At(a, b);
      switch (linkage) {
        case Linkage::kAverage:
          l += d;
          break;
        case Linkage::kComplete:
          l = std::max(l, d);
          break;
        case Linkage::kSingle:
          l = std::min(l, d);
          break;
      }
    }
  }
  for (int a = 0; a < k; ++a) {
    for (int b = a + 1; b < k; ++b) {
      if (linkage == Linkage::kAverage) link.At(a, b) /= static_cast<double>(size[a]) * size[b];
      link.At(b, a) = link.At(a, b);
    }
  }
  return link;
}

// The closest pair of active slots a < b; a < 0 when fewer than two are active.
struct ClosestPair {
  int a = -1;
  int b = -1;
  double linkage = kInf;
};

// O(K^2) per merge: fine for the few hundred clusters the paper's method
// leaves. Strict '<' keeps the lowest (a, b) on ties.
ClosestPair FindClosestPair(LinkageMatrix& link, const std::vector<char>& active) {
  ClosestPair best;
  for (int a = 0; a < link.k; ++a) {
    if (!active[a]) continue;
    for (int b = a + 1; b < link.k; ++b) {
      if (active[b] && (best.a < 0 || link.At(a, b) < best.linkage)) {
        best.linkage = link.At(a, b);
        best.a = a;
        best.b = b;
      }
    }
  }
  return best;
}

// Lance-Williams: the merged cluster's linkage to c from the two old ones,
// exact for these three linkages, so no distance is asked again. The merged
// cluster keeps slot `pair.a`.
void UpdateLinkageForMerge(LinkageMatrix& link, Linkage linkage, const std::vector<char>& active,
                           const std::vector<int>& size, const ClosestPair& pair) {
  const double na = size[pair.a];
  const double nb = size[pair.b];
  for (int c = 0; c < link.k; ++c) {
    if (!active[c] || c == pair.a || c == pair.b) continue;
    const double la = link.At(pair.a, c);
    const double lb = link.At(pair.b, c);
    double merged = 0.0;
    switch (linkage) {
      case Linkage::kAverage:
        // Equal linkages (both +inf included) must not produce inf - inf.
        merged = la == lb ? la : (na * la + nb * lb) / (na + nb);
        break;
      case Linkage::kComplete:
        merged = std::max(la, lb);
        break;
      case Linkage::kSingle:
        merged = std::min(la, lb);
        break;
    }
    link.At(pair.a, c) = merged;
    link.At(c, pair.a) = merged;
  }
}

}  // namespace

Result<Clustering> MergeClustersHierarchical(PairwiseDistance& distance, const Clustering& clusters,
                                             Linkage linkage, double merge_threshold,
                                             std::vector<MergeStep>* steps) {
  const int n = distance.size();
  MOCAP_ASSIGN_OR_RETURN(std::vector<int> size,
                         ValidatedClusterSizes(n, clusters, linkage, merge_threshold));
  const int k = clusters.num_clusters;
  if (steps != nullptr) steps->clear();
  LinkageMatrix link = InitialLinkage(distance, clusters, linkage, size);

  // Slot a holds an active cluster while active[a]; merging b into a (a < b)
  // keeps slot a, so the lowest input id of a merged cluster names its slot.
  std::vector<char> active(k, 1);
  std::vector<int> node_id(k);
  for (int a = 0; a < k; ++a) node_id[a] = a;
  std::vector<int> slot_of(k);  // input cluster -> slot holding it now
  for (int a = 0; a < k; ++a) slot_of[a] = a;
  for (int step = 0; step + 1 < k; ++step) {
    const ClosestPair best = FindClosestPair(link, active);
    if (best.a < 0 || !(best.linkage <= merge_threshold)) break;
    UpdateLinkageForMerge(link, linkage, active, size, best);
    if (steps != nullptr) {
      steps->push_back({std::min(node_id[best.a], node_id[best.b]),
                        std::max(node_id[best.a], node_id[best.b]), best.linkage,
                        size[best.a] + size[best.b]});
    }
    size[best.a] += size[best.b];
    active[best.b] = 0;
    node_id[best.a] = k + step;
    for (int c = 0; c < k; ++c) {
      if (slot_of[c] == best.b) slot_of[c] = best.a;
    }
  }

  std::vector<int> labels(n);
  for (int i = 0; i < n; ++i) labels[i] = slot_of[clusters.cluster_of[i]];
  return Normalized(labels, k);
}

Result<double> ThresholdFromNearestNeighbours(PairwiseDistance& distance, double quantile) {
  if (!(quantile >= 0.0 && quantile <= 1.0)) {
    return InvalidArgumentError("quantile must be in [0, 1], got " + std::to_string(quantile));
  }
  const int n = distance.size();
  if (n < 2) {
    return InvalidArgumentError("nearest-neighbour threshold needs >= 2 items, got " +
                                std::to_string(n));
  }
  std::vector<double> nearest(n, kInf);
  for (int i = 0; i < n; ++i) {
    for (int j = i + 1; j < n; ++j) {
      const double d = distance.Distance(i, j);
      nearest[i] = std::min(nearest[i], d);
      nearest[j] = std::min(nearest[j], d);
    }
  }
  std::sort(nearest.begin(), nearest.end());
  const double position = quantile * (n - 1);
  const int lo = static_cast<int>(std::floor(position));
  const int hi = std::min(lo + 1, n - 1);
  const double fraction = position - lo;
  // Equal neighbours (both +inf included) or an exact order statistic: no
  // interpolation, which would give inf - inf or 0 * inf.
  if (nearest[lo] == nearest[hi] || fraction == 0.0) return nearest[lo];
  return nearest[lo] + fraction * (nearest[hi] - nearest[lo]);
}

int Medoid(PairwiseDistance& distance, const std::vector<int>& members) {
  Check(!members.empty(), "Medoid of no members");
  const std::size_t m = members.size();
  std::vector<double> sum(m, 0.0);
  for (std::size_t a = 0; a < m; ++a) {
    for (std::size_t b = a + 1; b < m; ++b) {
      const double d = distance.Distance(members[a], members[b]);
      sum[a] += d;
      sum[b] += d;
    }
  }
  std::size_t best = 0;
  for (std::size_t a = 1; a < m; ++a) {
    if (sum[a] < sum[best] || (sum[a] == sum[best] && members[a] < members[best])) best = a;
  }
  return members[best];
}

}  // namespace mocap::analysis
