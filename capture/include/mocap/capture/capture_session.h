// One capture session: the cameras, the pipeline that detects and
// synchronises their frames, the recording of the frame sets (and, if asked,
// the raw frames) into a take folder, and the per-camera report
// cameras.json. A small state machine, as libcamera's Camera:
//
//   created --Configure--> configured --Start--> running --Stop--> stopped
//
// A call in the wrong state fails with kFailedPrecondition naming the state.
// `mocap capture`, `mocap demo` and the live console drive this one object;
// real-time consumers (reconstruction, streams) attach with AddConsumer.
#pragma once

#include <chrono>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "mocap/capture/detection.h"
#include "mocap/capture/frame_recorder.h"
#include "mocap/capture/frame_source.h"
#include "mocap/capture/marker_detector.h"
#include "mocap/capture/pipeline.h"
#include "mocap/capture/recording.h"
#include "mocap/core/status.h"

namespace mocap::capture {

enum class SessionState { kCreated, kConfigured, kRunning, kStopped };
std::string_view SessionStateName(SessionState state);  // "created", ...

struct CaptureSessionConfig {
  std::filesystem::path take_dir;  // created by Configure; must not exist or be empty
  // The cameras in session order (ids and frame formats), nominal rate,
  // sync mode and rig snapshot; `start` is set by Configure.
  SessionInfo session;
  double set_timeout_s = 0.005;  // how long a frame set waits for a late camera, s
  // The sources are not live (simulation or replay as fast as possible):
  // sets wait for them, and the raw-frame encoder is waited for too, so
  // nothing is dropped.
  bool simulated_time = false;
  bool record_frames = false;  // also the raw frames, as PNG (frames/<camera>/)
  // Real cameras: each is asked for its session format, and one that fails
  // to open or start is recorded and the take goes on with the others.
  bool real_cameras = false;
  double exposure_us = 0.0;  // real cameras: manual exposure (0: their own)
  DetectorOptions detector;
  std::vector<StaticMask> static_masks;  // per camera, or empty: none (the live console's "mask")
  // Called on a detection thread with each frame and its detections before
  // the frame's buffer goes back to the camera (thumbnails, mask learning);
  // must not block.
  std::function<void(const Frame&, const FrameDetections&)> frame_observer;
};

struct CaptureSessionStats {
  PipelineStats pipeline;
  std::int64_t sets_recorded = 0;   // in detections.bin
  std::int64_t bytes_recorded = 0;  // of detections.bin
  // Raw frames (record_frames): written, left out while the encoder was
  // behind, and lost to a failed write; the encoder's error when it failed.
  std::int64_t frames_written = 0;
  std::int64_t frames_skipped = 0;
  std::int64_t frames_failed = 0;
  std::string frames_error;
};

// Called on the pipeline's set thread with every frame set, after it is
// recorded; must not block (copy what it needs and return).
using FrameSetConsumer = std::function<void(const FrameSet&)>;

class CaptureSession {
 public:
  // The cameras (closed) in session order: config.session.cameras[i] is
  // cameras[i].
  explicit CaptureSession(std::vector<std::unique_ptr<FrameSource>> cameras);
  // Stops a running session and closes a configured one (errors are lost:
  // call Stop).
  ~CaptureSession();
  CaptureSession(const CaptureSession&) = delete;
  CaptureSession& operator=(const CaptureSession&) = delete;

  SessionState state() const { return state_; }

  // Creates the take folder and its recording, opens and configures the
  // cameras. On failure the take folder keeps what was made, with
  // cameras.json saying which camera failed, and the session stays created.
  Status Configure(CaptureSessionConfig config);
  // Before Start.
  Status AddConsumer(FrameSetConsumer consumer);
  Status Start();
  // True once every camera has ended and all sets are out (finite sources);
  // waits at most `timeout` for it.
  bool Wait(std::chrono::nanoseconds timeout) const;
  // Stops the cameras, finishes the frames in flight, closes the recording
  // (and the raw frames) and writes cameras.json. The error is the
  // recording's: a take that could not be closed.
  Status Stop();

  CaptureSessionStats Statistics() const;
  // Per camera, what its driver adjusted or could not set (from Configure).
  const std::vector<std::vector<std::string>>& camera_warnings() const { return camera_warnings_; }
  // Sentences about the take's files (e.g. names that had to be repaired).
  const std::vector<std::string>& notes() const { return notes_; }
  const CaptureSessionConfig& config() const { return config_; }

 private:
  Status Require(SessionState wanted, std::string_view call) const;
  Status CreatePipeline();
  // cameras.json from `stats` (null: before any camera ran).
  void WriteCameraReport(const PipelineStats* stats);

  SessionState state_ = SessionState::kCreated;
  std::vector<std::unique_ptr<FrameSource>> cameras_;  // until the pipeline takes them
  std::vector<FrameSource*> sources_;                  // alive as long as the pipeline
  std::vector<std::string> kinds_, devices_;
  CaptureSessionConfig config_;
  std::vector<FrameSetConsumer> consumers_;
  std::unique_ptr<RecordingWriter> recording_;
  std::unique_ptr<FrameRecorder> frames_;
  std::unique_ptr<CapturePipeline> pipeline_;
  std::vector<std::vector<std::string>> camera_warnings_;
  std::vector<std::string> notes_;
  std::string frames_error_;
};

}  // namespace mocap::capture
