// The live capture pipeline: one capture thread per camera, marker
// detection on a small worker pool, and one thread assembling frame sets,
// joined by bounded lock-free queues. When a stage falls behind, frames are
// dropped and counted rather than queued without bound; a camera that fails
// or ends is left out of later sets while the others go on.
#pragma once

#include <chrono>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "mocap/capture/detection.h"
#include "mocap/capture/frame_source.h"
#include "mocap/capture/marker_detector.h"
#include "mocap/capture/synchronizer.h"
#include "mocap/core/status.h"

namespace mocap::capture {

struct PipelineOptions {
  SynchronizerOptions sync;      // num_cameras is filled in from the cameras
  DetectorOptions detector;      // the same for every camera
  std::vector<StaticMask> static_masks;  // per camera, or empty for none
  int detection_threads = 0;     // 0: one per two cameras, at least one
  int frame_queue_capacity = 8;  // frames per camera waiting for detection
  int buffers_per_camera = 12;   // frame buffers each camera lends out
  std::chrono::milliseconds frame_timeout{50};  // one Next() wait of a capture thread
  double exposure_us = 0.0;      // every camera's exposure (0: the camera's own)
  // Per camera, the size and pixel format asked for (stride left to the
  // camera), or empty: each camera's own. A camera that delivers another
  // size fails at start (the pixel format may differ: cameras pick their
  // best grey).
  std::vector<FrameFormat> camera_formats;
  // A camera that cannot be opened, configured or started is reported in its
  // stats (failed_at_start, error) and the session goes on with the others;
  // Start fails when none works. Without this, Create or Start fail naming
  // the first camera that failed.
  bool continue_without_failed_cameras = false;
  // The sources run as fast as they can on a timeline of their own
  // (simulation or replay without pacing): sets wait for late cameras by
  // the slowest camera's latest arrival time, not the wall clock, and a
  // full queue makes the camera wait instead of dropping (nothing is lost
  // by waiting for a source that is not live).
  bool simulated_time = false;
  // Called on a detection thread with each detected frame before its buffer
  // goes back to the camera (e.g. FrameRecorder::Offer); must not block.
  std::function<void(const Frame&, const FrameDetections&)> frame_tap;
};
Status ValidatePipelineOptions(const PipelineOptions& options);

struct CameraPipelineStats {
  std::int64_t frames = 0;        // delivered by the camera
  std::int64_t queue_drops = 0;   // dropped: detection was behind
  std::int64_t detect_errors = 0;
  double blobs_per_frame = 0.0;   // mean over the last second or so
  bool ended = false;             // end of stream, or failed (see error)
  bool failed_at_start = false;   // left out of the session (continue_without_failed_cameras)
  std::string error;              // the last error, "" if none
};

struct PipelineStats {
  std::vector<CameraPipelineStats> cameras;
  SyncStats sync;
  std::int64_t sets = 0;                 // handed to the sink
  std::int64_t sink_errors = 0;
  std::string sink_error;                // the last one
  // From the last frame of a set arriving to the set being ready (detections
  // of all its frames done), over the recent sets, microseconds.
  double latency_median_us = 0.0;
  double latency_p99_us = 0.0;
};

// Called on the pipeline's set thread for every completed frame set, in
// order. An error is counted and reported in the stats; the session goes on.
using FrameSetSink = std::function<Status(const FrameSet&)>;

class CapturePipeline {
 public:
  // Takes the cameras (closed); opens and configures them at their own
  // formats with the given rate. Fails, naming the camera, if one cannot.
  static Result<std::unique_ptr<CapturePipeline>> Create(
      std::vector<std::unique_ptr<FrameSource>> cameras, const PipelineOptions& options,
      FrameSetSink sink);
  ~CapturePipeline();  // stops if running
  CapturePipeline(const CapturePipeline&) = delete;
  CapturePipeline& operator=(const CapturePipeline&) = delete;

  Status Start();
  // Stops the cameras, finishes the frames in flight, completes the open sets
  // and hands them to the sink; returns when every thread has finished.
  void Stop();
  // True once every camera has ended (finite sources) and all sets are out.
  bool finished() const;
  PipelineStats Stats() const;

 private:
  struct Impl;
  explicit CapturePipeline(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace mocap::capture
