#include "mocap/capture/frame.h"

#include "mocap/capture/detection.h"

#include <string>

namespace mocap::capture {

int BitsPerPixel(PixelFormat format) {
  switch (format) {
    case PixelFormat::kGrey8: return 8;
    case PixelFormat::kY10: return 10;
    case PixelFormat::kY16: return 16;
  }
  return 8;
}

int BytesPerPixel(PixelFormat format) { return format == PixelFormat::kGrey8 ? 1 : 2; }

int MaxPixelValue(PixelFormat format) { return (1 << BitsPerPixel(format)) - 1; }

std::string_view PixelFormatName(PixelFormat format) {
  switch (format) {
    case PixelFormat::kGrey8: return "GREY";
    case PixelFormat::kY10: return "Y10";
    case PixelFormat::kY16: return "Y16";
  }
  return "?";
}

Result<PixelFormat> ParsePixelFormat(std::string_view name) {
  for (PixelFormat format : {PixelFormat::kGrey8, PixelFormat::kY10, PixelFormat::kY16}) {
    if (name == PixelFormatName(format)) return format;
  }
  return InvalidArgumentError("unknown pixel format '" + std::string(name) +
                              "' (expected GREY, Y10 or Y16)");
}

Status ValidateFrameFormat(const FrameFormat& format) {
  if (format.width_px <= 0 || format.height_px <= 0 || format.width_px > 65536 ||
      format.height_px > 65536) {
    return InvalidArgumentError("frame size " + std::to_string(format.width_px) + "x" +
                                std::to_string(format.height_px) + " is not positive and sane");
  }
  if (format.stride_bytes < format.width_px * BytesPerPixel(format.pixel_format)) {
    return InvalidArgumentError("frame stride " + std::to_string(format.stride_bytes) +
                                " bytes is shorter than a row of " +
                                std::to_string(format.width_px) + " " +
                                std::string(PixelFormatName(format.pixel_format)) + " pixels");
  }
  return Status::Ok();
}

std::string_view SyncModeName(SyncMode mode) {
  return mode == SyncMode::kFreeRunning ? "free" : "hardware";
}

}  // namespace mocap::capture
