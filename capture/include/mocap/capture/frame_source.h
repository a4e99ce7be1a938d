// A camera as the capture pipeline sees it, in the manner of libcamera's
// Camera: a small explicit state machine
//
//   closed --Open--> open --Configure--> configured --Start--> streaming
//      ^               |                     |                    |
//      +----Close------+------Close----------+       Stop --------+--> configured
//
// where a call in the wrong state fails with kFailedPrecondition naming the
// state, and frames are lent out of a fixed pool of buffers (no copies, no
// allocation per frame) until handed back with Release.
#pragma once

#include <chrono>
#include <mutex>
#include <string>
#include <string_view>
#include <vector>

#include "mocap/capture/frame.h"
#include "mocap/core/ids.h"
#include "mocap/core/status.h"

namespace mocap::capture {

enum class SourceState { kClosed, kOpen, kConfigured, kStreaming };
std::string_view SourceStateName(SourceState state);  // "closed", "open", ...

struct StreamConfig {
  FrameFormat format;          // size and pixel format wanted (0x0: the camera's own); the
                               // source fills in the stride
  double frame_rate_hz = 0.0;  // 0 = the camera's default
  double exposure_us = 0.0;    // 0 = the camera's default
  int buffer_count = 4;        // frames that can be lent out at once
};

class FrameSource {
 public:
  virtual ~FrameSource() = default;
  FrameSource(const FrameSource&) = delete;
  FrameSource& operator=(const FrameSource&) = delete;

  const CameraId& id() const { return id_; }
  SourceState state() const { return state_; }
  // The configuration in force (valid from configured on).
  const StreamConfig& config() const { return config_; }
  // What the camera is, for reports: its kind ("v4l2", "ps3eye", "replay",
  // "sim"; "" for none) and device (/dev/video0, USB 001:005; "" for none).
  virtual std::string kind() const { return ""; }
  virtual std::string device() const { return ""; }
  // What the driver adjusted or could not set (a missing control, a rate
  // rounded to the camera's table, a clamped exposure): warnings, not
  // errors. Read it when the camera is not streaming.
  virtual std::vector<std::string> warnings() const { return {}; }

  Status Open();
  // Checks and adjusts `config` to what the camera can do (the source sets
  // stride and may round the rate); the result is config().
  Status Configure(const StreamConfig& config);
  Status Start();
  // The next frame, waiting at most `timeout`. kTimeout when none came,
  // kUnavailable when the camera is gone, kNotFound (end of stream) when a
  // finite source (replay, simulation) has delivered everything. The frame
  // must be handed back with Release before its buffer is reused.
  Result<Frame> Next(std::chrono::nanoseconds timeout);
  void Release(const Frame& frame);
  Status Stop();
  Status Close();

 protected:
  explicit FrameSource(CameraId id) : id_(std::move(id)) {}
  // Hooks for implementations; the base class has already checked the state.
  virtual Status DoOpen() = 0;
  virtual Status DoConfigure(StreamConfig& config) = 0;
  virtual Status DoStart() = 0;
  virtual Result<Frame> DoNext(std::chrono::nanoseconds timeout) = 0;
  virtual void DoRelease(int buffer) = 0;
  virtual Status DoStop() = 0;
  virtual void DoClose() = 0;

 private:
  Status Require(SourceState wanted, std::string_view call) const;

  CameraId id_;
  SourceState state_ = SourceState::kClosed;
  StreamConfig config_;
};

// The instant sources that replay or simulate host times count them from:
// the first Start of any of them, so all cameras of a session share one
// timeline. Thread-safe.
class SharedEpoch {
 public:
  HostTime Get() {
    std::call_once(once_, [this] { epoch_ = HostClock::now(); });
    return epoch_;
  }

 private:
  std::once_flag once_;
  HostTime epoch_;
};

}  // namespace mocap::capture
