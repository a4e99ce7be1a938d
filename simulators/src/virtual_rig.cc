#include "mocap/simulators/virtual_rig.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "mocap/core/euler.h"

namespace mocap::simulators {

Result<calib::Rig> MakeVirtualRig(const VirtualRigOptions& o) {
  if (o.num_cameras < 1) return InvalidArgumentError("a rig needs at least one camera");
  if (!(o.volume_size_m.minCoeff() > 0.0) || !(o.circle_radius_m > 0.0) || o.width_px < 1 ||
      o.height_px < 1 || !(o.margin >= 0.0 && o.margin < 0.5)) {
    return InvalidArgumentError("virtual rig: sizes must be positive and margin in [0, 0.5)");
  }
  const double half_diagonal = 0.5 * std::hypot(o.volume_size_m.x(), o.volume_size_m.y());
  if (o.circle_radius_m <= half_diagonal) {
    return InvalidArgumentError("virtual rig: camera circle (radius " +
                                std::to_string(o.circle_radius_m) +
                                " m) must lie outside the volume (half diagonal " +
                                std::to_string(half_diagonal) + " m)");
  }
  const Eigen::Vector3d centre(0.0, 0.0, 0.5 * o.volume_size_m.z());
  // Volume corners, to size the focal length so that all are in view.
  std::vector<Eigen::Vector3d> corners;
  for (int i = 0; i < 8; ++i) {
    corners.emplace_back((i & 1 ? 0.5 : -0.5) * o.volume_size_m.x(),
                         (i & 2 ? 0.5 : -0.5) * o.volume_size_m.y(),
                         (i & 4 ? 1.0 : 0.0) * o.volume_size_m.z());
  }
  calib::Rig rig;
  rig.up_axis = Axis::kZ;
  rig.provenance["source"] = "simulator (virtual rig)";
  for (int c = 0; c < o.num_cameras; ++c) {
    const double angle = 2.0 * kPi * c / o.num_cameras;
    const Eigen::Vector3d position(o.circle_radius_m * std::cos(angle),
                                   o.circle_radius_m * std::sin(angle), o.mount_height_m);
    // Camera axes in world: z towards the centre, x horizontal, y down-ish.
    const Eigen::Vector3d z = (centre - position).normalized();
    const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
    const Eigen::Vector3d y = z.cross(x);
    Eigen::Matrix3d world_from_cam_rotation;
    world_from_cam_rotation << x, y, z;
    const RigidTransform world_from_cam(world_from_cam_rotation, position);
    const RigidTransform cam_from_world = world_from_cam.Inverse();
    // Largest normalised image coordinate of any corner, per axis.
    double max_x = 0.0;
    double max_y = 0.0;
    for (const Eigen::Vector3d& corner : corners) {
      const Eigen::Vector3d p = cam_from_world * corner;
      if (p.z() <= 0.0) return InvalidArgumentError("virtual rig: the volume reaches behind a camera");
      max_x = std::max(max_x, std::abs(p.x() / p.z()));
      max_y = std::max(max_y, std::abs(p.y() / p.z()));
    }
    const double usable = 1.0 - o.margin;
    const double f = std::min(usable * 0.5 * o.width_px / max_x, usable * 0.5 * o.height_px / max_y);
    calib::RigCamera camera;
    camera.id = CameraId("sim-" + std::to_string(c));
    camera.model = calib::CameraModel(o.width_px, o.height_px,
                                      {f, f, 0.5 * (o.width_px - 1), 0.5 * (o.height_px - 1)},
                                      o.distortion);
    camera.cam_from_world = cam_from_world;
    rig.cameras.push_back(std::move(camera));
  }
  MOCAP_RETURN_IF_ERROR(calib::ValidateRig(rig));
  return rig;
}

}  // namespace mocap::simulators
