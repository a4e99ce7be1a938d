// Floor calibration: the L-frame lying on the floor is triangulated with the
// calibrated rig, its markers identified by their pairwise distances, and the
// rig re-expressed in the L-frame's frame (origin at the corner on the floor,
// x along the long arm, z up = against gravity). For a rig solved without
// scale (single-marker mode) the L-frame also sets the scale.
#pragma once

#include <Eigen/Core>
#include <nlohmann/json_fwd.hpp>
#include <span>
#include <string>
#include <vector>

#include "mocap/calib/observations.h"
#include "mocap/calib/rig.h"
#include "mocap/calib/wand.h"
#include "mocap/core/status.h"
#include "mocap/core/termination.h"

namespace mocap::calib {

struct FloorOptions {
  // Rays from two cameras belong to one marker when they pass within this
  // distance of each other (metres). When solving scale the rig's units are
  // arbitrary: the tolerance is then taken relative to the rig's size, as
  // this distance for a rig whose cameras are on average 4 m from their
  // centroid.
  double max_ray_distance_m = 0.01;
  int min_cameras_per_marker = 2;
  // Solve the scale too (for rigs without metric scale).
  bool solve_scale = false;
  // Largest accepted RMS distance between the fitted L-frame model and the
  // triangulated markers; larger means a wrong L-frame file or a moved frame.
  double max_fit_rms_m = 0.005;
  // Bound on the search matching triangulated points to the L-frame's
  // markers (nodes visited); at the bound the best match found so far is
  // used (termination kIterationLimit), or none found is a NotConverged error.
  long max_search_nodes = 2'000'000;
};

// The options for floor calibration of `rig`: solve_scale when the rig's
// provenance says its scale is unknown (single-marker mode without a scale).
FloorOptions FloorOptionsForRig(const Rig& rig);

struct FloorResult {
  Rig rig;  // the input rig, cam_from_world now from the L-frame world, up_axis Z
  // new world from the rig's old world frame (with `scale` applied first:
  // x_new = new_from_old * (scale * x_old)).
  RigidTransform new_world_from_old_world;
  double scale = 1.0;
  // Triangulated L-frame markers in the new world frame, in L-frame order,
  // and their distance from the model, metres.
  std::vector<Eigen::Vector3d> markers_in_world_m;
  std::vector<double> marker_error_m;
  double fit_rms_m = 0.0;
  std::int64_t frames_used = 0;
  // kConverged: the marker identification searched every assignment;
  // kIterationLimit: it stopped at options.max_search_nodes with the best
  // found by then.
  Termination termination = Termination::kConverged;
  // "L-frame: 4 markers, 120 frames, fit RMS 0.412 mm, scale 1.000000
  // (converged)".
  std::string BriefReport() const;
};

// Errors name what was missing: e.g. "found 3 of the L-frame's 4 markers"
// or "L-frame fit RMS 12.3 mm exceeds 5 mm: check the L-frame file".
Result<FloorResult> CalibrateFloor(const Rig& rig, std::span<const BlobFrame> frames,
                                   const LFrameGeometry& lframe, const FloorOptions& options = {});

// The L-frame fit and each marker's position and error, as `mocap calibrate
// floor` prints them (the scale only when `options.solve_scale`).
std::string FloorSummaryText(const FloorResult& result, const LFrameGeometry& lframe,
                             const FloorOptions& options);
// {"frames_used", "fit_rms_mm", "scale", "marker_error_mm": [...]}.
nlohmann::json FloorResultJson(const FloorResult& result);

}  // namespace mocap::calib
