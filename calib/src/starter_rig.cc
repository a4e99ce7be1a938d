#include "mocap/calib/starter_rig.h"

#include <fmt/format.h>

#include <cmath>

namespace mocap::calib {

Rig MakeStarterRig(const std::vector<StarterCamera>& cameras, double hfov_deg,
                   const std::string& source) {
  const double tan_half = std::tan(hfov_deg * M_PI / 360.0);
  Rig rig;
  for (const StarterCamera& camera : cameras) {
    const double focal_px = 0.5 * camera.width_px / tan_half;
    rig.cameras.push_back(
        {camera.id,
         CameraModel(camera.width_px, camera.height_px,
                     {focal_px, focal_px, 0.5 * camera.width_px, 0.5 * camera.height_px}, {}),
         RigidTransform()});
  }
  rig.provenance["source"] = source;
  rig.provenance["calibrated"] = "no: poses unknown, intrinsics from a " +
                                 fmt::format("{:g}", hfov_deg) + " deg field of view";
  return rig;
}

}  // namespace mocap::calib
