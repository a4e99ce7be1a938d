// Rigid transforms named `b_from_a`: x_in_b = b_from_a * x_in_a, so names
// cancel in chains (c_from_a = c_from_b * b_from_a). Translation in metres.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace mocap {

class RigidTransform {
 public:
  RigidTransform() = default;  // identity
  RigidTransform(const Eigen::Quaterniond& rotation,
                 const Eigen::Vector3d& translation_m)
      : rotation_(rotation.normalized()), translation_m_(translation_m) {}
  RigidTransform(const Eigen::Matrix3d& rotation,
                 const Eigen::Vector3d& translation_m)
      : RigidTransform(Eigen::Quaterniond(rotation), translation_m) {}

  static RigidTransform Identity() { return {}; }
  static RigidTransform FromTranslation(const Eigen::Vector3d& translation_m) {
    return {Eigen::Quaterniond::Identity(), translation_m};
  }
  static RigidTransform FromRotation(const Eigen::Quaterniond& rotation) {
    return {rotation, Eigen::Vector3d::Zero()};
  }

  const Eigen::Quaterniond& rotation() const { return rotation_; }
  Eigen::Matrix3d rotation_matrix() const { return rotation_.toRotationMatrix(); }
  const Eigen::Vector3d& translation_m() const { return translation_m_; }

  // a_from_b for this b_from_a.
  RigidTransform Inverse() const {
    const Eigen::Quaterniond inv = rotation_.conjugate();
    return {inv, -(inv * translation_m_)};
  }

  // c_from_a = c_from_b * b_from_a.
  RigidTransform operator*(const RigidTransform& b_from_a) const {
    return {rotation_ * b_from_a.rotation_,
            rotation_ * b_from_a.translation_m_ + translation_m_};
  }

  // point_in_b = b_from_a * point_in_a.
  Eigen::Vector3d operator*(const Eigen::Vector3d& point_in_a) const {
    return rotation_ * point_in_a + translation_m_;
  }

  Eigen::Matrix4d ToMatrix() const;

 private:
  Eigen::Quaterniond rotation_ = Eigen::Quaterniond::Identity();
  Eigen::Vector3d translation_m_ = Eigen::Vector3d::Zero();
};

// Angle of the relative rotation between a and b, radians in [0, pi].
double RotationDistanceRad(const RigidTransform& a, const RigidTransform& b);

}  // namespace mocap
