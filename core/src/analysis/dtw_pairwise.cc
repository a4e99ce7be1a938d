#include "analysis/dtw_pairwise.h"

namespace mocap::analysis {

double DtwPairwise::Distance(int i, int j) {
  if (i == j) return 0.0;
  const long long key = Key(i, j);
  auto it = cache_.find(key);
  if (it != cache_.end()) return it->second;
  ++full_computations_;
  const double d = DtwUnchecked((*items_)[i], (*items_)[j], options_);
  cache_.emplace(key, d);
  return d;
}

bool DtwPairwise::Within(int i, int j, double threshold) {
  if (i == j) return 0.0 <= threshold;
  auto it = cache_.find(Key(i, j));
  if (it != cache_.end()) return it->second <= threshold;
  return DtwWithin((*items_)[i], (*items_)[j], threshold, options_, &stats_);
}

}  // namespace mocap::analysis
