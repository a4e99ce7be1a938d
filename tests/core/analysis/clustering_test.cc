#include "mocap/core/analysis/clustering.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <map>
#include <numbers>
#include <random>
#include <set>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

namespace mocap::analysis {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

struct Point {
  double x = 0.0;
  double y = 0.0;
};

double Euclidean(const Point& a, const Point& b) { return std::hypot(a.x - b.x, a.y - b.y); }

// Euclidean distance between points in the plane. Records every query so
// tests can check which calls the algorithms make.
class PlaneDistance : public PairwiseDistance {
 public:
  explicit PlaneDistance(std::vector<Point> points) : points_(std::move(points)) {}
  int size() const override { return static_cast<int>(points_.size()); }
  double Distance(int i, int j) override {
    ++distance_calls;
    distance_pairs.emplace_back(i, j);
    return Euclidean(points_[i], points_[j]);
  }
  bool Within(int i, int j, double threshold) override {
    ++within_calls;
    return Euclidean(points_[i], points_[j]) <= threshold;
  }
  const Point& point(int i) const { return points_[i]; }

  std::int64_t distance_calls = 0;
  std::int64_t within_calls = 0;
  std::vector<std::pair<int, int>> distance_pairs;

 private:
  std::vector<Point> points_;
};

// An explicit symmetric distance matrix, for cases stated as distances.
class MatrixDistance : public PairwiseDistance {
 public:
  explicit MatrixDistance(std::vector<std::vector<double>> d) : d_(std::move(d)) {}
  int size() const override { return static_cast<int>(d_.size()); }
  double Distance(int i, int j) override { return d_[i][j]; }

 private:
  std::vector<std::vector<double>> d_;
};

// Points on a line, for known nearest-neighbour and medoid values.
std::vector<Point> OnLine(const std::vector<double>& xs) {
  std::vector<Point> points;
  points.reserve(xs.size());
  for (double x : xs) points.push_back({x, 0.0});
  return points;
}

Clustering Cluster(PairwiseDistance& distance, ClusteringMethod method, double threshold,
                   ClusteringStats* stats = nullptr) {
  auto result = ClusterItems(distance, {method, threshold}, stats);
  EXPECT_TRUE(result.ok()) << result.status();
  return result.ok() ? *result : Clustering{};
}

// Ids dense 0..K-1 and numbered in order of each cluster's smallest member.
void ExpectCanonical(const Clustering& c) {
  int next = 0;
  for (int id : c.cluster_of) {
    ASSERT_GE(id, 0);
    ASSERT_LE(id, next) << "ids must first appear in increasing order";
    if (id == next) ++next;
  }
  EXPECT_EQ(next, c.num_clusters);
}

// Random numbers that do not depend on the standard library's
// distributions (their output is implementation-defined), so the seeds give
// the same data everywhere.
class Rng {
 public:
  explicit Rng(std::uint32_t seed) : engine_(seed) {}
  double Uniform() { return (engine_() + 0.5) / 4294967296.0; }  // (0, 1)
  // Box-Muller.
  double Gaussian() {
    return std::sqrt(-2.0 * std::log(Uniform())) * std::cos(2.0 * std::numbers::pi * Uniform());
  }
  int Below(int n) { return static_cast<int>(Uniform() * n); }
  std::vector<int> Permutation(int n) {  // Fisher-Yates
    std::vector<int> p(n);
    for (int i = 0; i < n; ++i) p[i] = i;
    for (int i = n - 1; i > 0; --i) std::swap(p[i], p[Below(i + 1)]);
    return p;
  }

 private:
  std::mt19937 engine_;
};

// Six natural groups on a jittered 3 x 2 grid with spacing `spacing`, ten
// points each (Gaussian, `sigma` per axis), and `bridges` chaining points
// evenly along each segment between grid neighbours. With T = 1, spacing 1.8
// and one bridge the midpoint bridge is within T of both groups: the chaining
// case that sequential nearest-neighbour clustering is known to suffer from.
std::vector<Point> GroupsWithBridges(std::uint32_t seed, double sigma, double spacing,
                                     int bridges) {
  Rng rng(seed);
  std::vector<Point> centres;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 2; ++j) {
      centres.push_back({i * spacing + 0.02 * rng.Gaussian(), j * spacing + 0.02 * rng.Gaussian()});
    }
  }
  std::vector<Point> points;
  for (const Point& c : centres) {
    for (int k = 0; k < 10; ++k) {
      points.push_back({c.x + sigma * rng.Gaussian(), c.y + sigma * rng.Gaussian()});
    }
  }
  for (std::size_t a = 0; a < centres.size(); ++a) {
    for (std::size_t b = a + 1; b < centres.size(); ++b) {
      if (Euclidean(centres[a], centres[b]) > 1.2 * spacing) continue;  // grid neighbours only
      for (int k = 1; k <= bridges; ++k) {
        const double t = static_cast<double>(k) / (bridges + 1);
        points.push_back({centres[a].x + t * (centres[b].x - centres[a].x),
                          centres[a].y + t * (centres[b].y - centres[a].y)});
      }
    }
  }
  return points;
}

// Adjusted Rand Index (Hubert and Arabie) of two labelings of the same items:
// 1 for identical partitions, about 0 for independent ones.
double AdjustedRandIndex(const std::vector<int>& a, const std::vector<int>& b) {
  auto pairs = [](double m) { return m * (m - 1.0) / 2.0; };
  std::map<std::pair<int, int>, int> joint;
  std::map<int, int> count_a;
  std::map<int, int> count_b;
  for (std::size_t i = 0; i < a.size(); ++i) {
    ++joint[{a[i], b[i]}];
    ++count_a[a[i]];
    ++count_b[b[i]];
  }
  double index = 0.0;
  double sum_a = 0.0;
  double sum_b = 0.0;
  for (const auto& [key, m] : joint) index += pairs(m);
  for (const auto& [key, m] : count_a) sum_a += pairs(m);
  for (const auto& [key, m] : count_b) sum_b += pairs(m);
  const double expected = sum_a * sum_b / pairs(static_cast<double>(a.size()));
  const double maximum = (sum_a + sum_b) / 2.0;
  if (maximum == expected) return 1.0;  // both all-singletons or both one cluster
  return (index - expected) / (maximum - expected);
}

// Clusters `points` presented in `num_orders` random orders and returns the
// mean of 1 - ARI over all pairs of orders, each labeling mapped back to the
// original items: 0 means the input order does not matter.
double OrderDependence(const std::vector<Point>& points, ClusteringMethod method, double threshold,
                       int num_orders, std::uint32_t seed) {
  Rng rng(seed);
  const int n = static_cast<int>(points.size());
  std::vector<std::vector<int>> labelings;
  for (int q = 0; q < num_orders; ++q) {
    const std::vector<int> order = rng.Permutation(n);  // position -> original item
    std::vector<Point> presented(n);
    for (int i = 0; i < n; ++i) presented[i] = points[order[i]];
    PlaneDistance distance(presented);
    const Clustering c = Cluster(distance, method, threshold);
    std::vector<int> of_original(n);
    for (int i = 0; i < n; ++i) of_original[order[i]] = c.cluster_of[i];
    labelings.push_back(of_original);
  }
  double sum = 0.0;
  int count = 0;
  for (int a = 0; a < num_orders; ++a) {
    for (int b = a + 1; b < num_orders; ++b) {
      sum += 1.0 - AdjustedRandIndex(labelings[a], labelings[b]);
      ++count;
    }
  }
  return sum / count;
}

// --- ClusterItems ---

// The paper's Fig. 7 with T = 1: D(A,B) = 0.9, D(A,C) = 0.8, D(B,C) = 1.7.
MatrixDistance Fig7(double d_ab, double d_ac) {
  return MatrixDistance({{0.0, d_ab, d_ac}, {d_ab, 0.0, 1.7}, {d_ac, 1.7, 0.0}});
}

TEST(ClusterItemsTest, PaperFig7MovesAToTheNewClusterOfC) {
  MatrixDistance distance = Fig7(0.9, 0.8);
  ClusteringStats stats;
  const Clustering c = Cluster(distance, ClusteringMethod::kPaper, 1.0, &stats);
  // {A, C} and {B}.
  EXPECT_EQ(c.num_clusters, 2);
  EXPECT_EQ(c.cluster_of, (std::vector<int>{0, 1, 0}));
  EXPECT_EQ(c.Members(), (std::vector<std::vector<int>>{{0, 2}, {1}}));
  EXPECT_EQ(stats.new_cluster_steps, 1);
  EXPECT_EQ(stats.items_moved, 1);
}

TEST(ClusterItemsTest, PaperFig7KeepsAWithBWhenBIsCloser) {
  MatrixDistance distance = Fig7(0.8, 0.9);
  const Clustering c = Cluster(distance, ClusteringMethod::kPaper, 1.0);
  // Step 4 still runs (B is not within T of C) but A stays: {A, B}, {C}.
  EXPECT_EQ(c.cluster_of, (std::vector<int>{0, 0, 1}));
}

TEST(ClusterItemsTest, LeaderOnFig7ChainsAllThree) {
  MatrixDistance distance = Fig7(0.9, 0.8);
  const Clustering leader = Cluster(distance, ClusteringMethod::kLeader, 1.0);
  // C's nearest clustered item is A, and the leader baseline does not check B.
  EXPECT_EQ(leader.cluster_of, (std::vector<int>{0, 0, 0}));
  MatrixDistance again = Fig7(0.9, 0.8);
  EXPECT_NE(leader.cluster_of, Cluster(again, ClusteringMethod::kPaper, 1.0).cluster_of);
}

TEST(ClusterItemsTest, SingletonWithinTMovesIntoTheNewCluster) {
  // 0 and 1 form a cluster; 2 is alone (1.5 from 0, 1.2 from 1); 3 is within
  // T of 0 and 2 but not of 1. Its nearest is 0, whose cluster fails step 3,
  // so 3 starts a cluster and 2 (alone: +inf from its own cluster) joins it.
  // 0 stays: D(0,1) = 0.5 < D(0,3) = 0.9.
  MatrixDistance distance(
      {{0.0, 0.5, 1.5, 0.9}, {0.5, 0.0, 1.2, 1.3}, {1.5, 1.2, 0.0, 0.95}, {0.9, 1.3, 0.95, 0.0}});
  const Clustering c = Cluster(distance, ClusteringMethod::kPaper, 1.0);
  EXPECT_EQ(c.cluster_of, (std::vector<int>{0, 0, 1, 1}));
  EXPECT_EQ(c.num_clusters, 2);
}

TEST(ClusterItemsTest, MoveRequiresWithinTOfTheNewClustersMembers) {
  // 0 and 1 (D = 0.9) form a cluster; 2 and 3 (D = 0.9) another, since 3 is
  // too far from 0 and 1. Item 4 is within T of 0, 1 and 3 but not 2, so its
  // nearest cluster {2, 3} fails step 3. Offered nearest-first: 3 (0.5 from
  // 4 < 0.9 from 2) moves, then 0 (1.05 from 3: refused), then 1 (1.3 from 3:
  // refused). Without the guard 0 would move (mean (0.6 + 1.05) / 2 < 0.9),
  // then 1, left alone, too: {4, 3, 0, 1} with diameter 1.3 > T.
  MatrixDistance distance({{0.0, 0.9, 2.0, 1.05, 0.6},
                           {0.9, 0.0, 2.0, 1.3, 0.7},
                           {2.0, 2.0, 0.0, 0.9, 1.1},
                           {1.05, 1.3, 0.9, 0.0, 0.5},
                           {0.6, 0.7, 1.1, 0.5, 0.0}});
  ClusteringStats stats;
  const Clustering c = Cluster(distance, ClusteringMethod::kPaper, 1.0, &stats);
  EXPECT_EQ(c.cluster_of, (std::vector<int>{0, 0, 1, 2, 2}));
  EXPECT_EQ(stats.items_moved, 1);
}

TEST(ClusterItemsTest, EmptyInputGivesNoClusters) {
  MatrixDistance distance({});
  for (ClusteringMethod method : {ClusteringMethod::kPaper, ClusteringMethod::kLeader}) {
    const Clustering c = Cluster(distance, method, 1.0);
    EXPECT_EQ(c.num_clusters, 0);
    EXPECT_TRUE(c.cluster_of.empty());
    EXPECT_TRUE(c.Members().empty());
  }
}

TEST(ClusterItemsTest, RejectsThresholdNotPositive) {
  MatrixDistance distance = Fig7(0.9, 0.8);
  for (double threshold : {0.0, -1.0, kNaN, -kInf}) {
    for (ClusteringMethod method : {ClusteringMethod::kPaper, ClusteringMethod::kLeader}) {
      const auto result = ClusterItems(distance, {method, threshold});
      ASSERT_FALSE(result.ok()) << threshold;
      EXPECT_EQ(result.status().code(), ErrorCode::kInvalidArgument);
    }
  }
}

TEST(ClusterItemsTest, MethodNames) {
  EXPECT_EQ(ClusteringMethodName(ClusteringMethod::kPaper), "paper");
  EXPECT_EQ(ClusteringMethodName(ClusteringMethod::kLeader), "leader");
}

// The invariant kPaper keeps (steps 3 and 4 both admit only items within T of
// every member; leaving a cluster cannot break it): every pair of co-members
// is within T. The leader baseline breaks it on the same data, so the check
// has teeth.
TEST(ClusterItemsTest, PaperClustersHaveDiameterAtMostT) {
  int leader_violations = 0;
  for (std::uint32_t seed = 1; seed <= 6; ++seed) {
    for (double spacing : {1.4, 1.8}) {
      const std::vector<Point> points = GroupsWithBridges(seed, 0.15, spacing, 2);
      for (ClusteringMethod method : {ClusteringMethod::kPaper, ClusteringMethod::kLeader}) {
        PlaneDistance distance(points);
        const Clustering c = Cluster(distance, method, 1.0);
        ExpectCanonical(c);
        for (const std::vector<int>& members : c.Members()) {
          ASSERT_FALSE(members.empty());
          EXPECT_TRUE(std::is_sorted(members.begin(), members.end()));
          for (std::size_t a = 0; a < members.size(); ++a) {
            for (std::size_t b = a + 1; b < members.size(); ++b) {
              const double d = Euclidean(points[members[a]], points[members[b]]);
              if (method == ClusteringMethod::kPaper) {
                EXPECT_LE(d, 1.0) << "seed " << seed << " items " << members[a] << ", "
                                  << members[b];
              } else if (d > 1.0) {
                ++leader_violations;
              }
            }
          }
        }
      }
    }
  }
  EXPECT_GT(leader_violations, 0);
}

// Within() answers the yes/no questions, once per pair; Distance() is asked
// once for each pair within T (the candidates for the nearest item) and never
// again: the step-4 averages run over co-members and members of the new
// cluster, all within T of each other by the invariant, so already known.
TEST(ClusterItemsTest, AsksEachPairOnceAndDistanceExactlyForPairsWithinT) {
  for (ClusteringMethod method : {ClusteringMethod::kPaper, ClusteringMethod::kLeader}) {
    PlaneDistance distance(GroupsWithBridges(3, 0.15, 1.6, 2));
    ClusteringStats stats;
    const Clustering c = Cluster(distance, method, 1.0, &stats);
    EXPECT_EQ(stats.distance_calls, distance.distance_calls);
    EXPECT_EQ(stats.within_calls, distance.within_calls);
    const int n = distance.size();
    EXPECT_EQ(stats.within_calls, static_cast<std::int64_t>(n) * (n - 1) / 2);
    std::int64_t pairs_within = 0;
    for (int i = 0; i < n; ++i) {
      for (int j = i + 1; j < n; ++j) {
        pairs_within += Euclidean(distance.point(i), distance.point(j)) <= 1.0 ? 1 : 0;
      }
    }
    EXPECT_EQ(stats.distance_calls, pairs_within);
    std::set<std::pair<int, int>> seen;
    for (auto [i, j] : distance.distance_pairs) {
      EXPECT_LE(Euclidean(distance.point(i), distance.point(j)), 1.0);
      EXPECT_TRUE(seen.insert({std::min(i, j), std::max(i, j)}).second) << i << ", " << j;
    }
    if (method == ClusteringMethod::kLeader) {
      EXPECT_EQ(stats.new_cluster_steps, 0);
    } else {
      EXPECT_GT(stats.new_cluster_steps, 0);
    }
  }
}

// The paper's claim for step 4: less dependence on the input order than
// plain leader clustering. Measured on groups whose midpoint bridges chain
// them (the typical failure of sequential nearest-neighbour clustering).
// On other data the claim need not hold: where the bridges sit close to
// the groups, the leader attaches them stably and kPaper leaves them in small
// clusters whose split depends on the order (see the report of this change).
TEST(ClusterItemsTest, PaperIsLessOrderDependentThanLeaderOnChainedGroups) {
  double paper_sum = 0.0;
  double leader_sum = 0.0;
  constexpr int kSets = 5;
  for (std::uint32_t seed = 1; seed <= kSets; ++seed) {
    const std::vector<Point> points = GroupsWithBridges(seed, 0.1, 1.8, 1);
    const double paper = OrderDependence(points, ClusteringMethod::kPaper, 1.0, 12, 100 + seed);
    const double leader = OrderDependence(points, ClusteringMethod::kLeader, 1.0, 12, 100 + seed);
    std::printf("set %u (%zu points): mean 1-ARI over orders: paper %.4f, leader %.4f\n", seed,
                points.size(), paper, leader);
    EXPECT_LE(paper, leader) << "seed " << seed;
    paper_sum += paper;
    leader_sum += leader;
  }
  std::printf("mean over %d sets: paper %.4f, leader %.4f\n", kSets, paper_sum / kSets,
              leader_sum / kSets);
  EXPECT_LT(paper_sum, 0.5 * leader_sum);
}

TEST(ClusterItemsTest, WellSeparatedTightGroupsDoNotDependOnOrder) {
  // No chaining: both methods find the six groups in every order.
  const std::vector<Point> points = GroupsWithBridges(7, 0.08, 3.0, 0);
  for (ClusteringMethod method : {ClusteringMethod::kPaper, ClusteringMethod::kLeader}) {
    EXPECT_EQ(OrderDependence(points, method, 1.0, 6, 5), 0.0);
    PlaneDistance distance(points);
    EXPECT_EQ(Cluster(distance, method, 1.0).num_clusters, 6);
  }
}

// --- MergeClustersHierarchical ---

Clustering MergeOrDie(PairwiseDistance& distance, const Clustering& clusters, Linkage linkage,
                      double merge_threshold, std::vector<MergeStep>* steps = nullptr) {
  auto result = MergeClustersHierarchical(distance, clusters, linkage, merge_threshold, steps);
  EXPECT_TRUE(result.ok()) << result.status();
  return result.ok() ? *result : Clustering{};
}

double BruteForceLinkage(PairwiseDistance& distance, const std::vector<int>& a,
                         const std::vector<int>& b, Linkage linkage) {
  double sum = 0.0;
  double lo = kInf;
  double hi = -kInf;
  for (int i : a) {
    for (int j : b) {
      const double d = distance.Distance(i, j);
      sum += d;
      lo = std::min(lo, d);
      hi = std::max(hi, d);
    }
  }
  switch (linkage) {
    case Linkage::kAverage:
      return sum / (static_cast<double>(a.size()) * b.size());
    case Linkage::kComplete:
      return hi;
    case Linkage::kSingle:
      return lo;
  }
  return kNaN;
}

TEST(MergeClustersTest, StretchedGroupMergesUnderSingleNotCompleteLinkage) {
  // A stretched group (13 points 0.25 apart, 3 long) that T = 1 splits, and a
  // compact group far away.
  std::vector<double> xs;
  for (int i = 0; i <= 12; ++i) xs.push_back(0.25 * i);
  for (double x : {20.0, 20.1, 20.2}) xs.push_back(x);
  PlaneDistance distance(OnLine(xs));
  const Clustering split = Cluster(distance, ClusteringMethod::kPaper, 1.0);
  ASSERT_GE(split.num_clusters, 4);  // at least 3 pieces of the line + the far group

  // Neighbouring pieces are 0.25 apart at their ends: single linkage 0.25.
  const Clustering single = MergeOrDie(distance, split, Linkage::kSingle, 0.3);
  EXPECT_EQ(single.num_clusters, 2);
  for (int i = 0; i <= 12; ++i) EXPECT_EQ(single.cluster_of[i], 0);
  for (int i = 13; i < 16; ++i) EXPECT_EQ(single.cluster_of[i], 1);
  // Complete linkage between pieces spans both: > 0.3, nothing merges.
  const Clustering complete = MergeOrDie(distance, split, Linkage::kComplete, 0.3);
  EXPECT_EQ(complete.cluster_of, split.cluster_of);
}

TEST(MergeClustersTest, ZeroThresholdLeavesClusteringUnchanged) {
  PlaneDistance distance(GroupsWithBridges(2, 0.15, 1.8, 2));
  const Clustering c = Cluster(distance, ClusteringMethod::kPaper, 1.0);
  for (Linkage linkage : {Linkage::kAverage, Linkage::kComplete, Linkage::kSingle}) {
    std::vector<MergeStep> steps;
    const Clustering merged = MergeOrDie(distance, c, linkage, 0.0, &steps);
    EXPECT_EQ(merged.cluster_of, c.cluster_of);
    EXPECT_EQ(merged.num_clusters, c.num_clusters);
    EXPECT_TRUE(steps.empty());
  }
}

TEST(MergeClustersTest, RenumbersByTheSmallestMember) {
  PlaneDistance distance(OnLine({0.0, 10.0, 0.1, 10.1}));
  const Clustering c{{1, 0, 1, 0}, 2};  // valid but not canonical
  const Clustering merged = MergeOrDie(distance, c, Linkage::kAverage, 0.0);
  EXPECT_EQ(merged.cluster_of, (std::vector<int>{0, 1, 0, 1}));
}

// Replays the dendrogram: every merge's linkage equals the brute-force
// linkage of the two member sets and is the smallest among all current
// pairs; a threshold stops after exactly the merges at or below it.
TEST(MergeClustersTest, MergesMatchBruteForceLinkage) {
  for (std::uint32_t seed = 1; seed <= 3; ++seed) {
    Rng rng(seed);
    std::vector<Point> points;
    points.reserve(40);
    for (int i = 0; i < 40; ++i) points.push_back({4.0 * rng.Uniform(), 4.0 * rng.Uniform()});
    PlaneDistance distance(points);
    const Clustering initial = Cluster(distance, ClusteringMethod::kPaper, 0.6);
    const int k = initial.num_clusters;
    ASSERT_GE(k, 5);
    for (Linkage linkage : {Linkage::kAverage, Linkage::kComplete, Linkage::kSingle}) {
      std::vector<MergeStep> steps;
      const Clustering all = MergeOrDie(distance, initial, linkage, kInf, &steps);
      EXPECT_EQ(all.num_clusters, 1);
      ASSERT_EQ(static_cast<int>(steps.size()), k - 1);

      std::map<int, std::vector<int>> active;  // dendrogram id -> members
      const std::vector<std::vector<int>> members = initial.Members();
      for (int c = 0; c < k; ++c) active[c] = members[c];
      for (int s = 0; s < k - 1; ++s) {
        const MergeStep& step = steps[s];
        ASSERT_LT(step.first, step.second);
        ASSERT_TRUE(active.count(step.first) && active.count(step.second));
        const double brute =
            BruteForceLinkage(distance, active[step.first], active[step.second], linkage);
        EXPECT_NEAR(step.linkage, brute, 1e-12 * (1.0 + brute)) << "step " << s;
        for (auto a = active.begin(); a != active.end(); ++a) {
          for (auto b = std::next(a); b != active.end(); ++b) {
            EXPECT_GE(BruteForceLinkage(distance, a->second, b->second, linkage),
                      step.linkage - 1e-12)
                << "step " << s << " did not merge the closest pair";
          }
        }
        std::vector<int> merged = active[step.first];
        merged.insert(merged.end(), active[step.second].begin(), active[step.second].end());
        EXPECT_EQ(step.size, static_cast<int>(merged.size()));
        active.erase(step.first);
        active.erase(step.second);
        active[k + s] = merged;
      }

      // These three linkages never decrease along the merges, so a threshold
      // keeps a prefix of the dendrogram.
      const double threshold = steps[(k - 1) / 2].linkage;
      std::vector<MergeStep> partial;
      const Clustering some = MergeOrDie(distance, initial, linkage, threshold, &partial);
      const auto expected_merges = std::count_if(
          steps.begin(), steps.end(), [&](const MergeStep& m) { return m.linkage <= threshold; });
      EXPECT_EQ(static_cast<long>(partial.size()), static_cast<long>(expected_merges));
      EXPECT_EQ(some.num_clusters, k - static_cast<int>(partial.size()));
      ExpectCanonical(some);
    }
  }
}

TEST(MergeClustersTest, RejectsBadInput) {
  PlaneDistance distance(OnLine({0.0, 1.0, 2.0}));
  const Clustering good{{0, 0, 1}, 2};
  for (double threshold : {-0.1, kNaN}) {
    const auto result = MergeClustersHierarchical(distance, good, Linkage::kSingle, threshold);
    EXPECT_EQ(result.status().code(), ErrorCode::kInvalidArgument) << threshold;
  }
  const Clustering wrong_size{{0, 1}, 2};
  const Clustering out_of_range{{0, 2, 1}, 2};
  const Clustering empty_cluster{{0, 0, 2}, 3};
  for (const Clustering& bad : {wrong_size, out_of_range, empty_cluster}) {
    const auto result = MergeClustersHierarchical(distance, bad, Linkage::kAverage, 1.0);
    EXPECT_EQ(result.status().code(), ErrorCode::kInvalidArgument);
  }
}

TEST(MergeClustersTest, EmptyClusteringStaysEmpty) {
  MatrixDistance distance({});
  const Clustering merged = MergeOrDie(distance, Clustering{}, Linkage::kAverage, 1.0);
  EXPECT_EQ(merged.num_clusters, 0);
}

// --- ThresholdFromNearestNeighbours ---

TEST(ThresholdTest, QuantilesOfNearestNeighbourDistances) {
  // Nearest-neighbour distances of 0, 1, 3, 7: 1, 1, 2, 4.
  PlaneDistance distance(OnLine({7.0, 0.0, 3.0, 1.0}));
  const auto at = [&](double q) {
    auto result = ThresholdFromNearestNeighbours(distance, q);
    EXPECT_TRUE(result.ok()) << result.status();
    return result.ok() ? *result : kNaN;
  };
  EXPECT_DOUBLE_EQ(at(0.0), 1.0);
  EXPECT_DOUBLE_EQ(at(1.0), 4.0);
  EXPECT_DOUBLE_EQ(at(0.5), 1.5);  // position 1.5 between 1 and 2
  EXPECT_DOUBLE_EQ(at(1.0 / 3.0), 1.0);
  EXPECT_DOUBLE_EQ(at(5.0 / 6.0), 3.0);  // position 2.5 between 2 and 4
}

TEST(ThresholdTest, TwoItemsAndInfiniteDistances) {
  PlaneDistance two(OnLine({0.0, 0.5}));
  EXPECT_DOUBLE_EQ(*ThresholdFromNearestNeighbours(two, 0.3), 0.5);
  // Item 2 has no finite neighbour (as with a Sakoe-Chiba band).
  MatrixDistance far({{0.0, 1.0, kInf}, {1.0, 0.0, kInf}, {kInf, kInf, 0.0}});
  EXPECT_DOUBLE_EQ(*ThresholdFromNearestNeighbours(far, 0.5), 1.0);
  EXPECT_EQ(*ThresholdFromNearestNeighbours(far, 1.0), kInf);
  EXPECT_EQ(*ThresholdFromNearestNeighbours(far, 0.75), kInf);
}

TEST(ThresholdTest, RejectsBadQuantileAndTooFewItems) {
  PlaneDistance distance(OnLine({0.0, 1.0, 3.0}));
  for (double q : {-0.01, 1.01, kNaN, kInf}) {
    EXPECT_EQ(ThresholdFromNearestNeighbours(distance, q).status().code(),
              ErrorCode::kInvalidArgument)
        << q;
  }
  PlaneDistance one(OnLine({0.0}));
  EXPECT_EQ(ThresholdFromNearestNeighbours(one, 0.5).status().code(), ErrorCode::kInvalidArgument);
  MatrixDistance none({});
  EXPECT_EQ(ThresholdFromNearestNeighbours(none, 0.5).status().code(), ErrorCode::kInvalidArgument);
}

// --- Medoid ---

TEST(MedoidTest, SmallestSumOfDistances) {
  // Sums over the members {0, 1, 2, 10} (items 0..3): 13, 11, 11, 27.
  PlaneDistance distance(OnLine({0.0, 1.0, 2.0, 10.0, 100.0}));
  EXPECT_EQ(Medoid(distance, {0, 1, 2, 3}), 1);  // tie with 2: the lower index
  EXPECT_EQ(Medoid(distance, {3, 2, 1, 0}), 1);  // whatever the order given
  EXPECT_EQ(Medoid(distance, {2, 3, 4}), 3);
  EXPECT_EQ(Medoid(distance, {4}), 4);
  EXPECT_EQ(Medoid(distance, {4, 0}), 0);  // two members always tie
}

TEST(MedoidDeathTest, NoMembersIsAProgrammingError) {
  PlaneDistance distance(OnLine({0.0}));
  EXPECT_DEATH(Medoid(distance, {}), "Medoid");
}

}  // namespace
}  // namespace mocap::analysis
