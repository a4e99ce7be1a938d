// Small multi-view geometry helpers shared by calibration and reconstruction.
#pragma once

#include <optional>
#include <span>

#include <Eigen/Core>

#include "mocap/core/rigid_transform.h"

namespace mocap::calib {

// A ray in the world frame: origin (camera centre) and unit direction.
struct WorldRay {
  Eigen::Vector3d origin_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d direction = Eigen::Vector3d::UnitZ();
};

// Point nearest all rays in the least-squares sense (sum of squared
// perpendicular distances); nullopt for fewer than 2 rays or parallel rays.
std::optional<Eigen::Vector3d> IntersectRays(std::span<const WorldRay> rays);

// Perpendicular distance of `point` from `ray`, metres.
double RayDistance(const WorldRay& ray, const Eigen::Vector3d& point_m);

struct Similarity {
  RigidTransform rigid;  // b_from_a without scale
  double scale = 1.0;
  Eigen::Vector3d Apply(const Eigen::Vector3d& a) const {
    return rigid * (scale * a);
  }
};

// Least-squares b_from_a (Umeyama) mapping points `a` onto `b`; with
// `with_scale` false the scale is 1. nullopt for fewer than 3 points or a
// degenerate (collinear) set.
std::optional<Similarity> AlignPoints(std::span<const Eigen::Vector3d> a,
                                      std::span<const Eigen::Vector3d> b, bool with_scale);

}  // namespace mocap::calib
