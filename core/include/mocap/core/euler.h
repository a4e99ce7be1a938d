// Euler angles as motion files write them. The order names the axes in the
// order of the matrix product: order XYZ means R = Rx(a0) * Ry(a1) * Rz(a2)
// (so, applied to a column vector, Z acts first). Angles in radians.
#pragma once

#include <array>
#include <optional>
#include <string_view>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace mocap {

enum class EulerOrder { kXYZ, kXZY, kYXZ, kYZX, kZXY, kZYX };

// The axes (0 = x, 1 = y, 2 = z) in product order.
std::array<int, 3> EulerAxes(EulerOrder order);
std::string_view EulerOrderName(EulerOrder order);  // "XYZ", ...
// Parses "XYZ", "zyx", ... (case-insensitive). nullopt if not one of the six.
std::optional<EulerOrder> ParseEulerOrder(std::string_view text);
// The order whose product order is the given axes.
std::optional<EulerOrder> EulerOrderFromAxes(int a0, int a1, int a2);

// angles_rad[i] is the angle about axis EulerAxes(order)[i].
Eigen::Quaterniond RotationFromEuler(EulerOrder order,
                                     const Eigen::Vector3d& angles_rad);
// Inverse of RotationFromEuler; the middle angle is in [-pi/2, pi/2].
Eigen::Vector3d EulerFromRotation(EulerOrder order, const Eigen::Quaterniond& q);

constexpr double kPi = 3.14159265358979323846;
constexpr double DegToRad(double deg) { return deg * kPi / 180.0; }
constexpr double RadToDeg(double rad) { return rad * 180.0 / kPi; }

}  // namespace mocap
