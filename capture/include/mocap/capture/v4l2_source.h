// A Linux V4L2 capture device (UVC camera, /dev/videoN) as a frame source:
// capability and format negotiation, frame interval, IR controls (manual
// exposure, gain), streaming (MMAP, or USERPTR as an option) with a
// non-blocking poll + DQBUF/QBUF loop. Cameras are taken in their best format
// for the grey IR image: GREY, Y16, Y10 as they are, else 8-bit Bayer (GRBG,
// BGGR, GBRG, RGGB) or YUYV converted to 8-bit grey (pixel_conversion.h) into
// a buffer of the lent frame, so nothing is allocated per frame.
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
#include "mocap/capture/internal/pixel_conversion.h"

namespace mocap::capture {

enum class V4l2IoMethod {
  kUserPtr,  // buffers allocated here, handed to the driver
  kMmap,     // driver buffers mapped into this process (what UVC cameras do best)
};

struct V4l2Options {
  V4l2IoMethod io_method = V4l2IoMethod::kMmap;
  // Longest single poll() inside Next; 0 polls for the whole timeout. A short
  // slice makes Next retry DQBUF even when poll() cannot report readiness
  // (emulated devices under umockdev: see tests/testing/emulated_v4l2.h).
  std::chrono::nanoseconds poll_slice{0};
  int gain = -1;  // V4L2_CID_GAIN value (device units); -1 leaves the camera's
  // Bayer cameras: per-channel gains (0 to 4) before the grey conversion, to
  // even out the sites' near-IR response (BayerToGrey); 1 leaves them.
  BayerGains bayer_gains;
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
  std::vector<std::string> warnings() const override { return warnings_; }
  std::string kind() const override { return "v4l2"; }
  std::string device() const override { return device_path_; }
  // The format the camera sends (V4L2 fourcc, valid from configured on);
  // config().format is what frames carry (8-bit grey for Bayer and YUYV).
  std::uint32_t camera_fourcc() const { return fourcc_; }

 private:
  struct Buffer {
    std::vector<std::uint8_t> memory;  // USERPTR: ours, lent to the driver
    void* mapped = nullptr;            // MMAP: the driver's buffer, mapped here
    std::size_t mapped_bytes = 0;
    std::vector<std::uint8_t> grey;  // converted formats: the frame lent out
    bool queued = false;             // owned by the driver (not lent out)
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
  Status Gone(int error) const;                       // kUnavailable: the camera went away
  int Ioctl(unsigned long request, void* arg) const;  // retries EINTR; returns errno or 0
  Status SetControl(std::uint32_t id, std::int32_t value, const char* name, bool required);
  Result<std::vector<std::uint32_t>> OfferedFourccs() const;  // VIDIOC_ENUM_FMT
  Status SetFrameInterval(StreamConfig& config);       // config.frame_rate_hz, as the driver set it
  Status SetExposureAndGain(StreamConfig& config);     // config.exposure_us, as the driver set it
  std::int64_t WidenSequence(std::uint32_t sequence);  // the driver's counter, 64-bit
  void WarnAboutTimestamps(std::uint32_t buffer_flags);  // once: not start-of-exposure times
  Status ConvertToGrey(Buffer& b) const;                 // Bayer or YUYV into b.grey
  Status FreeBuffers();
  void UnmapBuffers();
  // The camera's frame in `b` (as it arrived, size camera_frame_bytes_).
  const std::uint8_t* CameraBytes(const Buffer& b) const;

  std::string device_path_;
  int camera_index_;
  V4l2Options options_;
  int fd_ = -1;
  std::string card_;
  std::string driver_;
  std::uint32_t fourcc_ = 0;  // what the camera sends
  std::uint32_t memory_ = 0;  // V4L2_MEMORY_* of the buffers in force
  bool convert_ = false;      // Bayer or YUYV: converted into Buffer::grey
  BayerPattern bayer_pattern_ = BayerPattern::kGrbg;
  int camera_stride_bytes_ = 0;         // bytesperline from S_FMT
  std::size_t camera_frame_bytes_ = 0;  // camera_stride_bytes_ * height
  std::size_t image_bytes_ = 0;         // sizeimage from S_FMT (at least a frame)
  std::vector<Buffer> buffers_;
  std::vector<std::string> warnings_;
  bool warned_timestamps_ = false;
  std::uint32_t last_sequence_ = 0;  // the driver's 32-bit counter, widened
  std::int64_t sequence_base_ = 0;
  bool have_sequence_ = false;
};

}  // namespace mocap::capture
