// Assembles frame sets from N cameras' detections as they arrive, in arrival
// order, from any camera. Hardware-triggered cameras are grouped by trigger
// (sequence counters aligned once by time, then followed by sequence deltas);
// free-running cameras are paired at instants of the nominal rate on the host
// clock by exposure times mapped onto it through a per-camera clock fit
// (offset and drift, estimated online from the lower envelope of arrival vs
// exposure time), each frame keeping its skew from its set's instant.
//
// Driven without threads or wall clock: Push() frames as they arrive, then
// PopReady(now) completed sets. A set completes when every camera has either
// contributed or moved past it, or when its deadline (expected arrival plus
// set_timeout_s) passes, so a dead or stalled camera never blocks the others;
// such sets are marked partial. Storage is recycled: with move-Push and a
// reused `out` set, steady state does not allocate.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "mocap/capture/detection.h"
#include "mocap/core/status.h"
#include "mocap/core/time.h"

namespace mocap::capture {


struct SynchronizerOptions {
  int num_cameras = 0;  // cameras in the session; slots per set
  SyncMode mode = SyncMode::kHardwareTrigger;
  double frame_rate_hz = 120.0;  // nominal frame (trigger) rate
  // How long past a set's expected arrival to wait for a late camera before
  // completing the set without it, seconds. Free-running sets also wait the
  // half period a nearest frame may lie after the set's instant.
  double set_timeout_s = 0.005;
  // Sliding window of each camera's clock fit, seconds of sensor time.
  double clock_fit_window_s = 30.0;
  // Drift is fitted only once the window spans this long, seconds; shorter
  // spans give slopes noisier than a typical crystal's drift.
  double min_drift_fit_span_s = 2.0;
  // Fraction of the window's points, those of lowest latency, the lower-
  // envelope fit uses, (0, 1]. Lower ignores more of the delivery delays'
  // upper tail; higher averages more points (1 is plain least squares, best
  // only for symmetric jitter). 0.5 ignores any tail up to half the frames.
  double envelope_fraction = 0.5;
  // A frame whose sensor time disagrees with the camera's counter and frame
  // period, or that arrives this much earlier than its fitted mapping allows
  // (on 3 consecutive frames), is a clock jump: the camera's fit restarts.
  // Seconds.
  double clock_jump_gate_s = 0.001;
  // Exposure start to earliest arrival, seconds, if known. The clock fit maps
  // to the earliest-arrival envelope; this is subtracted so set times are
  // exposure starts. 0 leaves them offset by that constant.
  double min_latency_s = 0.0;
  // After this many consecutive sets without a camera, sets stop waiting for
  // it until it delivers again (a dead camera then costs no latency).
  int stall_after_missed_sets = 3;
  // Completed sets kept for the caller beyond the open ones; when the caller
  // does not collect, the oldest are discarded and counted.
  int max_uncollected_sets = 32;
  // Sets each camera's skew statistics cover.
  int skew_history_sets = 256;
};

// Checks every field; the message names the first bad one.
Status ValidateSynchronizerOptions(const SynchronizerOptions& options);

// What happened to one pushed frame.
enum class PushOutcome {
  kAccepted,       // placed in an open set
  kRepeated,       // same sequence as the camera's previous frame: rejected
  kOutOfOrder,     // lower sequence than an earlier frame: rejected
  kLate,           // its set was already completed: rejected
  kHeldOut,        // disagrees with the camera's clock or alignment: rejected
                   // while that is being confirmed
  kDisplaced,      // free-running: a nearer frame of the same camera holds its set
  kInvalidCamera,  // camera index outside [0, num_cameras)
};

struct CameraSyncStats {
  std::int64_t frames_received = 0;  // every frame pushed for this camera
  std::int64_t frames_in_sets = 0;   // frames in completed sets
  std::int64_t dropped = 0;          // sequence gaps: counted but never delivered
  std::int64_t out_of_order = 0;     // rejected: sequence below an earlier one
  std::int64_t repeated = 0;         // rejected: sequence equal to the previous
  // Rejected: arrived after its set completed (also a free-running camera
  // slipping against the cadence right after a set it already filled).
  std::int64_t late = 0;
  std::int64_t held_out = 0;      // rejected: clock or alignment disagreement
  std::int64_t displaced = 0;     // free-running: lost its set to a nearer frame
  std::int64_t clock_jumps = 0;   // detected jumps (fit restarted)
  std::int64_t realignments = 0;  // hardware: sequence-to-trigger alignment corrected
  // Counter restarted: a rising run of 8 sequences below the last accepted
  // (the run's first 7 count as out_of_order); the camera is re-aligned.
  std::int64_t restarts = 0;
  std::int64_t sets_missed = 0;  // completed sets without this camera
  bool stalled = false;          // sets no longer wait for it
  bool drift_fitted = false;     // window long enough to estimate drift
  int fit_points = 0;            // points in the clock-fit window
  // Sensor clock reading at host time zero (the HostClock epoch) by the fit,
  // seconds, with set times' meaning of exposure start.
  double offset_s = 0.0;
  double drift_ppm = 0.0;  // sensor seconds per host second - 1, ppm
  // |skew| over this camera's last skew_history_sets sets, seconds. Free-
  // running: the slots' skew_s. Hardware (skew_s is 0): the camera's mapped
  // exposure minus the set's mean, i.e. how well the clock fits agree.
  double mean_abs_skew_s = 0.0;
  double max_abs_skew_s = 0.0;
};

struct SyncStats {
  std::int64_t sets_completed = 0;
  std::int64_t partial_sets = 0;
  std::int64_t sets_discarded = 0;  // not collected in time (see max_uncollected_sets)
  std::int64_t invalid_camera_frames = 0;
  std::vector<CameraSyncStats> cameras;
  // One line for a live status display, e.g.
  // "sets 1200 (partial 3) | c0 drop 0 skew 0.21/0.48 ms drift +12.1 ppm | c1 ...".
  std::string Summary() const;
};

class FrameSetSynchronizer {
 public:
  static Result<FrameSetSynchronizer> Create(const SynchronizerOptions& options);
  FrameSetSynchronizer(FrameSetSynchronizer&&) noexcept;
  FrameSetSynchronizer& operator=(FrameSetSynchronizer&&) noexcept;
  ~FrameSetSynchronizer();

  // Frames in arrival order (frame.arrival non-decreasing across cameras is
  // not required, but each camera's must be in its own delivery order). The
  // move overload takes the frame's blobs and leaves `frame` holding recycled
  // (empty) storage to fill next; a rejected frame is left untouched.
  PushOutcome Push(FrameDetections&& frame);
  PushOutcome Push(const FrameDetections& frame);

  // Moves the oldest completed set into `out` (whose previous storage is
  // recycled) and returns true, or returns false when the oldest open set is
  // still waiting at host time `now`. Sets come out in time order, with
  // consecutive indices.
  bool PopReady(HostTime now, FrameSet& out);

  // Completes every open set (without waiting for deadlines); collect them
  // with PopReady. Frames pushed later start new sets.
  void Flush();

  SyncStats Stats() const;
  const SynchronizerOptions& options() const;

 private:
  struct Impl;
  explicit FrameSetSynchronizer(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace mocap::capture
