// Calibration props: a wand waved through the capture volume (for the rig
// calibration) and an L-frame lying on the floor (for the floor / world
// frame), as scenes the virtual cameras can film.
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "mocap/core/rigid_transform.h"
#include "mocap/core/status.h"
#include "mocap/simulators/scene.h"

namespace mocap::simulators {

struct WandOptions {
  // Marker centres along the wand, metres from the first marker; collinear.
  // Unequal spacing (here 200 mm and 300 mm) tells the ends apart.
  std::vector<double> marker_positions_m = {0.0, 0.20, 0.50};
  double marker_diameter_m = 0.014;
  double duration_s = 30.0;
  // Region the wand centre sweeps: x and y centred on the origin, z from the
  // floor; the default is the default capture volume less a margin.
  Eigen::Vector3d sweep_size_m{3.4, 3.4, 2.0};
  double sweep_floor_m = 0.25;   // lowest wand-centre height
  double speed_m_per_s = 1.5;    // mean speed of the wand centre (a brisk wave)
  double sample_rate_hz = 480.0; // scene samples (>= camera rate)
  std::uint32_t seed = 1;
};
Status ValidateWandOptions(const WandOptions& options);

// Markers "wand-0".. in wand order. The centre visits every cell of a
// 3x3x3 grid over the sweep region, in a seeded order, on a smooth
// (Catmull-Rom) path, while the wand turns through all directions, so every
// camera sees it at many places and angles. No capsules: the hand holding it
// is not modelled.
Result<SceneTrack> MakeWandTrack(const WandOptions& options = {});

// One marker (or LED) waved like the wand, for single-marker calibration:
// the wand's path with only its first marker, named "marker-0".
Result<SceneTrack> MakeSingleMarkerTrack(const WandOptions& options = {});

struct LFrameOptions {
  // Marker centres in the L-frame's own frame (x along the long arm, y along
  // the short arm, z up from the floor), metres. The default: the corner,
  // two on the long arm (200 mm and 500 mm) and one on the short arm
  // (300 mm), 4 markers with no two equal distances.
  std::vector<Eigen::Vector3d> markers_in_lframe_m = {
      {0.0, 0.0, 0.0}, {0.20, 0.0, 0.0}, {0.50, 0.0, 0.0}, {0.0, 0.30, 0.0}};
  double marker_diameter_m = 0.014;
  double frame_thickness_m = 0.01;  // marker centres sit this + a radius above the floor
  // Where the L-frame lies: the world frame is the lab's, so identity puts its
  // corner at the world origin, aligned with the axes.
  RigidTransform world_from_lframe;
  double duration_s = 2.0;
};
Status ValidateLFrameOptions(const LFrameOptions& options);

// Markers "lframe-0".., static.
Result<SceneTrack> MakeLFrameTrack(const LFrameOptions& options = {});

}  // namespace mocap::simulators
