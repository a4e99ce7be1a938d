#include "mocap/calib/camera_model.h"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <initializer_list>
#include <string>

#include "mocap/core/text.h"

namespace mocap::calib {
namespace {

// Undistort stops when |Distort(u) - d| is below this (normalised units). For
// |d| > 1 it is scaled by |d|: a fixed absolute bound would ask for more digits
// than a double holds far off axis.
constexpr double kUndistortTolerance = 1e-12;
constexpr int kUndistortMaxIterations = 50;
// Step halvings tried before a Newton step is given up for a fixed-point one;
// 2^-40 of a step is far below any useful update.
constexpr int kMaxStepHalvings = 40;
// Below this |det J| the Newton step is numerically meaningless (the map
// folds there), so the fixed-point step is taken instead.
constexpr double kMinJacobianDeterminant = 1e-12;
// Points checked on the segment from the axis to a root of Undistort. A fold
// narrower than 1/32 of the segment would slip through; the low-degree
// polynomials of fitted lenses do not fold that sharply, and a fixed count
// keeps the cost per ray bounded.
constexpr int kFoldSamples = 32;

// Distort evaluated at one point, with the pieces the inverse and the
// Jacobians need.
struct DistortionEval {
  Eigen::Vector2d distorted;
  Eigen::Matrix2d jacobian;  // d distorted / d normalised
  double radial = 1.0;       // (1 + k1 r2 + ...) / (1 + k4 r2 + ...)
  double denominator = 1.0;  // 1 + k4 r2 + k5 r2^2 + k6 r2^3
};

// The formula of the header, in Horner form, with its analytic Jacobian (which
// is symmetric for this model: d x'/d y == d y'/d x).
DistortionEval Evaluate(const Distortion& d, const Eigen::Vector2d& normalized) {
  const double x = normalized.x();
  const double y = normalized.y();
  const double r2 = x * x + y * y;
  const double num = 1.0 + r2 * (d.k1 + r2 * (d.k2 + r2 * d.k3));
  const double den = 1.0 + r2 * (d.k4 + r2 * (d.k5 + r2 * d.k6));
  const double dnum = d.k1 + r2 * (2.0 * d.k2 + r2 * 3.0 * d.k3);  // d num / d r2
  const double dden = d.k4 + r2 * (2.0 * d.k5 + r2 * 3.0 * d.k6);  // d den / d r2
  const double radial = num / den;
  const double dradial = (dnum * den - num * dden) / (den * den);  // d radial / d r2

  DistortionEval e;
  e.radial = radial;
  e.denominator = den;
  e.distorted.x() = x * radial + 2.0 * d.p1 * x * y + d.p2 * (r2 + 2.0 * x * x);
  e.distorted.y() = y * radial + d.p1 * (r2 + 2.0 * y * y) + 2.0 * d.p2 * x * y;
  // d r2 / dx = 2x, d r2 / dy = 2y.
  const double cross = 2.0 * x * y * dradial + 2.0 * d.p1 * x + 2.0 * d.p2 * y;
  e.jacobian(0, 0) = radial + 2.0 * x * x * dradial + 2.0 * d.p1 * y + 6.0 * d.p2 * x;
  e.jacobian(0, 1) = cross;
  e.jacobian(1, 0) = cross;
  e.jacobian(1, 1) = radial + 2.0 * y * y * dradial + 6.0 * d.p1 * y + 2.0 * d.p2 * x;
  return e;
}

// True when the segment from the optical axis to `normalized` stays where the
// model is a regular, orientation-preserving map (positive denominator, radial
// factor and Jacobian determinant). A root of Undistort that fails this lies
// beyond a fold of the polynomial: Distort reaches the same distorted point
// again there, but no ray through the lens does, so the root is a wrong ray.
bool OnPrincipalSheet(const Distortion& d, const Eigen::Vector2d& normalized) {
  for (int i = 1; i <= kFoldSamples; ++i) {
    const DistortionEval e = Evaluate(d, (static_cast<double>(i) / kFoldSamples) * normalized);
    if (!(e.denominator > 0.0 && e.radial > 0.0 && e.jacobian.determinant() > 0.0)) return false;
  }
  return true;
}

bool AllFinite(std::initializer_list<double> values) {
  return std::all_of(values.begin(), values.end(), [](double v) { return std::isfinite(v); });
}

// For error messages: std::to_string's fixed 6 decimals would print a tiny
// focal length as 0.000000.
}  // namespace

bool Distortion::IsZero() const {
  return k1 == 0.0 && k2 == 0.0 && p1 == 0.0 && p2 == 0.0 && k3 == 0.0 && k4 == 0.0 && k5 == 0.0 &&
         k6 == 0.0;
}

CameraModel::CameraModel(int width_px, int height_px, PinholeIntrinsics intrinsics,
                         Distortion distortion)
    : width_px_(width_px),
      height_px_(height_px),
      intrinsics_(intrinsics),
      distortion_(distortion) {}

Status CameraModel::Validate() const {
  if (width_px_ <= 0 || height_px_ <= 0) {
    return InvalidArgumentError("camera model: image size must be positive, got " +
                                std::to_string(width_px_) + "x" + std::to_string(height_px_) +
                                " px");
  }
  const PinholeIntrinsics& k = intrinsics_;
  // `!(f > 0)` also rejects NaN.
  if (!std::isfinite(k.fx_px) || !(k.fx_px > 0.0)) {
    return InvalidArgumentError("camera model: fx_px must be finite and > 0, got " +
                                text::FormatSignificant(k.fx_px, 9));
  }
  if (!std::isfinite(k.fy_px) || !(k.fy_px > 0.0)) {
    return InvalidArgumentError("camera model: fy_px must be finite and > 0, got " +
                                text::FormatSignificant(k.fy_px, 9));
  }
  if (!AllFinite({k.cx_px, k.cy_px})) {
    return InvalidArgumentError("camera model: principal point must be finite, got (" +
                                text::FormatSignificant(k.cx_px, 9) + ", " +
                                text::FormatSignificant(k.cy_px, 9) + ")");
  }
  const Distortion& d = distortion_;
  const struct {
    const char* name;
    double value;
  } coefficients[] = {{"k1", d.k1}, {"k2", d.k2}, {"p1", d.p1}, {"p2", d.p2},
                      {"k3", d.k3}, {"k4", d.k4}, {"k5", d.k5}, {"k6", d.k6}};
  for (const auto& c : coefficients) {
    if (!std::isfinite(c.value)) {
      return InvalidArgumentError(std::string("camera model: distortion coefficient ") + c.name +
                                  " must be finite, got " + text::FormatSignificant(c.value, 9));
    }
  }
  return Status::Ok();
}

Eigen::Vector2d CameraModel::Distort(const Eigen::Vector2d& normalized) const {
  return Evaluate(distortion_, normalized).distorted;
}

std::optional<Eigen::Vector2d> CameraModel::Undistort(
    const Eigen::Vector2d& distorted_normalized) const {
  const Eigen::Vector2d& target = distorted_normalized;
  if (!target.allFinite()) return std::nullopt;
  // Exact, and spares the common undistorted camera the iteration.
  if (distortion_.IsZero()) return target;

  const double tolerance = kUndistortTolerance * std::max(1.0, target.norm());
  const Distortion& dist = distortion_;

  // The distorted point is the usual start: distortion is a perturbation of
  // the identity near the axis, so it lies in the basin of the right root.
  Eigen::Vector2d u = target;
  DistortionEval eval = Evaluate(dist, u);
  if (!(eval.denominator > 0.0)) return std::nullopt;
  double residual = (eval.distorted - target).norm();

  for (int iteration = 0; iteration <= kUndistortMaxIterations; ++iteration) {
    if (residual < tolerance) {
      if (OnPrincipalSheet(dist, u)) return u;
      return std::nullopt;
    }
    if (iteration == kUndistortMaxIterations) break;

    const Eigen::Vector2d error = eval.distorted - target;
    bool stepped = false;
    const double det = eval.jacobian.determinant();
    if (std::abs(det) > kMinJacobianDeterminant) {
      // Newton's direction descends |error|^2 wherever J is regular, so
      // halving the step finds a decrease unless rounding already dominates
      // (damped Newton).
      const Eigen::Vector2d step = -eval.jacobian.inverse() * error;
      double scale = 1.0;
      for (int halving = 0; halving < kMaxStepHalvings && !stepped; ++halving, scale *= 0.5) {
        const Eigen::Vector2d trial = u + scale * step;
        const DistortionEval trial_eval = Evaluate(dist, trial);
        if (!(trial_eval.denominator > 0.0)) continue;  // left the model's domain
        const double trial_residual = (trial_eval.distorted - target).norm();
        if (trial_residual < residual) {
          u = trial;
          eval = trial_eval;
          residual = trial_residual;
          stepped = true;
        }
      }
    }
    if (!stepped) {
      // Singular J (or no descent within the halvings): OpenCV's fixed-point
      // step u = (d - tangential(u)) / radial(u), kept only if it helps.
      if (!(std::abs(eval.radial) > 0.0)) return std::nullopt;
      const Eigen::Vector2d tangential = eval.distorted - eval.radial * u;
      const Eigen::Vector2d trial = (target - tangential) / eval.radial;
      const DistortionEval trial_eval = Evaluate(dist, trial);
      if (!(trial_eval.denominator > 0.0)) return std::nullopt;
      const double trial_residual = (trial_eval.distorted - target).norm();
      if (!(trial_residual < residual)) return std::nullopt;
      u = trial;
      eval = trial_eval;
      residual = trial_residual;
    }
  }
  return std::nullopt;
}

std::optional<Eigen::Vector2d> CameraModel::Project(const Eigen::Vector3d& point_in_cam) const {
  return Project(point_in_cam, nullptr);
}

std::optional<Eigen::Vector2d> CameraModel::Project(const Eigen::Vector3d& point_in_cam,
                                                    Eigen::Matrix<double, 2, 3>* jacobian) const {
  const double z = point_in_cam.z();
  if (!(z > 0.0)) return std::nullopt;  // behind the camera, on its plane, or NaN
  const double inv_z = 1.0 / z;
  const Eigen::Vector2d normalized(point_in_cam.x() * inv_z, point_in_cam.y() * inv_z);
  const DistortionEval eval = Evaluate(distortion_, normalized);
  // Where the rational denominator is not positive the model has a pole or
  // flips the image; no real lens images the point there.
  if (!(eval.denominator > 0.0)) return std::nullopt;
  const PinholeIntrinsics& k = intrinsics_;
  const Eigen::Vector2d pixel(k.fx_px * eval.distorted.x() + k.cx_px,
                              k.fy_px * eval.distorted.y() + k.cy_px);
  if (!pixel.allFinite()) return std::nullopt;
  if (jacobian != nullptr) {
    // d normalised / d point: perspective division.
    Eigen::Matrix<double, 2, 3> d_normalized;
    d_normalized << inv_z, 0.0, -normalized.x() * inv_z,  //
        0.0, inv_z, -normalized.y() * inv_z;
    // Then distortion, then the focal scaling (rows scaled by fx, fy).
    *jacobian = eval.jacobian * d_normalized;
    jacobian->row(0) *= k.fx_px;
    jacobian->row(1) *= k.fy_px;
  }
  return pixel;
}

std::optional<Eigen::Vector3d> CameraModel::RayInCam(const Eigen::Vector2d& pixel) const {
  const PinholeIntrinsics& k = intrinsics_;
  const Eigen::Vector2d distorted((pixel.x() - k.cx_px) / k.fx_px, (pixel.y() - k.cy_px) / k.fy_px);
  const std::optional<Eigen::Vector2d> normalized = Undistort(distorted);
  if (!normalized) return std::nullopt;
  return Eigen::Vector3d(normalized->x(), normalized->y(), 1.0).normalized();
}

}  // namespace mocap::calib
