#include "mocap/capture/frame_recorder.h"

#include <cstdio>

#include "mocap/capture/frame_files.h"
#include "mocap/core/file_io.h"

namespace mocap::capture {
namespace {

namespace fs = std::filesystem;

}  // namespace

Result<std::unique_ptr<FrameRecorder>> FrameRecorder::Create(const fs::path& take_dir,
                                                             std::vector<CameraId> camera_ids,
                                                             std::size_t max_frame_bytes,
                                                             int pool_frames, bool wait_when_full) {
  if (pool_frames < 1 || pool_frames > 4096) {
    return InvalidArgumentError("frame recorder: pool_frames must be 1-4096");
  }
  std::unique_ptr<FrameRecorder> recorder(new FrameRecorder());
  recorder->take_dir_ = take_dir;
  recorder->wait_when_full_ = wait_when_full;
  for (const CameraId& id : camera_ids) {
    const std::string folder = FrameFolderName(id);
    std::error_code ec;
    fs::create_directories(take_dir / "frames" / folder, ec);
    if (ec) {
      return IoError("cannot create " + (take_dir / "frames" / folder).string() + ": " + ec.message());
    }
    recorder->folders_.push_back(folder);
  }
  recorder->camera_ids_ = std::move(camera_ids);
  recorder->index_.open(take_dir / "frames.csv");
  if (!recorder->index_) return IoError("cannot write " + (take_dir / "frames.csv").string());
  recorder->index_ << "camera,sequence,exposure_start_host_s,sensor_timestamp_s,arrival_host_s,"
                      "markers,image\n";
  for (int i = 0; i < pool_frames; ++i) {
    auto job = std::make_unique<Job>();
    job->copy.resize(max_frame_bytes);
    recorder->free_.push_back(std::move(job));
  }
  FrameRecorder* self = recorder.get();
  recorder->encoder_ = std::thread([self] { self->EncodeLoop(); });
  return recorder;
}

FrameRecorder::~FrameRecorder() { (void)Close(); }

bool FrameRecorder::Offer(const Frame& frame, HostTime host_zero, int markers) {
  std::unique_ptr<Job> job;
  {
    std::unique_lock<std::mutex> lock(mutex_);
    if (wait_when_full_) freed_.wait(lock, [&] { return closing_ || !free_.empty(); });
    if (closing_ || free_.empty() || frame.pixels.size() > free_.back()->copy.size() ||
        frame.camera < 0 || frame.camera >= static_cast<int>(camera_ids_.size())) {
      ++skipped_;
      return false;
    }
    job = std::move(free_.back());
    free_.pop_back();
  }
  std::copy(frame.pixels.begin(), frame.pixels.end(), job->copy.begin());
  job->frame = frame;
  job->frame.pixels = std::span<const std::uint8_t>(job->copy.data(), frame.pixels.size());
  job->arrival_s = std::chrono::duration<double>(frame.arrival - host_zero).count();
  job->markers = markers;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    queued_.push_back(std::move(job));
  }
  wake_.notify_one();
  return true;
}

void FrameRecorder::EncodeLoop() {
  std::vector<unsigned char> png;
  while (true) {
    std::unique_ptr<Job> job;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      wake_.wait(lock, [&] { return closing_ || !queued_.empty(); });
      if (queued_.empty()) return;  // closing, nothing left
      job = std::move(queued_.front());
      queued_.pop_front();
    }
    const Frame& frame = job->frame;
    const std::string& folder = folders_[static_cast<std::size_t>(frame.camera)];
    char name[64];
    std::snprintf(name, sizeof(name), "%08lld.png", static_cast<long long>(frame.sequence));
    const std::string relative = "frames/" + folder + "/" + name;
    Status status;
    auto encoded = EncodeFramePng(frame.pixels, frame.format);
    if (encoded.ok()) {
      png = std::move(encoded).value();
    } else {
      status = encoded.status().WithContext(relative);
    }
    if (status.ok()) {
      // Atomically: a full disk leaves no truncated PNG behind.
      status = WriteFileAtomically(take_dir_ / relative,
                                   std::string_view(reinterpret_cast<const char*>(png.data()), png.size()));
    }
    const double sensor_s =
        std::chrono::duration<double>(frame.exposure_start.time_since_epoch()).count();
    std::lock_guard<std::mutex> lock(mutex_);
    if (status.ok()) {
      char row[160];
      std::snprintf(row, sizeof(row), ",%lld,,%.9f,%.9f,%d,",
                    static_cast<long long>(frame.sequence), sensor_s, job->arrival_s, job->markers);
      index_ << camera_ids_[static_cast<std::size_t>(frame.camera)].str() << row << relative << "\n";
      ++written_;
    } else {
      ++failed_;
      if (error_.ok()) error_ = status;
    }
    free_.push_back(std::move(job));
    freed_.notify_one();
  }
}

Status FrameRecorder::Close() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (closing_ && !encoder_.joinable()) return error_;
    closing_ = true;
  }
  wake_.notify_all();
  freed_.notify_all();
  if (encoder_.joinable()) encoder_.join();
  std::lock_guard<std::mutex> lock(mutex_);
  if (index_.is_open()) {
    index_.close();
    if (!index_ && error_.ok()) error_ = IoError("cannot write " + (take_dir_ / "frames.csv").string());
  }
  return error_;
}

std::int64_t FrameRecorder::written() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return written_;
}

std::int64_t FrameRecorder::failed() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return failed_;
}

std::int64_t FrameRecorder::skipped() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return skipped_;
}

}  // namespace mocap::capture
