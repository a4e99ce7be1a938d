#include "mocap/capture/replay_source.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <thread>

#include "mocap/capture/frame_files.h"

namespace mocap::capture {

namespace fs = std::filesystem;

ReplayFrameSource::ReplayFrameSource(fs::path take_dir, CameraId camera_id, int camera_index,
                                     std::shared_ptr<SharedEpoch> epoch, ReplayPacing pacing)
    : FrameSource(std::move(camera_id)),
      take_dir_(std::move(take_dir)),
      camera_index_(camera_index),
      pacing_(pacing),
      epoch_(epoch ? std::move(epoch) : std::make_shared<SharedEpoch>()) {}

Status ReplayFrameSource::DoOpen() {
  entries_.clear();
  MOCAP_ASSIGN_OR_RETURN(const std::vector<FrameIndexEntry> index, ReadFrameIndex(take_dir_));
  const std::string file = (take_dir_ / "frames.csv").string();
  for (const FrameIndexEntry& row : index) {
    if (row.camera != id()) continue;
    if (row.image.empty()) return ParseError(file, row.line, "no image recorded for this frame");
    if (!entries_.empty() && row.sequence <= entries_.back().sequence) {
      return ParseError(file, row.line,
                        "sequence " + std::to_string(row.sequence) + " of camera " + id().str() +
                            " does not increase");
    }
    entries_.push_back({row.sequence, row.sensor_timestamp_s, row.arrival_host_s, row.image});
  }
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
    return NotFoundError("camera " + id().str() + ": end of the recording");
  }
  const Entry& entry = entries_[next_];
  // Recorded arrival times, from the shared epoch.
  const HostTime arrival =
      start_ + std::chrono::duration_cast<HostTime::duration>(Seconds(entry.arrival_s));
  if (pacing_ == ReplayPacing::kRealTime) {
    const HostTime deadline = HostClock::now() + timeout;
    if (arrival > deadline) {
      std::this_thread::sleep_until(deadline);
      return TimeoutError("camera " + id().str() + ": no frame within the timeout");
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
    return UnavailableError("camera " + id().str() + ": cannot read frame " +
                            std::to_string(entry.sequence) + " (" + path.string() + ")");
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
  frame.exposure_start = SensorTime(
      std::chrono::duration_cast<SensorClock::duration>(Seconds(entry.exposure_sensor_s)));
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
  MOCAP_ASSIGN_OR_RETURN(const std::vector<FrameIndexEntry> index, ReadFrameIndex(take_dir));
  std::vector<CameraId> ids;
  for (const FrameIndexEntry& row : index) {
    if (std::find(ids.begin(), ids.end(), row.camera) == ids.end()) ids.push_back(row.camera);
  }
  if (ids.empty()) return NotFoundError("no frames in " + (take_dir / "frames.csv").string());
  return ids;
}

Result<std::vector<CameraId>> OrderReplayCameras(const fs::path& take_dir,
                                                 std::span<const CameraId> session_order) {
  MOCAP_ASSIGN_OR_RETURN(const std::vector<CameraId> listed, ListReplayCameras(take_dir));
  for (const CameraId& id : listed) {
    if (std::find(session_order.begin(), session_order.end(), id) == session_order.end()) {
      return InvalidArgumentError("camera " + id.str() + " of " + take_dir.string() +
                                  " is not in the rig");
    }
  }
  std::vector<CameraId> ids;
  for (const CameraId& id : session_order) {
    if (std::find(listed.begin(), listed.end(), id) != listed.end()) ids.push_back(id);
  }
  return ids;
}

std::vector<std::unique_ptr<FrameSource>> MakeReplayCameras(const fs::path& take_dir,
                                                            std::span<const CameraId> ids,
                                                            ReplayPacing pacing) {
  auto epoch = std::make_shared<SharedEpoch>();
  std::vector<std::unique_ptr<FrameSource>> cameras;
  for (std::size_t c = 0; c < ids.size(); ++c) {
    cameras.push_back(
        std::make_unique<ReplayFrameSource>(take_dir, ids[c], static_cast<int>(c), epoch, pacing));
  }
  return cameras;
}

}  // namespace mocap::capture
