// Rigid bodies over a whole take (the offline path, the same tracking as
// live): markers tracked, bodies tracked in each frame set, and the
// results as a poses CSV and as marker trajectories ("<body>-<k>", the
// measured points each body marker took) for the TRC/C3D files. With the
// simulator's truth, the accuracy: RigidBodyEvaluator.
#pragma once

#include <filesystem>
#include <functional>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "mocap/calib/observations.h"
#include "mocap/calib/rig.h"
#include "mocap/core/rigid_transform.h"
#include "mocap/core/status.h"
#include "mocap/reconstruct/marker_trajectories.h"
#include "mocap/reconstruct/rigid_body_tracker.h"
#include "mocap/reconstruct/tracker.h"

namespace mocap::reconstruct {

struct RigidBodyTake {
  RigidBodySet bodies;
  double frame_rate_hz = 0.0;
  int num_frames = 0;  // rows: frames[0] to the last frame set, gaps included
  // Frame-major, [frame * bodies + body]; lost where the set is missing.
  std::vector<RigidBodyPose> poses;
  MarkerTrajectories markers;  // "<body>-<k>", NaN where not seen
  RigidBodyStats stats;
  std::string Report() const;  // a line per body: frames tracked, two markers, lost
};

// Called after each frame set with its points and the bodies' poses.
using RigidBodyObserver =
    std::function<void(int row, double time_s, std::span<const TrackedPoint> points,
                       std::span<const RigidBodyPose> poses)>;

struct RigidBodyTakeOptions {
  TrackerOptions tracker;
  RigidBodyTrackerOptions bodies;
  // Offline, the poses are smoothed with no lag: the fitted poses of each
  // run of frames low-passed forwards and backwards (as the performer's
  // markers are), Hz; 0 keeps the real-time filter's poses.
  double lowpass_cutoff_hz = 6.0;
};

// `observer` sees each set's real-time poses (before the offline smoothing).
Result<RigidBodyTake> TrackRigidBodiesInTake(const calib::Rig& rig, RigidBodySet bodies,
                                             std::span<const calib::BlobFrame> frames,
                                             std::span<const double> times_s, double frame_rate_hz,
                                             const RigidBodyTakeOptions& options = {},
                                             const RigidBodyObserver& observer = {});

// The zero-phase smoothing above, on its own: world_from_body of every
// tracked or two-marker frame from the low-passed fits.
Status SmoothRigidBodyPoses(RigidBodyTake& take, double cutoff_hz);

// frame,time_s,body,state,x_m,y_m,z_m,qw,qx,qy,qz,residual_mm,markers and
// the raw fit's x..qz (raw_x_m ...); rows of every body every frame.
std::string FormatRigidBodyPosesCsv(const RigidBodyTake& take);
Status WriteRigidBodyPosesCsv(const std::filesystem::path& path, const RigidBodyTake& take);

// Columns of `b` appended to `a` (same rate and frame count; names must
// not clash).
Result<MarkerTrajectories> AppendMarkers(const MarkerTrajectories& a, const MarkerTrajectories& b);

// Tracking against the truth, frame by frame.
struct RigidBodyAccuracy {
  std::int64_t frames = 0;
  // Frames where 3 or more of the body's markers were triangulated (a point
  // within 5 mm of where the truth puts the marker), and of those tracked.
  std::int64_t frames_seen = 0;
  std::int64_t frames_seen_tracked = 0;
  std::int64_t identity_swaps = 0;  // a body reported where another one is
  std::int64_t wrong_poses = 0;     // reported more than 10 mm from its truth
  double position_rms_m = 0.0;      // tracked frames (3 or more markers)
  double orientation_rms_deg = 0.0;
  double raw_position_rms_m = 0.0;  // the same frames, the unfiltered fit
  double raw_orientation_rms_deg = 0.0;
  double TrackedShare() const {
    return frames_seen > 0 ? static_cast<double>(frames_seen_tracked) / frames_seen : 1.0;
  }
  std::string Report() const;
};

class RigidBodyEvaluator {
 public:
  explicit RigidBodyEvaluator(RigidBodySet bodies);
  // Per body: its markers triangulated this frame (a point within 5 mm of
  // where the truth puts the marker); 0 where the truth is none.
  std::vector<int> MarkersSeen(std::span<const TrackedPoint> points,
                               std::span<const std::optional<RigidTransform>> truth) const;
  // One frame: the markers seen, the poses and each body's true pose (none:
  // the truth does not cover this frame, it is skipped).
  void Add(std::span<const int> markers_seen, std::span<const RigidBodyPose> poses,
           std::span<const std::optional<RigidTransform>> truth);
  RigidBodyAccuracy Overall() const;
  RigidBodyAccuracy Body(int body) const;

 private:
  struct Sums {
    RigidBodyAccuracy counts;
    double position_sq = 0, angle_sq = 0, raw_position_sq = 0, raw_angle_sq = 0;
    std::int64_t n = 0;
  };
  static RigidBodyAccuracy Finish(const Sums& sums);
  RigidBodySet bodies_;
  std::vector<Sums> sums_;
};

}  // namespace mocap::reconstruct
