#include "mocap/capture/replay_source.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <thread>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

namespace mocap::capture {
namespace {

namespace fs = std::filesystem;

constexpr int kIndexColumns = 7;  // camera,sequence,exposure_start_host_s,sensor_timestamp_s,arrival_host_s,markers,image

std::vector<std::string> SplitCsv(const std::string& line) {
  std::vector<std::string> fields;
  std::string field;
  std::stringstream in(line);
  while (std::getline(in, field, ',')) fields.push_back(field);
  if (!line.empty() && line.back() == ',') fields.emplace_back();
  return fields;
}

bool ParseDouble(const std::string& text, double& value) {
  char* end = nullptr;
  value = std::strtod(text.c_str(), &end);
  return !text.empty() && *end == '\0' && std::isfinite(value);
}

// Rows of frames.csv, checked: calls `row` with the split fields.
template <typename RowFn>
Status ReadIndex(const fs::path& take_dir, RowFn row) {
  const fs::path index = take_dir / "frames.csv";
  std::ifstream in(index);
  if (!in) return NotFoundError("cannot open " + index.string() + " (a take with frames has one)");
  std::string line;
  if (!std::getline(in, line) || line.rfind("camera,sequence,", 0) != 0) {
    return ParseError(index.string(), 1, "expected the header camera,sequence,...");
  }
  for (int number = 2; std::getline(in, line); ++number) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) continue;
    const auto fields = SplitCsv(line);
    if (static_cast<int>(fields.size()) != kIndexColumns) {
      return ParseError(index.string(), number,
                        "expected " + std::to_string(kIndexColumns) + " fields, got " +
                            std::to_string(fields.size()));
    }
    MOCAP_RETURN_IF_ERROR(row(fields, index.string(), number));
  }
  return Status::Ok();
}

}  // namespace

ReplayFrameSource::ReplayFrameSource(fs::path take_dir, CameraId camera_id, int camera_index,
                                     std::shared_ptr<SharedEpoch> epoch, ReplayPacing pacing)
    : FrameSource(std::move(camera_id)),
      take_dir_(std::move(take_dir)),
      camera_index_(camera_index),
      pacing_(pacing),
      epoch_(epoch ? std::move(epoch) : std::make_shared<SharedEpoch>()) {}

Status ReplayFrameSource::DoOpen() {
  entries_.clear();
  MOCAP_RETURN_IF_ERROR(ReadIndex(
      take_dir_, [&](const std::vector<std::string>& f, const std::string& file, int line) {
        if (f[0] != id().str()) return Status::Ok();
        Entry entry;
        double sequence = 0;
        if (!ParseDouble(f[1], sequence) || sequence < 0 || sequence != std::floor(sequence)) {
          return ParseError(file, line, "sequence '" + f[1] + "' is not a non-negative integer");
        }
        entry.sequence = static_cast<std::int64_t>(sequence);
        if (!ParseDouble(f[3], entry.exposure_sensor_s)) {
          return ParseError(file, line, "sensor_timestamp_s '" + f[3] + "' is not a number");
        }
        if (!ParseDouble(f[4], entry.arrival_s)) {
          return ParseError(file, line, "arrival_host_s '" + f[4] + "' is not a number");
        }
        if (f[6].empty()) return ParseError(file, line, "no image recorded for this frame");
        if (f[6].find("..") != std::string::npos || f[6].front() == '/') {
          return ParseError(file, line, "image path '" + f[6] + "' leaves the take folder");
        }
        if (!entries_.empty() && entry.sequence <= entries_.back().sequence) {
          return ParseError(file, line, "sequence " + f[1] + " of camera " + id().str() +
                                            " does not increase");
        }
        entry.image = f[6];
        entries_.push_back(std::move(entry));
        return Status::Ok();
      }));
  if (entries_.empty()) {
    return NotFoundError("camera " + id().str() + ": no frames in " +
                         (take_dir_ / "frames.csv").string());
  }
  // The native format from the first image.
  const fs::path first = take_dir_ / entries_.front().image;
  cv::Mat image;
  try {
    image = cv::imread(first.string(), cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {
    return IoError(first.string() + ": " + e.what());
  }
  if (image.empty() || image.channels() != 1 ||
      (image.depth() != CV_8U && image.depth() != CV_16U)) {
    return IoError("camera " + id().str() + ": " + first.string() +
                   " is not a readable 8- or 16-bit grey PNG");
  }
  native_ = {image.cols, image.rows,
             image.depth() == CV_8U ? PixelFormat::kGrey8 : PixelFormat::kY16,
             image.cols * (image.depth() == CV_8U ? 1 : 2)};
  return Status::Ok();
}

Status ReplayFrameSource::DoConfigure(StreamConfig& config) {
  if (config.format.width_px == 0 && config.format.height_px == 0) {
    config.format.width_px = native_.width_px;
    config.format.height_px = native_.height_px;
    config.format.pixel_format = native_.pixel_format;
  }
  const bool deep = native_.pixel_format != PixelFormat::kGrey8;
  const bool format_ok = config.format.pixel_format == native_.pixel_format ||
                         (deep && config.format.pixel_format == PixelFormat::kY10);
  if (config.format.width_px != native_.width_px || config.format.height_px != native_.height_px ||
      !format_ok) {
    return InvalidArgumentError("camera " + id().str() + ": the recording holds " +
                                std::to_string(native_.width_px) + "x" +
                                std::to_string(native_.height_px) + " " +
                                std::string(PixelFormatName(native_.pixel_format)) + " frames");
  }
  config.format.stride_bytes = config.format.width_px * BytesPerPixel(config.format.pixel_format);
  buffers_.assign(static_cast<std::size_t>(config.buffer_count),
                  std::vector<std::uint8_t>(config.format.size_bytes()));
  lent_.assign(static_cast<std::size_t>(config.buffer_count), false);
  return Status::Ok();
}

Status ReplayFrameSource::DoStart() {
  next_ = 0;
  std::fill(lent_.begin(), lent_.end(), false);
  start_ = epoch_->Get();
  return Status::Ok();
}

Result<Frame> ReplayFrameSource::DoNext(std::chrono::nanoseconds timeout) {
  if (next_ >= entries_.size()) {
    return Status(ErrorCode::kNotFound, "camera " + id().str() + ": end of the recording");
  }
  const Entry& entry = entries_[next_];
  // Recorded arrival times, from the shared epoch.
  const HostTime arrival =
      start_ + std::chrono::duration_cast<HostTime::duration>(Seconds(entry.arrival_s));
  if (pacing_ == ReplayPacing::kRealTime) {
    const HostTime deadline = HostClock::now() + timeout;
    if (arrival > deadline) {
      std::this_thread::sleep_until(deadline);
      return Status(ErrorCode::kTimeout, "camera " + id().str() + ": no frame within the timeout");
    }
    std::this_thread::sleep_until(arrival);
  }
  int slot = -1;
  for (std::size_t b = 0; b < lent_.size(); ++b) {
    if (!lent_[b]) {
      slot = static_cast<int>(b);
      break;
    }
  }
  if (slot < 0) {
    return FailedPreconditionError("camera " + id().str() + ": all buffers are lent out");
  }
  const fs::path path = take_dir_ / entry.image;
  cv::Mat image;
  try {
    image = cv::imread(path.string(), cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {
    image.release();
  }
  ++next_;  // a bad image is skipped, as a corrupt frame a driver would drop
  const FrameFormat& format = config().format;
  const int bytes = BytesPerPixel(format.pixel_format);
  if (image.empty() || image.cols != format.width_px || image.rows != format.height_px ||
      image.channels() != 1 || (bytes == 1) != (image.depth() == CV_8U)) {
    return Status(ErrorCode::kUnavailable,
                  "camera " + id().str() + ": cannot read frame " + std::to_string(entry.sequence) +
                      " (" + path.string() + ")");
  }
  std::vector<std::uint8_t>& buffer = buffers_[static_cast<std::size_t>(slot)];
  for (int y = 0; y < format.height_px; ++y) {
    std::uint8_t* out = buffer.data() + static_cast<std::size_t>(y) * format.stride_bytes;
    if (bytes == 1) {
      std::copy_n(image.ptr<std::uint8_t>(y), format.width_px, out);
    } else {
      const std::uint16_t* in = image.ptr<std::uint16_t>(y);
      for (int x = 0; x < format.width_px; ++x) {  // little-endian, as V4L2's Y10/Y16
        out[2 * x] = static_cast<std::uint8_t>(in[x] & 0xff);
        out[2 * x + 1] = static_cast<std::uint8_t>(in[x] >> 8);
      }
    }
  }
  lent_[static_cast<std::size_t>(slot)] = true;
  Frame frame;
  frame.camera = camera_index_;
  frame.sequence = entry.sequence;
  frame.exposure_start = SensorTime(std::chrono::duration_cast<SensorClock::duration>(
      Seconds(entry.exposure_sensor_s)));
  frame.arrival = arrival;
  frame.format = format;
  frame.pixels = std::span<const std::uint8_t>(buffer.data(), format.size_bytes());
  frame.buffer = slot;
  return frame;
}

void ReplayFrameSource::DoRelease(int buffer) {
  if (buffer < static_cast<int>(lent_.size())) lent_[static_cast<std::size_t>(buffer)] = false;
}

Status ReplayFrameSource::DoStop() {
  std::fill(lent_.begin(), lent_.end(), false);
  return Status::Ok();
}

void ReplayFrameSource::DoClose() { entries_.clear(); }

Result<std::vector<CameraId>> ListReplayCameras(const fs::path& take_dir) {
  std::vector<CameraId> ids;
  MOCAP_RETURN_IF_ERROR(
      ReadIndex(take_dir, [&](const std::vector<std::string>& f, const std::string&, int) {
        const CameraId id(f[0]);
        if (std::find(ids.begin(), ids.end(), id) == ids.end()) ids.push_back(id);
        return Status::Ok();
      }));
  if (ids.empty()) return NotFoundError("no frames in " + (take_dir / "frames.csv").string());
  return ids;
}

}  // namespace mocap::capture
