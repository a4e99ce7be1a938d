#include "mocap/capture/frame_source.h"

#include <string>

namespace mocap::capture {

std::string_view SourceStateName(SourceState state) {
  switch (state) {
    case SourceState::kClosed: return "closed";
    case SourceState::kOpen: return "open";
    case SourceState::kConfigured: return "configured";
    case SourceState::kStreaming: return "streaming";
  }
  return "?";
}

Status FrameSource::Require(SourceState wanted, std::string_view call) const {
  if (state_ == wanted) return Status::Ok();
  return FailedPreconditionError("camera " + id_.str() + ": " + std::string(call) +
                                 " needs state " + std::string(SourceStateName(wanted)) +
                                 " but the camera is " + std::string(SourceStateName(state_)));
}

Status FrameSource::Open() {
  MOCAP_RETURN_IF_ERROR(Require(SourceState::kClosed, "Open"));
  MOCAP_RETURN_IF_ERROR(DoOpen());
  state_ = SourceState::kOpen;
  return Status::Ok();
}

Status FrameSource::Configure(const StreamConfig& config) {
  if (state_ != SourceState::kOpen && state_ != SourceState::kConfigured) {
    return Require(SourceState::kOpen, "Configure");
  }
  if (config.buffer_count < 1 || config.buffer_count > 64) {
    return InvalidArgumentError("camera " + id_.str() + ": buffer_count must be 1-64, got " +
                                std::to_string(config.buffer_count));
  }
  const FrameFormat& wanted = config.format;
  const bool camera_default = wanted.width_px == 0 && wanted.height_px == 0;
  if (!camera_default && (wanted.width_px <= 0 || wanted.height_px <= 0 ||
                          wanted.width_px > 65536 || wanted.height_px > 65536)) {
    return InvalidArgumentError("camera " + id_.str() + ": frame size " +
                                std::to_string(wanted.width_px) + "x" +
                                std::to_string(wanted.height_px) +
                                " is not valid (0x0 asks for the camera's own)");
  }
  if (!(config.frame_rate_hz >= 0.0 && config.frame_rate_hz <= 10000.0) ||
      !(config.exposure_us >= 0.0 && config.exposure_us <= 1e7)) {
    return InvalidArgumentError("camera " + id_.str() +
                                ": frame rate must be 0-10000 Hz and exposure 0-1e7 us");
  }
  StreamConfig adjusted = config;
  MOCAP_RETURN_IF_ERROR(DoConfigure(adjusted));
  MOCAP_RETURN_IF_ERROR(ValidateFrameFormat(adjusted.format).WithContext("camera " + id_.str()));
  config_ = adjusted;
  state_ = SourceState::kConfigured;
  return Status::Ok();
}

Status FrameSource::Start() {
  MOCAP_RETURN_IF_ERROR(Require(SourceState::kConfigured, "Start"));
  MOCAP_RETURN_IF_ERROR(DoStart());
  state_ = SourceState::kStreaming;
  return Status::Ok();
}

Result<Frame> FrameSource::Next(std::chrono::nanoseconds timeout) {
  MOCAP_RETURN_IF_ERROR(Require(SourceState::kStreaming, "Next"));
  return DoNext(timeout);
}

void FrameSource::Release(const Frame& frame) {
  // Releasing after Stop is harmless: Stop reclaimed every buffer.
  if (state_ == SourceState::kStreaming && frame.buffer >= 0) DoRelease(frame.buffer);
}

Status FrameSource::Stop() {
  MOCAP_RETURN_IF_ERROR(Require(SourceState::kStreaming, "Stop"));
  const Status stopped = DoStop();
  state_ = SourceState::kConfigured;  // stopped even if the device complained
  return stopped;
}

Status FrameSource::Close() {
  if (state_ == SourceState::kClosed) return Require(SourceState::kOpen, "Close");
  if (state_ == SourceState::kStreaming) {
    const Status stopped = DoStop();
    if (!stopped.ok()) {
      DoClose();
      state_ = SourceState::kClosed;
      return stopped;
    }
  }
  DoClose();
  state_ = SourceState::kClosed;
  return Status::Ok();
}

}  // namespace mocap::capture
