// Labelled 3-D marker trajectories: what reconstruction produces and what
// TRC and C3D files hold. Positions are metres in the world (lab) frame,
// whose up axis is recorded; file units are converted at the file boundary.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "mocap/core/skeleton.h"
#include "mocap/core/status.h"

namespace mocap::reconstruct {

// How a sample came to be.
enum class SampleSource : std::uint8_t {
  kMissing = 0,    // no position (NaN)
  kMeasured = 1,   // triangulated from two or more rays
  kSingleRay = 2,  // one ray, depth from the track's prediction
  kFilled = 3,     // gap filled (spline or rigid neighbours), not measured
};

struct MarkerTrajectories {
  std::vector<std::string> marker_names;  // unique, non-empty
  double frame_rate_hz = 0.0;
  int num_frames = 0;
  // Frame number of row 0 as files count (TRC Frame#, C3D first frame;
  // 1 for files we write) and its time, seconds.
  int first_frame_number = 1;
  double first_time_s = 0.0;
  Axis up_axis = Axis::kZ;
  // Frame-major, [frame * num_markers() + marker]; NaN where missing.
  std::vector<Eigen::Vector3d> positions_m;
  // Either empty or one per sample. C3D keeps both: residual (metres, -1
  // where invalid/unknown) and the mask of cameras that saw the marker
  // (bit i = camera i, 7 bits in C3D). Residual 0 with no camera marks a
  // computed point (gap-filled), as in C3D.
  std::vector<float> residual_m;
  std::vector<std::uint8_t> camera_mask;
  // Either empty (every finite sample measured) or one per sample.
  std::vector<SampleSource> source;

  int num_markers() const { return static_cast<int>(marker_names.size()); }
  std::size_t Offset(int frame, int marker) const {
    return static_cast<std::size_t>(frame) * marker_names.size() + static_cast<std::size_t>(marker);
  }
  const Eigen::Vector3d& At(int frame, int marker) const {
    return positions_m[Offset(frame, marker)];
  }
  Eigen::Vector3d& At(int frame, int marker) { return positions_m[Offset(frame, marker)]; }
  bool Present(int frame, int marker) const { return At(frame, marker).allFinite(); }
  double TimeS(int frame) const { return first_time_s + frame / frame_rate_hz; }
  int FindMarker(const std::string& name) const;  // -1 if absent
};

// `num_frames` x markers, all missing, the optional per-sample vectors empty.
MarkerTrajectories MakeEmptyTrajectories(std::vector<std::string> marker_names,
                                         double frame_rate_hz, int num_frames);

// Checks names (unique, non-empty), rate > 0, sizes of every per-sample vector.
Status ValidateTrajectories(const MarkerTrajectories& trajectories);

// Names of the markers present in no frame, in column order.
std::vector<std::string> NeverPresentMarkers(const MarkerTrajectories& trajectories);

}  // namespace mocap::reconstruct
