// Shape matching shared by the rigid bodies' geometry check and tracker.
#pragma once

#include <Eigen/Core>
#include <span>
#include <vector>

#include "mocap/core/rigid_transform.h"

namespace mocap::reconstruct::internal {

// The proper rigid fit of `from` onto `to` (same order, same size >= 3),
// each pair weighted (none: equally): its RMS marker distance, and the
// transform when asked.
double FitRms(std::span<const Eigen::Vector3d> from, std::span<const Eigen::Vector3d> to,
              RigidTransform* to_from_from, std::span<const double> weights = {});

// The smallest aligned RMS over all maps of the smaller shape's markers
// onto distinct markers of the other (the identity skipped when asked, for
// a shape against itself); infinity when none comes under `bound`.
double ShapeSeparation(const std::vector<Eigen::Vector3d>& a, const std::vector<Eigen::Vector3d>& b,
                       bool skip_identity, double bound);

}  // namespace mocap::reconstruct::internal
