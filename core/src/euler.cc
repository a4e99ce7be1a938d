#include "mocap/core/euler.h"

#include <cctype>
#include <cmath>
#include <string>

namespace mocap {
namespace {

constexpr std::array<std::array<int, 3>, 6> kAxes = {{
    {0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}}};
constexpr std::array<std::string_view, 6> kNames = {"XYZ", "XZY", "YXZ",
                                                    "YZX", "ZXY", "ZYX"};

Eigen::Vector3d Axis(int axis) { return Eigen::Vector3d::Unit(axis); }

}  // namespace

std::array<int, 3> EulerAxes(EulerOrder order) {
  return kAxes[static_cast<int>(order)];
}

std::string_view EulerOrderName(EulerOrder order) {
  return kNames[static_cast<int>(order)];
}

std::optional<EulerOrder> ParseEulerOrder(std::string_view text) {
  if (text.size() != 3) return std::nullopt;
  std::string upper;
  for (char c : text) upper += static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  for (int i = 0; i < 6; ++i) {
    if (kNames[i] == upper) return static_cast<EulerOrder>(i);
  }
  return std::nullopt;
}

std::optional<EulerOrder> EulerOrderFromAxes(int a0, int a1, int a2) {
  for (int i = 0; i < 6; ++i) {
    if (kAxes[i][0] == a0 && kAxes[i][1] == a1 && kAxes[i][2] == a2) {
      return static_cast<EulerOrder>(i);
    }
  }
  return std::nullopt;
}

Eigen::Quaterniond RotationFromEuler(EulerOrder order,
                                     const Eigen::Vector3d& angles_rad) {
  const auto axes = EulerAxes(order);
  return Eigen::Quaterniond(Eigen::AngleAxisd(angles_rad[0], Axis(axes[0])) *
                            Eigen::AngleAxisd(angles_rad[1], Axis(axes[1])) *
                            Eigen::AngleAxisd(angles_rad[2], Axis(axes[2])));
}

Eigen::Vector3d EulerFromRotation(EulerOrder order,
                                  const Eigen::Quaterniond& q) {
  // R = R_i(a) R_j(b) R_k(c); s = +1 for cyclic (i, j, k), -1 otherwise.
  const auto [i, j, k] = EulerAxes(order);
  const double s = ((j - i + 3) % 3 == 1) ? 1.0 : -1.0;
  const Eigen::Matrix3d r = q.normalized().toRotationMatrix();
  const double cos_b = std::hypot(r(i, i), r(i, j));
  const double b = std::atan2(s * r(i, k), cos_b);
  double a = 0.0;
  double c = 0.0;
  if (cos_b > 1e-12) {
    a = std::atan2(-s * r(j, k), r(k, k));
    // c from row j of R_i(-a) * R = R_j(b) * R_k(c), whose (j, i) and (j, j)
    // entries are s * sin(c) and cos(c). Taking c from r(i, j) and r(i, i)
    // instead (both ~cos_b) loses accuracy near the lock, and the errors of a
    // and c then do not cancel.
    const double sa = std::sin(a);
    const double ca = std::cos(a);
    c = std::atan2(s * ca * r(j, i) + sa * r(k, i),
                   ca * r(j, j) + s * sa * r(k, j));
  } else {
    // Gimbal lock: only a +- c is defined; put it all in a.
    a = std::atan2(s * r(k, j), r(j, j));
  }
  return {a, b, c};
}

}  // namespace mocap
