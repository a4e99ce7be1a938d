// PairwiseDistance over a set of point sequences with DTW, caching every
// full distance it computes (clustering asks for the same pairs repeatedly).
#pragma once

#include <unordered_map>
#include <vector>

#include "mocap/core/analysis/clustering.h"
#include "mocap/core/analysis/dtw.h"

namespace mocap::analysis {

class DtwPairwise : public PairwiseDistance {
 public:
  // `items` must outlive this object and be valid DTW input pairwise.
  DtwPairwise(const std::vector<PointSequence>* items, DtwOptions options)
      : items_(items), options_(std::move(options)) {}

  int size() const override { return static_cast<int>(items_->size()); }
  double Distance(int i, int j) override;
  bool Within(int i, int j, double threshold) override;

  const DtwQueryStats& stats() const { return stats_; }
  std::int64_t full_computations() const { return full_computations_; }

 private:
  static long long Key(int i, int j) {
    if (i > j) std::swap(i, j);
    return (static_cast<long long>(i) << 32) | static_cast<unsigned>(j);
  }
  const std::vector<PointSequence>* items_;
  DtwOptions options_;
  std::unordered_map<long long, double> cache_;
  DtwQueryStats stats_;
  std::int64_t full_computations_ = 0;
};

}  // namespace mocap::analysis
