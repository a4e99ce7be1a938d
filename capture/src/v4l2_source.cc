#include "mocap/capture/v4l2_source.h"

#include <fcntl.h>
#include <linux/videodev2.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>

namespace mocap::capture {
namespace {

std::string FourccName(std::uint32_t fourcc) {
  std::string name;
  for (int i = 0; i < 4; ++i) {
    const char c = static_cast<char>((fourcc >> (8 * i)) & 0xff);
    if (c != ' ' && c != '\0') name += c;
  }
  return name;
}

std::uint32_t FourccOf(PixelFormat format) {
  switch (format) {
    case PixelFormat::kGrey8:
      return V4L2_PIX_FMT_GREY;
    case PixelFormat::kY10:
      return V4L2_PIX_FMT_Y10;
    case PixelFormat::kY16:
      return V4L2_PIX_FMT_Y16;
  }
  return 0;
}

// What a camera may send, best first for the grey IR image: the grey formats
// as they are, else raw Bayer (no colour processing, half the bandwidth of
// YUYV) or YUYV, both converted to 8-bit grey.
struct CameraFormat {
  std::uint32_t fourcc;
  PixelFormat delivered;  // what frames carry
  bool convert;           // to 8-bit grey, into a buffer of ours
  BayerPattern bayer;     // Bayer formats: colours of the top-left cell
  int bytes_per_pixel;    // as the camera sends it
};
constexpr CameraFormat kCameraFormats[] = {
    {V4L2_PIX_FMT_GREY, PixelFormat::kGrey8, false, BayerPattern::kGrbg, 1},
    {V4L2_PIX_FMT_Y16, PixelFormat::kY16, false, BayerPattern::kGrbg, 2},
    {V4L2_PIX_FMT_Y10, PixelFormat::kY10, false, BayerPattern::kGrbg, 2},
    {V4L2_PIX_FMT_SGRBG8, PixelFormat::kGrey8, true, BayerPattern::kGrbg, 1},
    {V4L2_PIX_FMT_SBGGR8, PixelFormat::kGrey8, true, BayerPattern::kBggr, 1},
    {V4L2_PIX_FMT_SGBRG8, PixelFormat::kGrey8, true, BayerPattern::kGbrg, 1},
    {V4L2_PIX_FMT_SRGGB8, PixelFormat::kGrey8, true, BayerPattern::kRggb, 1},
    {V4L2_PIX_FMT_YUYV, PixelFormat::kGrey8, true, BayerPattern::kGrbg, 2},
};

const CameraFormat* FindCameraFormat(std::uint32_t fourcc) {
  for (const CameraFormat& f : kCameraFormats) {
    if (f.fourcc == fourcc) return &f;
  }
  return nullptr;
}

constexpr v4l2_buf_type kCapture = V4L2_BUF_TYPE_VIDEO_CAPTURE;

// The format asked for if offered; else, for the camera's own format or for
// 8-bit grey from a camera without GREY, the best the camera offers (Y16 or
// Y10 as they are, else Bayer or YUYV converted to 8-bit grey). `where`
// names the camera in messages.
Result<const CameraFormat*> ChooseCameraFormat(const std::vector<std::uint32_t>& offered,
                                               PixelFormat requested, bool camera_default,
                                               const std::string& where) {
  auto offers = [&offered](std::uint32_t f) {
    return std::find(offered.begin(), offered.end(), f) != offered.end();
  };
  std::string names;
  for (std::uint32_t f : offered) names += (names.empty() ? "" : ", ") + FourccName(f);
  const CameraFormat* best = nullptr;
  for (const CameraFormat& f : kCameraFormats) {
    if (!offers(f.fourcc)) continue;
    if (best == nullptr) best = &f;
  }
  if (best == nullptr) {
    return UnsupportedError(where + ": no usable format: the device offers " +
                            (names.empty() ? std::string("no formats") : names) +
                            "; usable are GREY, Y16, Y10 (as they are), 8-bit Bayer (GRBG, "
                            "BA81, GBRG, RGGB) and YUYV (converted to grey)");
  }
  if (offers(FourccOf(requested))) return FindCameraFormat(FourccOf(requested));
  if (camera_default || requested == PixelFormat::kGrey8) return best;
  return InvalidArgumentError(where + " has no " + std::string(PixelFormatName(requested)) +
                              " format; it offers " + names);
}

// Exposure start on the sensor clock: the driver's monotonic timestamp, or
// the arrival time when it has none.
SensorTime ExposureStart(const v4l2_buffer& buf, HostTime arrival) {
  const std::uint32_t clock = buf.flags & V4L2_BUF_FLAG_TIMESTAMP_MASK;
  if (clock == V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC) {
    return SensorTime(std::chrono::seconds(buf.timestamp.tv_sec) +
                      std::chrono::microseconds(buf.timestamp.tv_usec));
  }
  return SensorTime(std::chrono::duration_cast<SensorClock::duration>(arrival.time_since_epoch()));
}

}  // namespace

V4l2Source::V4l2Source(std::string device_path, CameraId camera_id, int camera_index,
                       V4l2Options options)
    : FrameSource(std::move(camera_id)),
      device_path_(std::move(device_path)),
      camera_index_(camera_index),
      options_(options) {}

V4l2Source::~V4l2Source() {
  UnmapBuffers();
  if (fd_ >= 0) ::close(fd_);
}

Status V4l2Source::Errno(ErrorCode code, const char* ioctl_name, int error) const {
  return Status(code, std::string(ioctl_name) + " on " + device_path_ + " (camera " + id().str() +
                          "): " + std::strerror(error));
}

Status V4l2Source::Gone(int error) const {
  return UnavailableError("camera " + id().str() + " (" + device_path_ +
                          ") is gone: " + std::strerror(error));
}

int V4l2Source::Ioctl(unsigned long request, void* arg) const {
  int r;
  do {
    r = ::ioctl(fd_, request, arg);
  } while (r < 0 && errno == EINTR);
  return r < 0 ? errno : 0;
}

Status V4l2Source::DoOpen() {
  warnings_.clear();
  // Non-blocking: Next waits in poll(), never in DQBUF.
  fd_ = ::open(device_path_.c_str(), O_RDWR | O_NONBLOCK | O_CLOEXEC);
  if (fd_ < 0) {
    const int error = errno;
    return Status(
        error == ENOENT ? ErrorCode::kNotFound : ErrorCode::kUnavailable,
        "cannot open " + device_path_ + " (camera " + id().str() + "): " + std::strerror(error));
  }
  v4l2_capability cap{};
  if (const int e = Ioctl(VIDIOC_QUERYCAP, &cap); e != 0) {
    const Status status =
        e == ENOTTY
            ? UnsupportedError(device_path_ + " (camera " + id().str() + ") is not a V4L2 device")
            : Errno(ErrorCode::kIoError, "VIDIOC_QUERYCAP", e);
    DoClose();
    return status;
  }
  card_.assign(reinterpret_cast<const char*>(cap.card),
               strnlen(reinterpret_cast<const char*>(cap.card), sizeof(cap.card)));
  driver_.assign(reinterpret_cast<const char*>(cap.driver),
                 strnlen(reinterpret_cast<const char*>(cap.driver), sizeof(cap.driver)));
  const std::uint32_t caps =
      (cap.capabilities & V4L2_CAP_DEVICE_CAPS) ? cap.device_caps : cap.capabilities;
  if (!(caps & V4L2_CAP_VIDEO_CAPTURE) || !(caps & V4L2_CAP_STREAMING)) {
    DoClose();
    return UnsupportedError(device_path_ + " (camera " + id().str() + ", '" + card_ +
                            "') is not a streaming video capture device");
  }
  return Status::Ok();
}

Status V4l2Source::SetControl(std::uint32_t id_value, std::int32_t value, const char* name,
                              bool required) {
  v4l2_queryctrl query{};
  query.id = id_value;
  if (const int e = Ioctl(VIDIOC_QUERYCTRL, &query);
      e != 0 || (query.flags & V4L2_CTRL_FLAG_DISABLED)) {
    if (e != 0 && e != EINVAL) return Errno(ErrorCode::kIoError, "VIDIOC_QUERYCTRL", e);
    warnings_.push_back("camera " + id().str() + " (" + device_path_ + ") has no control " + name);
    return required ? UnsupportedError(warnings_.back()) : Status::Ok();
  }
  v4l2_control control{};
  control.id = id_value;
  control.value = std::clamp(value, query.minimum, query.maximum);
  if (const int e = Ioctl(VIDIOC_S_CTRL, &control); e != 0) {
    return Errno(ErrorCode::kIoError, "VIDIOC_S_CTRL", e).WithContext(name);
  }
  return Status::Ok();
}

Result<std::vector<std::uint32_t>> V4l2Source::OfferedFourccs() const {
  std::vector<std::uint32_t> offered;
  for (std::uint32_t index = 0;; ++index) {
    v4l2_fmtdesc desc{};
    desc.index = index;
    desc.type = kCapture;
    const int e = Ioctl(VIDIOC_ENUM_FMT, &desc);
    if (e == EINVAL) break;
    if (e != 0) return Errno(ErrorCode::kIoError, "VIDIOC_ENUM_FMT", e);
    offered.push_back(desc.pixelformat);
  }
  return offered;
}

Status V4l2Source::DoConfigure(StreamConfig& config) {
  warnings_.clear();
  for (const double g :
       {options_.bayer_gains.red, options_.bayer_gains.green, options_.bayer_gains.blue}) {
    if (!(g >= 0.0 && g <= 4.0)) {
      return InvalidArgumentError("camera " + id().str() + " (" + device_path_ +
                                  "): Bayer gains must be 0 to 4, got " + std::to_string(g));
    }
  }
  // Formats the device offers, and which of them we can take as they are.
  MOCAP_ASSIGN_OR_RETURN(const std::vector<std::uint32_t> offered, OfferedFourccs());
  v4l2_format current{};
  current.type = kCapture;
  if (const int e = Ioctl(VIDIOC_G_FMT, &current); e != 0) {
    return Errno(ErrorCode::kIoError, "VIDIOC_G_FMT", e);
  }
  const bool camera_default = config.format.width_px == 0 && config.format.height_px == 0;
  MOCAP_ASSIGN_OR_RETURN(const CameraFormat* chosen,
                         ChooseCameraFormat(offered, config.format.pixel_format, camera_default,
                                            "camera " + id().str() + " (" + device_path_ + ")"));
  const std::uint32_t fourcc = chosen->fourcc;
  v4l2_format format{};
  format.type = kCapture;
  format.fmt.pix.width =
      camera_default ? current.fmt.pix.width : static_cast<std::uint32_t>(config.format.width_px);
  format.fmt.pix.height =
      camera_default ? current.fmt.pix.height : static_cast<std::uint32_t>(config.format.height_px);
  format.fmt.pix.pixelformat = fourcc;
  format.fmt.pix.field = V4L2_FIELD_NONE;
  if (const int e = Ioctl(VIDIOC_S_FMT, &format); e != 0) {
    return Errno(e == EBUSY ? ErrorCode::kUnavailable : ErrorCode::kIoError, "VIDIOC_S_FMT", e);
  }
  if (format.fmt.pix.pixelformat != fourcc) {
    return UnsupportedError("camera " + id().str() + " (" + device_path_ + "): asked for " +
                            FourccName(fourcc) + ", the driver chose " +
                            FourccName(format.fmt.pix.pixelformat));
  }
  // The driver's size and row pitch win: it may round the size and pad rows.
  const int width = static_cast<int>(format.fmt.pix.width);
  const int height = static_cast<int>(format.fmt.pix.height);
  const bool bayer = chosen->convert && fourcc != V4L2_PIX_FMT_YUYV;
  if (width <= 0 || height <= 0 || (bayer && (width % 2 != 0 || height % 2 != 0))) {
    return UnsupportedError("camera " + id().str() + " (" + device_path_ + "): the driver chose " +
                            std::to_string(width) + "x" + std::to_string(height) + " " +
                            FourccName(fourcc) +
                            (bayer ? ", not whole 2x2 Bayer cells" : ", an empty frame"));
  }
  config.format.width_px = width;
  config.format.height_px = height;
  config.format.pixel_format = chosen->delivered;
  camera_stride_bytes_ =
      std::max(static_cast<int>(format.fmt.pix.bytesperline), width * chosen->bytes_per_pixel);
  camera_frame_bytes_ =
      static_cast<std::size_t>(camera_stride_bytes_) * static_cast<std::size_t>(height);
  // Converted frames are ours: 8-bit grey rows without padding.
  config.format.stride_bytes = chosen->convert ? width : camera_stride_bytes_;
  image_bytes_ = std::max<std::size_t>(format.fmt.pix.sizeimage, camera_frame_bytes_);
  fourcc_ = fourcc;
  convert_ = chosen->convert;
  bayer_pattern_ = chosen->bayer;

  MOCAP_RETURN_IF_ERROR(SetFrameInterval(config));
  return SetExposureAndGain(config);
}

Status V4l2Source::SetFrameInterval(StreamConfig& config) {
  // Frame interval.
  v4l2_streamparm parm{};
  parm.type = kCapture;
  const int g_parm = Ioctl(VIDIOC_G_PARM, &parm);
  if (config.frame_rate_hz > 0.0) {
    if (g_parm != 0 || !(parm.parm.capture.capability & V4L2_CAP_TIMEPERFRAME)) {
      warnings_.push_back("camera " + id().str() + " (" + device_path_ +
                          ") cannot set its frame interval");
    } else {
      parm.parm.capture.timeperframe.numerator = 1000;
      parm.parm.capture.timeperframe.denominator =
          static_cast<std::uint32_t>(std::lround(config.frame_rate_hz * 1000.0));
      if (const int e = Ioctl(VIDIOC_S_PARM, &parm); e != 0) {
        return Errno(ErrorCode::kIoError, "VIDIOC_S_PARM", e);
      }
    }
  }
  const v4l2_fract interval = parm.parm.capture.timeperframe;
  if ((g_parm == 0 || config.frame_rate_hz > 0.0) && interval.numerator > 0 &&
      interval.denominator > 0) {
    config.frame_rate_hz = static_cast<double>(interval.denominator) / interval.numerator;
  }

  return Status::Ok();
}

Status V4l2Source::SetExposureAndGain(StreamConfig& config) {
  // IR use: a fixed exposure (manual), V4L2_CID_EXPOSURE_ABSOLUTE in 100 us.
  if (config.exposure_us > 0.0) {
    MOCAP_RETURN_IF_ERROR(
        SetControl(V4L2_CID_EXPOSURE_AUTO, V4L2_EXPOSURE_MANUAL, "exposure_auto", false));
    const auto units =
        static_cast<std::int32_t>(std::max(1L, std::lround(config.exposure_us / 100.0)));
    MOCAP_RETURN_IF_ERROR(
        SetControl(V4L2_CID_EXPOSURE_ABSOLUTE, units, "exposure_absolute", false));
    v4l2_control control{};
    control.id = V4L2_CID_EXPOSURE_ABSOLUTE;
    if (Ioctl(VIDIOC_G_CTRL, &control) == 0) config.exposure_us = 100.0 * control.value;
  }
  if (options_.gain >= 0) {
    MOCAP_RETURN_IF_ERROR(SetControl(V4L2_CID_GAIN, options_.gain, "gain", false));
  }
  return Status::Ok();
}

Status V4l2Source::DoStart() {
  const bool mmap = options_.io_method == V4l2IoMethod::kMmap;
  memory_ = mmap ? V4L2_MEMORY_MMAP : V4L2_MEMORY_USERPTR;
  v4l2_requestbuffers request{};
  request.count = static_cast<std::uint32_t>(config().buffer_count);
  request.type = kCapture;
  request.memory = memory_;
  if (const int e = Ioctl(VIDIOC_REQBUFS, &request); e != 0) {
    if (e == ENODEV) return Gone(e);
    // EINVAL: the driver cannot stream with this kind of buffer.
    return Errno(e == EINVAL ? ErrorCode::kUnsupported : ErrorCode::kIoError,
                 mmap ? "VIDIOC_REQBUFS (MMAP)" : "VIDIOC_REQBUFS (USERPTR)", e);
  }
  if (request.count == 0) {
    return UnavailableError("VIDIOC_REQBUFS on " + device_path_ + " (camera " + id().str() +
                            ") granted no buffers");
  }
  buffers_.assign(request.count, Buffer{});
  auto fail = [this](Status status) {
    (void)FreeBuffers();
    return status;
  };
  for (std::uint32_t i = 0; i < request.count; ++i) {
    Buffer& b = buffers_[i];
    v4l2_buffer buf{};
    buf.type = kCapture;
    buf.memory = memory_;
    buf.index = i;
    if (mmap) {
      if (const int e = Ioctl(VIDIOC_QUERYBUF, &buf); e != 0) {
        return fail(e == ENODEV ? Gone(e) : Errno(ErrorCode::kIoError, "VIDIOC_QUERYBUF", e));
      }
      if (buf.length < camera_frame_bytes_) {
        return fail(IoError("VIDIOC_QUERYBUF on " + device_path_ + " (camera " + id().str() +
                            "): buffer " + std::to_string(i) + " holds " +
                            std::to_string(buf.length) + " bytes, a frame needs " +
                            std::to_string(camera_frame_bytes_)));
      }
      // Read only: frames are lent out as const pixels.
      void* mapped = ::mmap(nullptr, buf.length, PROT_READ, MAP_SHARED, fd_, buf.m.offset);
      if (mapped == MAP_FAILED) {
        const int error = errno;
        return fail(error == ENODEV ? Gone(error)
                                    : Errno(ErrorCode::kIoError, "mmap", error)
                                          .WithContext("buffer " + std::to_string(i)));
      }
      b.mapped = mapped;
      b.mapped_bytes = buf.length;
      buf = v4l2_buffer{};
      buf.type = kCapture;
      buf.memory = memory_;
      buf.index = i;
    } else {
      b.memory.assign(image_bytes_, 0);
      buf.m.userptr = reinterpret_cast<unsigned long>(b.memory.data());
      buf.length = static_cast<std::uint32_t>(b.memory.size());
    }
    if (convert_) b.grey.assign(config().format.size_bytes(), 0);
    if (const int e = Ioctl(VIDIOC_QBUF, &buf); e != 0) {
      return fail(e == ENODEV ? Gone(e) : Errno(ErrorCode::kIoError, "VIDIOC_QBUF", e));
    }
    b.queued = true;
  }
  int type = kCapture;
  if (const int e = Ioctl(VIDIOC_STREAMON, &type); e != 0) {
    return fail(e == ENODEV ? Gone(e) : Errno(ErrorCode::kIoError, "VIDIOC_STREAMON", e));
  }
  have_sequence_ = false;
  sequence_base_ = 0;
  return Status::Ok();
}

const std::uint8_t* V4l2Source::CameraBytes(const Buffer& b) const {
  return b.mapped != nullptr ? static_cast<const std::uint8_t*>(b.mapped) : b.memory.data();
}

// Widens the driver's 32-bit counter so gaps stay gaps across a wrap.
std::int64_t V4l2Source::WidenSequence(std::uint32_t sequence) {
  if (have_sequence_ && sequence < last_sequence_) sequence_base_ += std::int64_t{1} << 32;
  last_sequence_ = sequence;
  have_sequence_ = true;
  return sequence_base_ + sequence;
}

void V4l2Source::WarnAboutTimestamps(std::uint32_t buffer_flags) {
  const std::uint32_t clock = buffer_flags & V4L2_BUF_FLAG_TIMESTAMP_MASK;
  const std::uint32_t source = buffer_flags & V4L2_BUF_FLAG_TSTAMP_SRC_MASK;
  if (!warned_timestamps_ &&
      (clock != V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC || source != V4L2_BUF_FLAG_TSTAMP_SRC_SOE)) {
    warned_timestamps_ = true;  // once per source: no logging per frame
    warnings_.push_back(
        "camera " + id().str() + " (" + device_path_ +
        (clock != V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC
             ? "): no monotonic buffer timestamps; using arrival times"
             : "): timestamps mark the end of the frame, not the start of exposure"));
  }
}

// Into this slot's grey buffer, which is lent out with the driver's buffer
// (both come back at Release).
Status V4l2Source::ConvertToGrey(Buffer& b) const {
  const FrameFormat& format = config().format;
  const ConstPlane camera{std::span<const std::uint8_t>(CameraBytes(b), camera_frame_bytes_),
                          format.width_px, format.height_px, camera_stride_bytes_};
  const MutablePlane grey{std::span<std::uint8_t>(b.grey), format.width_px, format.height_px,
                          format.stride_bytes};
  const Status converted = fourcc_ == V4L2_PIX_FMT_YUYV
                               ? YuyvToGrey(camera, grey)
                               : BayerToGrey(camera, bayer_pattern_, grey, options_.bayer_gains);
  if (!converted.ok()) {
    return converted.WithContext("camera " + id().str() + " (" + device_path_ + "): converting " +
                                 FourccName(fourcc_) + " to grey");
  }
  return Status::Ok();
}

Result<Frame> V4l2Source::DoNext(std::chrono::nanoseconds timeout) {
  const HostTime deadline = HostClock::now() + timeout;
  for (;;) {
    v4l2_buffer buf{};
    buf.type = kCapture;
    buf.memory = memory_;
    const int e = Ioctl(VIDIOC_DQBUF, &buf);
    if (e == 0) {
      const HostTime arrival = HostClock::now();
      if (buf.index >= buffers_.size()) {
        return InternalError("VIDIOC_DQBUF on " + device_path_ + " returned buffer " +
                             std::to_string(buf.index) + " of " + std::to_string(buffers_.size()));
      }
      Buffer& b = buffers_[buf.index];
      b.queued = false;
      const FrameFormat& format = config().format;
      if ((buf.flags & V4L2_BUF_FLAG_ERROR) || buf.bytesused < camera_frame_bytes_) {
        DoRelease(static_cast<int>(buf.index));  // a corrupt or short frame: the driver drops it
        continue;
      }
      Frame frame;
      frame.camera = camera_index_;
      frame.sequence = WidenSequence(buf.sequence);
      frame.arrival = arrival;
      frame.exposure_start = ExposureStart(buf, arrival);
      WarnAboutTimestamps(buf.flags);
      frame.format = format;
      if (convert_) {
        if (const Status converted = ConvertToGrey(b); !converted.ok()) {
          DoRelease(static_cast<int>(buf.index));
          return converted;
        }
        frame.pixels = std::span<const std::uint8_t>(b.grey.data(), format.size_bytes());
      } else {
        frame.pixels = std::span<const std::uint8_t>(CameraBytes(b), format.size_bytes());
      }
      frame.buffer = static_cast<int>(buf.index);
      return frame;
    }
    if (e == ENODEV) return Gone(e);
    if (e != EAGAIN) return Errno(ErrorCode::kIoError, "VIDIOC_DQBUF", e);
    if (std::none_of(buffers_.begin(), buffers_.end(), [](const Buffer& b) { return b.queued; })) {
      return FailedPreconditionError("camera " + id().str() + ": all " +
                                     std::to_string(buffers_.size()) +
                                     " buffers are lent out (Release frames)");
    }
    const auto remaining = deadline - HostClock::now();
    if (remaining <= HostClock::duration::zero()) {
      return TimeoutError("camera " + id().str() + " (" + device_path_ +
                          "): no frame within the timeout");
    }
    auto wait = std::chrono::duration_cast<std::chrono::nanoseconds>(remaining);
    if (options_.poll_slice > std::chrono::nanoseconds::zero()) {
      wait = std::min(wait, options_.poll_slice);
    }
    pollfd pfd{fd_, POLLIN, 0};
    const int ms = static_cast<int>(
        std::max<std::int64_t>(1, std::chrono::ceil<std::chrono::milliseconds>(wait).count()));
    const int r = ::poll(&pfd, 1, ms);
    if (r < 0 && errno != EINTR) return Errno(ErrorCode::kIoError, "poll", errno);
    if (r > 0 && (pfd.revents & (POLLERR | POLLHUP | POLLNVAL))) {
      // POLLERR also means "nothing queued"; that case was handled above, so
      // ask DQBUF why (ENODEV after an unplug).
      v4l2_buffer probe{};
      probe.type = kCapture;
      probe.memory = memory_;
      const int pe = Ioctl(VIDIOC_DQBUF, &probe);
      if (pe == 0) {
        buffers_[probe.index].queued = false;
        DoRelease(static_cast<int>(probe.index));  // rare race: hand it back, loop
        continue;
      }
      if (pe != EAGAIN) return Gone(pe);
      return UnavailableError("camera " + id().str() + " (" + device_path_ +
                              "): poll reported an error");
    }
  }
}

void V4l2Source::DoRelease(int buffer) {
  if (buffer < 0 || buffer >= static_cast<int>(buffers_.size())) return;
  Buffer& b = buffers_[static_cast<std::size_t>(buffer)];
  if (b.queued) return;
  v4l2_buffer buf{};
  buf.type = kCapture;
  buf.memory = memory_;
  buf.index = static_cast<std::uint32_t>(buffer);
  if (memory_ == V4L2_MEMORY_USERPTR) {
    buf.m.userptr = reinterpret_cast<unsigned long>(b.memory.data());
    buf.length = static_cast<std::uint32_t>(b.memory.size());
  }
  // A failure (camera gone) shows up at the next Next as kUnavailable.
  if (Ioctl(VIDIOC_QBUF, &buf) == 0) b.queued = true;
}

void V4l2Source::UnmapBuffers() {
  for (Buffer& b : buffers_) {
    if (b.mapped != nullptr) ::munmap(b.mapped, b.mapped_bytes);
    b.mapped = nullptr;
    b.mapped_bytes = 0;
  }
}

Status V4l2Source::FreeBuffers() {
  // Unmap first: vb2 refuses to free buffers that are still mapped (EBUSY).
  UnmapBuffers();
  v4l2_requestbuffers request{};
  request.count = 0;
  request.type = kCapture;
  request.memory = memory_;
  const int e = Ioctl(VIDIOC_REQBUFS, &request);
  buffers_.clear();  // the driver holds no pointers after REQBUFS(0) or unplug
  if (e == 0 || e == ENODEV) return Status::Ok();
  return Errno(ErrorCode::kIoError, "VIDIOC_REQBUFS(0)", e);
}

Status V4l2Source::DoStop() {
  int type = kCapture;
  const int e = Ioctl(VIDIOC_STREAMOFF, &type);
  const Status freed = FreeBuffers();
  if (e == ENODEV) return Gone(e);
  if (e != 0) return Errno(ErrorCode::kIoError, "VIDIOC_STREAMOFF", e);
  return freed;
}

void V4l2Source::DoClose() {
  UnmapBuffers();
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  buffers_.clear();
}

}  // namespace mocap::capture
