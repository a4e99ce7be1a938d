// An uncalibrated starter rig: the cameras attached to a machine named by
// their ids, for a wand calibration to solve. Only the image size is known;
// the focal length comes from the lenses' field of view and the poses are
// unknown.
#pragma once

#include <string>
#include <vector>

#include "mocap/calib/rig.h"
#include "mocap/core/ids.h"

namespace mocap::calib {

struct StarterCamera {
  CameraId id;
  int width_px = 0;  // the size the camera streams at
  int height_px = 0;
};

// A rig of `cameras` in order: pinhole intrinsics from the horizontal field
// of view `hfov_deg` (square pixels, principal point at the image centre, no
// distortion), identity poses, and provenance naming `source` and saying it
// is not calibrated.
Rig MakeStarterRig(const std::vector<StarterCamera>& cameras, double hfov_deg,
                   const std::string& source);

}  // namespace mocap::calib
