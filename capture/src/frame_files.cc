#include "mocap/capture/frame_files.h"

#include <limits>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "mocap/core/csv.h"
#include "mocap/core/text.h"

namespace mocap::capture {

std::string FrameFolderName(const CameraId& id) {
  std::string out = id.str();
  for (char& c : out) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                    c == '-' || c == '_' || c == '.';
    if (!ok) c = '_';
  }
  return out.empty() || out == "." || out == ".." ? "camera" : out;
}

Result<std::vector<unsigned char>> EncodeFramePng(std::span<const std::uint8_t> pixels,
                                                  const FrameFormat& format, int compression) {
  MOCAP_RETURN_IF_ERROR(ValidateFrameFormat(format));
  if (pixels.size() < format.size_bytes()) {
    return InvalidArgumentError("PNG encoding: " + std::to_string(pixels.size()) +
                                " bytes for a frame of " + std::to_string(format.size_bytes()));
  }
  if (compression < 0 || compression > 9)
    return InvalidArgumentError("PNG compression must be 0-9");
  std::vector<unsigned char> png;
  try {
    cv::Mat mat;
    if (format.pixel_format == PixelFormat::kGrey8) {
      mat = cv::Mat(format.height_px, format.width_px, CV_8UC1,
                    const_cast<std::uint8_t*>(pixels.data()),
                    static_cast<std::size_t>(format.stride_bytes));
    } else {
      mat.create(format.height_px, format.width_px, CV_16UC1);
      for (int y = 0; y < format.height_px; ++y) {
        const std::uint8_t* in = pixels.data() + static_cast<std::size_t>(y) * format.stride_bytes;
        auto* out = mat.ptr<std::uint16_t>(y);
        for (int x = 0; x < format.width_px; ++x) {
          out[x] = static_cast<std::uint16_t>(in[2 * x] | (in[2 * x + 1] << 8));
        }
      }
    }
    // Run-length zlib strategy: an IR frame is black with noise; RLE keeps
    // noise-free frames tiny (about 4 KB at 1280x1024) and noisy ones within
    // 2% of the best strategy, at level 1's speed (measured on rendered frames).
    if (!cv::imencode(".png", mat, png,
                      {cv::IMWRITE_PNG_COMPRESSION, compression, cv::IMWRITE_PNG_STRATEGY,
                       cv::IMWRITE_PNG_STRATEGY_RLE})) {
      return InternalError("PNG encoding failed");
    }
  } catch (const cv::Exception& e) {
    return InternalError(std::string("PNG encoding failed: ") + e.what());
  }
  return png;
}

Result<std::vector<FrameIndexEntry>> ReadFrameIndex(const std::filesystem::path& take_dir) {
  const std::filesystem::path index = take_dir / "frames.csv";
  if (!std::filesystem::exists(index)) {
    return NotFoundError("cannot open " + index.string() + " (a take with frames has one)");
  }
  MOCAP_ASSIGN_OR_RETURN(CsvReader csv, CsvReader::Open(index));
  int columns[7];
  const char* names[7] = {
      "camera",  "sequence", "exposure_start_host_s", "sensor_timestamp_s", "arrival_host_s",
      "markers", "image"};
  for (int i = 0; i < 7; ++i) {
    MOCAP_ASSIGN_OR_RETURN(columns[i], csv.Column(names[i]));
  }
  std::vector<FrameIndexEntry> entries;
  while (csv.Next()) {
    if (csv.row().size() != csv.header().size()) {
      return csv.Error("expected " + std::to_string(csv.header().size()) + " fields, got " +
                       std::to_string(csv.row().size()));
    }
    FrameIndexEntry entry;
    entry.line = csv.line_number();
    entry.camera = CameraId(std::string(csv.row()[static_cast<std::size_t>(columns[0])]));
    MOCAP_ASSIGN_OR_RETURN(const long long sequence, csv.Int(columns[1]));
    if (sequence < 0) return csv.Error("column 'sequence': a frame counter is not negative");
    entry.sequence = sequence;
    if (csv.row()[static_cast<std::size_t>(columns[2])].empty()) {
      entry.exposure_start_host_s = std::numeric_limits<double>::quiet_NaN();
    } else {
      MOCAP_ASSIGN_OR_RETURN(entry.exposure_start_host_s, csv.Double(columns[2]));
    }
    MOCAP_ASSIGN_OR_RETURN(entry.sensor_timestamp_s, csv.Double(columns[3]));
    MOCAP_ASSIGN_OR_RETURN(entry.arrival_host_s, csv.Double(columns[4]));
    MOCAP_ASSIGN_OR_RETURN(entry.markers, csv.Int(columns[5]));
    entry.image = std::string(csv.row()[static_cast<std::size_t>(columns[6])]);
    if (entry.image.find("..") != std::string::npos ||
        (!entry.image.empty() && entry.image.front() == '/')) {
      return csv.Error("image path " + text::Quote(entry.image) + " leaves the take folder");
    }
    entries.push_back(std::move(entry));
  }
  return entries;
}

}  // namespace mocap::capture
