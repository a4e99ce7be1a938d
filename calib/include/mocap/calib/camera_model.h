// Pinhole camera with OpenCV-compatible lens distortion (k1 k2 p1 p2 k3, and
// optionally the rational k4 k5 k6). Camera frame: x right, y down, z
// forward (metres). Pixels: (0, 0) is the centre of the top-left pixel, as in
// OpenCV, so OpenCV intrinsics are used unchanged.
#pragma once

#include <optional>

#include <Eigen/Core>

#include "mocap/core/status.h"

namespace mocap::calib {

struct PinholeIntrinsics {
  double fx_px = 1.0;  // focal length in pixels along x
  double fy_px = 1.0;  // focal length in pixels along y
  double cx_px = 0.0;  // principal point, pixels
  double cy_px = 0.0;
};

// OpenCV's distortion coefficients, in OpenCV's order and meaning:
//   r2 = x^2 + y^2 (x, y normalised: X/Z, Y/Z)
//   radial = (1 + k1 r2 + k2 r2^2 + k3 r2^3) / (1 + k4 r2 + k5 r2^2 + k6 r2^3)
//   x' = x radial + 2 p1 x y + p2 (r2 + 2 x^2)
//   y' = y radial + p1 (r2 + 2 y^2) + 2 p2 x y
struct Distortion {
  double k1 = 0.0, k2 = 0.0, p1 = 0.0, p2 = 0.0, k3 = 0.0;
  double k4 = 0.0, k5 = 0.0, k6 = 0.0;  // rational model; all 0 = polynomial
  bool IsZero() const;
};

class CameraModel {
 public:
  CameraModel() = default;
  CameraModel(int width_px, int height_px, PinholeIntrinsics intrinsics, Distortion distortion);

  // Checks sizes > 0, finite positive focal lengths, finite coefficients.
  Status Validate() const;

  int width_px() const { return width_px_; }
  int height_px() const { return height_px_; }
  const PinholeIntrinsics& intrinsics() const { return intrinsics_; }
  const Distortion& distortion() const { return distortion_; }

  // Distortion of a normalised image point (x, y) = (X/Z, Y/Z).
  Eigen::Vector2d Distort(const Eigen::Vector2d& normalized) const;
  // Inverse of Distort, iterated to convergence (Newton on the analytic
  // Jacobian, falling back to fixed-point steps); nullopt if it does not
  // converge to 1e-12 in normalised units (1e-12 |d| for |d| > 1), if the
  // rational denominator would turn non-positive, or if the root found lies
  // beyond a fold of the model (the segment from the axis to it leaves the
  // region where the denominator, the radial factor and the Jacobian
  // determinant are positive): no ray through the lens is imaged there.
  std::optional<Eigen::Vector2d> Undistort(const Eigen::Vector2d& distorted_normalized) const;

  // Pixel of a point in the camera frame; nullopt when it is not in front of
  // the camera (Z <= 0 or NaN), where the rational denominator is not
  // positive, or when the pixel is not finite.
  std::optional<Eigen::Vector2d> Project(const Eigen::Vector3d& point_in_cam) const;
  // As Project, with d pixel / d point_in_cam (2x3, analytic).
  std::optional<Eigen::Vector2d> Project(const Eigen::Vector3d& point_in_cam,
                                         Eigen::Matrix<double, 2, 3>* jacobian) const;
  // Unit ray (camera frame) through a pixel; nullopt if undistortion fails.
  std::optional<Eigen::Vector3d> RayInCam(const Eigen::Vector2d& pixel) const;

  bool InImage(const Eigen::Vector2d& pixel) const {
    return pixel.x() >= -0.5 && pixel.y() >= -0.5 && pixel.x() < width_px_ - 0.5 &&
           pixel.y() < height_px_ - 0.5;
  }

 private:
  int width_px_ = 0;
  int height_px_ = 0;
  PinholeIntrinsics intrinsics_;
  Distortion distortion_;
};

}  // namespace mocap::calib
