// A sequence of points: one row per sample, one column per dimension (3 for
// a joint trajectory, metres). Row-major so that a point is contiguous.
#pragma once

#include <Eigen/Core>

namespace mocap::analysis {

using PointSequence = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// A half-open range of frames [begin, end).
struct FrameRange {
  int begin = 0;
  int end = 0;
  int size() const { return end - begin; }
  bool operator==(const FrameRange&) const = default;
};

}  // namespace mocap::analysis
