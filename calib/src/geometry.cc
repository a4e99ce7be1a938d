#include "mocap/calib/geometry.h"

#include <cmath>

#include <Eigen/Dense>
#include <Eigen/Geometry>

namespace mocap::calib {

std::optional<Eigen::Vector3d> IntersectRays(std::span<const WorldRay> rays) {
  if (rays.size() < 2) return std::nullopt;
  // Minimise sum |(I - d d^T)(x - o)|^2: normal equations A x = b with
  // A = sum (I - d d^T), b = sum (I - d d^T) o.
  Eigen::Matrix3d a = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  for (const WorldRay& ray : rays) {
    const Eigen::Vector3d d = ray.direction.normalized();
    const Eigen::Matrix3d p = Eigen::Matrix3d::Identity() - d * d.transpose();
    a += p;
    b += p * ray.origin_m;
  }
  // Parallel rays leave A rank 2: refuse rather than return a point at an
  // arbitrary depth.
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(a);
  const Eigen::Vector3d values = eigen.eigenvalues();
  if (!(values(0) > 1e-9 * values(2))) return std::nullopt;
  const Eigen::Vector3d x = a.ldlt().solve(b);
  if (!x.allFinite()) return std::nullopt;
  return x;
}

double RayDistance(const WorldRay& ray, const Eigen::Vector3d& point_m) {
  const Eigen::Vector3d d = ray.direction.normalized();
  const Eigen::Vector3d v = point_m - ray.origin_m;
  return (v - d * d.dot(v)).norm();
}

std::optional<Similarity> AlignPoints(std::span<const Eigen::Vector3d> a,
                                      std::span<const Eigen::Vector3d> b, bool with_scale) {
  if (a.size() != b.size() || a.size() < 3) return std::nullopt;
  Eigen::Matrix3Xd src(3, a.size());
  Eigen::Matrix3Xd dst(3, b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    src.col(static_cast<Eigen::Index>(i)) = a[i];
    dst.col(static_cast<Eigen::Index>(i)) = b[i];
  }
  // Collinear (or coincident) sources leave the rotation about their line
  // undetermined.
  const Eigen::Vector3d mean = src.rowwise().mean();
  const Eigen::Matrix3d spread = (src.colwise() - mean) * (src.colwise() - mean).transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(spread);
  if (!(eigen.eigenvalues()(1) > 1e-12 * std::max(1.0, eigen.eigenvalues()(2)))) return std::nullopt;
  const Eigen::Matrix4d t = Eigen::umeyama(src, dst, with_scale);
  if (!t.allFinite()) return std::nullopt;
  Similarity s;
  const Eigen::Matrix3d sr = t.topLeftCorner<3, 3>();
  s.scale = with_scale ? std::cbrt(sr.determinant()) : 1.0;
  if (!(s.scale > 0.0)) return std::nullopt;
  s.rigid = RigidTransform(Eigen::Matrix3d(sr / s.scale), Eigen::Vector3d(t.topRightCorner<3, 1>()));
  return s;
}

}  // namespace mocap::calib
