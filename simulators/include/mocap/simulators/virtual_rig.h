// A virtual IR camera rig placed around a capture volume, looking inward, as
// a real six-camera installation is laid out: cameras evenly spaced on a
// circle outside the volume, mounted high and tilted down at its centre.
#pragma once

#include <Eigen/Core>

#include "mocap/calib/rig.h"
#include "mocap/core/status.h"

namespace mocap::simulators {

struct VirtualRigOptions {
  int num_cameras = 6;
  // Capture volume: x and y centred on the world origin, z (up) from the floor.
  Eigen::Vector3d volume_size_m{4.0, 4.0, 2.5};
  // Camera circle: radius from the volume's vertical axis and mount height.
  double circle_radius_m = 4.5;
  double mount_height_m = 2.8;
  int width_px = 1280;   // also 640x480 and 320x240
  int height_px = 1024;
  // Focal length chosen so that the whole volume is in view with this margin
  // (fraction of the image half-size kept free at the edges).
  double margin = 0.05;
  calib::Distortion distortion;  // the same lens on every camera
};

// Cameras "sim-0".."sim-N-1", world Z up, each looking at the volume centre.
// Fails on fewer than 1 camera, a non-positive size, or a circle inside the
// volume.
Result<calib::Rig> MakeVirtualRig(const VirtualRigOptions& options = {});

}  // namespace mocap::simulators
