// Frame-to-frame marker tracking on top of triangulation. Each track
// predicts its position (constant velocity, or constant acceleration once it
// has three samples); each camera's nearest ray within the prediction gate
// goes to the track (a ray wanted by two tracks goes to the nearer), and the
// track's rays are triangulated. Rays left over go to free correspondence
// (FindMarkers); its markers continue a track that found no rays near its
// prediction, or start new tracks. A track seen by only one camera goes on
// from that ray alone for a few frames (the point on the ray nearest the
// prediction), so a marker briefly seen once keeps its identity; a track
// with no ray ends (lost). Free-running cameras: rays are moved by the
// track's velocity times the camera's time offset before triangulation.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include <Eigen/Core>

#include "mocap/calib/observations.h"
#include "mocap/calib/rig.h"
#include "mocap/core/status.h"
#include "mocap/reconstruct/marker_trajectories.h"
#include "mocap/reconstruct/triangulation.h"

namespace mocap::reconstruct {

struct TrackerOptions {
  TriangulationOptions triangulation;
  // A ray joins a track when it passes this close to the prediction, metres;
  // keep it under half the smallest marker spacing (MarkerSet::
  // SmallestSpacingM), or neighbouring markers steal each other's rays.
  double prediction_gate_m = 0.012;
  // Frames a track may go on from a single ray before it is ended; 0 ends
  // a track as soon as fewer than min_rays rays see it.
  int max_single_ray_frames = 6;
  // A track with a single point has no velocity yet, so its prediction is
  // where it was: a marker found by free correspondence continues it when it
  // lies within this speed times the frame interval (nearest pairs first),
  // so fast markers in the first frames keep their track.
  double max_speed_m_per_s = 10.0;
  // Free-running cameras: move each ray by the track's velocity times its
  // camera's time offset before gating and triangulation (false ignores the
  // offsets, as hardware-synchronised rigs may).
  bool compensate_time_offsets = true;
  // A marker of two rays may be a chance crossing the ghost rules let pass
  // (rays left over in a frame set that lacks cameras, say): a track it
  // starts is output once confirmed, from its third frame on, when the
  // velocity of its first two points predicts a third. Markers of three or
  // more rays start tracks at once.
  bool confirm_two_ray_tracks = true;
};
Status ValidateTrackerOptions(const TrackerOptions& options);

// One marker of one frame set, with the track it belongs to.
struct TrackedPoint {
  std::int64_t track_id = 0;  // unique over the session, from 0
  Eigen::Vector3d position_in_world_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d velocity_m_per_s = Eigen::Vector3d::Zero();  // the track's estimate
  double residual_m = 0.0;  // RMS ray distance (0 for single-ray points)
  int ray_count = 0;
  std::uint32_t camera_mask = 0;
  SampleSource source = SampleSource::kMeasured;  // kMeasured or kSingleRay
  bool new_track = false;   // first point of its track
};

struct TrackerStats {
  std::int64_t frames = 0;
  std::int64_t points = 0;            // points output
  std::int64_t single_ray_points = 0;
  std::int64_t tracks_started = 0;
  std::int64_t tracks_ended = 0;
  std::int64_t rays = 0;              // rays cast
  std::int64_t rays_unused = 0;       // rays that joined no marker
  std::int64_t blobs_not_undistorted = 0;
};

class MarkerTracker {
 public:
  static Result<MarkerTracker> Create(const calib::Rig& rig, const TrackerOptions& options);
  MarkerTracker(MarkerTracker&&) noexcept;
  MarkerTracker& operator=(MarkerTracker&&) noexcept;
  ~MarkerTracker();

  // One frame set at `time_s` (the set's instant, increasing; views'
  // time_offset_s are relative to it). Replaces `out` with this frame's
  // points. No allocation in steady state.
  void Process(const calib::BlobFrame& frame, double time_s, std::vector<TrackedPoint>& out);

  const TrackerStats& stats() const;
  const RigRays& rig_rays() const;

 private:
  struct Impl;
  explicit MarkerTracker(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace mocap::reconstruct
