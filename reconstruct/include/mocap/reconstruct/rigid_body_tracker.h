// 6-DoF tracking of rigid bodies in the markers of each frame set. A body
// that is not tracked is found by its pairwise-distance signature among the
// free markers; a tracked one takes the markers near its predicted marker
// positions (its marker tracks first, then the nearest). The pose is the
// Kabsch/Umeyama fit of 3 or more markers; with 2 it is the prediction
// turned and moved onto them (flagged); with fewer the prediction is kept
// for a few frames, then the body is lost. A constant-velocity Kalman filter
// per body predicts and smooths; the raw fit is output as well.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "mocap/core/rigid_transform.h"
#include "mocap/core/status.h"
#include "mocap/reconstruct/rigid_body.h"
#include "mocap/reconstruct/tracker.h"

namespace mocap::reconstruct {

struct RigidBodyTrackerOptions {
  // A marker joins a body when within this distance of where the body's
  // prediction puts it, metres.
  double prediction_gate_m = 0.015;
  // Signature match: pairwise distances agree to within this, metres.
  double distance_tolerance_m = 0.004;
  // A marker further than this from the fit of the others is left out,
  // and a fit whose RMS marker residual is above max_residual_m refused,
  // metres.
  double max_marker_error_m = 0.003;
  double max_residual_m = 0.002;
  // A lost body is found again only with this many of its markers (all of
  // a body with fewer): 3 markers of a moving performer match some body's
  // triangle now and then; 4 hardly ever.
  int min_identify_markers = 4;
  // Frames a body goes on from its prediction with fewer than 2 markers
  // before it is lost.
  int max_predicted_frames = 10;
  // Kalman filter: white-noise acceleration (m/s^2) and angular
  // acceleration (rad/s^2) spectral densities, and the measurement noise of
  // the fitted pose (m, rad). Defaults chosen on simulated flights
  // (tests/reconstruct/rigid_body_sweep.cc, docs/rigid-bodies.md).
  double acceleration_noise_m_per_s2 = 0.3;
  double angular_acceleration_noise_rad_per_s2 = 0.1;
  double position_noise_m = 0.0002;
  double orientation_noise_rad = 0.0015;
  // A fit this far from the prediction is a manoeuvre the filter did not
  // expect (or a prediction that drifted): the filter starts again from the
  // fit instead of lagging (metres, radians).
  double manoeuvre_m = 0.003;
  double manoeuvre_rad = 0.03;
};
Status ValidateRigidBodyTrackerOptions(const RigidBodyTrackerOptions& options);

enum class RigidBodyState : std::uint8_t {
  kLost = 0,        // not seen; the pose is the last one, not to be used
  kTracked = 1,     // fitted to 3 or more markers
  kTwoMarkers = 2,  // the prediction turned onto 2 markers
  kPredicted = 3,   // fewer than 2 markers: the filter's prediction
};
const char* RigidBodyStateName(RigidBodyState state);

struct RigidBodyPose {
  RigidBodyState state = RigidBodyState::kLost;
  RigidTransform world_from_body;      // filtered
  RigidTransform world_from_body_raw;  // this frame's fit (tracked, two markers)
  Eigen::Vector3d velocity_m_per_s = Eigen::Vector3d::Zero();
  double residual_m = 0.0;  // RMS of the used markers about the raw fit
  int markers_used = 0;
  // Per body marker: the index of the point in this frame's points, or -1.
  std::vector<int> point_of_marker;
};

struct RigidBodyStats {
  std::int64_t frames = 0;
  std::int64_t identifications = 0;  // a lost body found by its signature
  std::int64_t losses = 0;
  std::int64_t refused_fits = 0;  // residual over max_residual_m
};

class RigidBodyTracker {
 public:
  static Result<RigidBodyTracker> Create(RigidBodySet set,
                                         const RigidBodyTrackerOptions& options = {});
  RigidBodyTracker(RigidBodyTracker&&) noexcept;
  RigidBodyTracker& operator=(RigidBodyTracker&&) noexcept;
  ~RigidBodyTracker();

  // One frame set's markers at `time_s` (increasing). Points with
  // `exclude[p]` true (e.g. the performer's labelled markers) are not
  // taken; empty: none excluded. `poses` gets one per body, in the set's
  // order (storage reused).
  void Process(std::span<const TrackedPoint> points, const std::vector<bool>& exclude,
               double time_s, std::vector<RigidBodyPose>& poses);
  void Reset();  // every body lost (a new session)

  const RigidBodySet& bodies() const;
  const RigidBodyStats& stats() const;

 private:
  struct Impl;
  explicit RigidBodyTracker(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace mocap::reconstruct
