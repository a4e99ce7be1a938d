// A Linux V4L2 capture device (UVC camera, /dev/videoN) as a frame source:
// capability and format negotiation, frame interval, IR controls (manual
// exposure, gain), streaming with a non-blocking poll + DQBUF/QBUF loop.
// Buffer timestamps (start of exposure on CLOCK_MONOTONIC for uvcvideo) become
// Frame::exposure_start and the driver's sequence Frame::sequence, so gaps
// count dropped frames. An unplugged camera reports kUnavailable naming the
// camera and the device; other cameras are not affected.
#pragma once

#include <chrono>
#include <cstdint>
#include <string>
#include <vector>

#include "mocap/capture/frame_source.h"

namespace mocap::capture {

enum class V4l2IoMethod {
  kUserPtr,  // buffers allocated here, handed to the driver (works under umockdev)
  kMmap,     // driver buffers mapped into this process (not implemented yet)
};

struct V4l2Options {
  V4l2IoMethod io_method = V4l2IoMethod::kUserPtr;
  // Longest single poll() inside Next; 0 polls for the whole timeout. A short
  // slice makes Next retry DQBUF even when poll() cannot report readiness
  // (emulated devices under umockdev: see tests/testing/emulated_v4l2.h).
  std::chrono::nanoseconds poll_slice{0};
  int gain = -1;  // V4L2_CID_GAIN value (device units); -1 leaves the camera's
};

class V4l2Source : public FrameSource {
 public:
  // The device at `device_path` (e.g. /dev/video0) as camera `camera_id`,
  // index `camera_index` in the session.
  V4l2Source(std::string device_path, CameraId camera_id, int camera_index,
             V4l2Options options = {});
  ~V4l2Source() override;

  const std::string& device_path() const { return device_path_; }
  // What the device reported (valid from open on).
  const std::string& card() const { return card_; }
  const std::string& driver() const { return driver_; }
  // Controls that Configure wanted but the device lacks (warnings, not errors).
  const std::vector<std::string>& warnings() const { return warnings_; }

 private:
  struct Buffer {
    std::vector<std::uint8_t> memory;  // USERPTR: ours, lent to the driver
    bool queued = false;               // owned by the driver (not lent out)
  };

  Status DoOpen() override;
  Status DoConfigure(StreamConfig& config) override;
  Status DoStart() override;
  Result<Frame> DoNext(std::chrono::nanoseconds timeout) override;
  void DoRelease(int buffer) override;
  Status DoStop() override;
  void DoClose() override;

  // "VIDIOC_X on /dev/video0 (camera c): strerror" with `code`.
  Status Errno(ErrorCode code, const char* ioctl_name, int error) const;
  Status Gone(int error) const;  // kUnavailable: the camera went away
  int Ioctl(unsigned long request, void* arg) const;  // retries EINTR; returns errno or 0
  Status SetControl(std::uint32_t id, std::int32_t value, const char* name, bool required);
  Status FreeBuffers();

  std::string device_path_;
  int camera_index_;
  V4l2Options options_;
  int fd_ = -1;
  std::string card_;
  std::string driver_;
  std::uint32_t fourcc_ = 0;
  std::size_t image_bytes_ = 0;  // sizeimage from S_FMT
  std::vector<Buffer> buffers_;
  std::vector<std::string> warnings_;
  bool warned_timestamps_ = false;
  std::uint32_t last_sequence_ = 0;  // the driver's 32-bit counter, widened
  std::int64_t sequence_base_ = 0;
  bool have_sequence_ = false;
};

}  // namespace mocap::capture
