// A camera frame as a driver delivers it: the pixels (lent, not copied) plus
// the camera's own bookkeeping: its frame counter and when the exposure
// started on its clock, and when the host received it.
#pragma once

#include <cstdint>
#include <span>
#include <string_view>

#include "mocap/core/status.h"
#include "mocap/core/time.h"

namespace mocap::capture {

// As V4L2 names them: GREY (8 bit), Y10 and Y16 (little-endian 16-bit
// containers holding 10 or 16 significant bits).
enum class PixelFormat { kGrey8, kY10, kY16 };
int BitsPerPixel(PixelFormat format);   // significant bits: 8, 10, 16
int BytesPerPixel(PixelFormat format);  // 1 or 2
int MaxPixelValue(PixelFormat format);  // 255, 1023, 65535
std::string_view PixelFormatName(PixelFormat format);  // "GREY", "Y10", "Y16"
Result<PixelFormat> ParsePixelFormat(std::string_view name);

struct FrameFormat {
  int width_px = 0;
  int height_px = 0;
  PixelFormat pixel_format = PixelFormat::kGrey8;
  int stride_bytes = 0;  // bytes from one row to the next (>= width * bytes per pixel)
  std::size_t size_bytes() const {
    return static_cast<std::size_t>(stride_bytes) * static_cast<std::size_t>(height_px);
  }
  bool operator==(const FrameFormat&) const = default;
};
// Sizes positive, stride large enough.
Status ValidateFrameFormat(const FrameFormat& format);

// One frame, lent by its source until handed back (FrameSource::Release).
// Row-major; pixel (0,0) is the centre of the top-left pixel.
struct Frame {
  int camera = 0;              // index of the camera in the session
  std::int64_t sequence = 0;   // the camera's frame counter; gaps = dropped frames
  SensorTime exposure_start;   // on the camera's own clock
  HostTime arrival;            // host monotonic clock, when the host got it
  FrameFormat format;
  std::span<const std::uint8_t> pixels;  // format.size_bytes() bytes
  int buffer = -1;             // the source's buffer slot (for Release)
};

}  // namespace mocap::capture
