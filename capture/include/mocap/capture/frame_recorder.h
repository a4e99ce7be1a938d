// The raw frames of a capture take, optional: one PNG per frame plus
// frames.csv, the layout `mocap simulate` writes, so ReplayFrameSource reads
// both. PNG encoding runs on its own thread behind a bounded pool of frame
// copies; when it falls behind, frames are left out of the recording and
// counted, and the capture itself never waits.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <filesystem>
#include <fstream>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "mocap/capture/frame.h"
#include "mocap/core/ids.h"
#include "mocap/core/status.h"

namespace mocap::capture {

class FrameRecorder {
 public:
  // Frames go to take_dir/frames/<camera id>/<sequence>.png; `pool_frames`
  // copies of at most `max_frame_bytes` each are allocated up front.
  // `wait_when_full`: Offer waits for a free copy instead of skipping the
  // frame (for sources that are not live, where waiting loses nothing).
  static Result<std::unique_ptr<FrameRecorder>> Create(const std::filesystem::path& take_dir,
                                                       std::vector<CameraId> camera_ids,
                                                       std::size_t max_frame_bytes,
                                                       int pool_frames = 32,
                                                       bool wait_when_full = false);
  ~FrameRecorder();  // closes (errors are lost: call Close to see them)
  FrameRecorder(const FrameRecorder&) = delete;
  FrameRecorder& operator=(const FrameRecorder&) = delete;

  // Copies the frame for encoding (any thread). `host_zero` is the instant
  // arrival times are written relative to. False when no copy is free: the
  // frame is skipped.
  bool Offer(const Frame& frame, HostTime host_zero, int markers);
  // Encodes what is queued, closes frames.csv; the first write error, if any.
  Status Close();

  std::int64_t written() const;
  std::int64_t skipped() const;  // no free copy: the encoder was behind
  std::int64_t failed() const;   // encoding or writing failed (a full disk); no file is left for them

 private:
  struct Job {
    Frame frame;  // pixels point into `copy`
    std::vector<std::uint8_t> copy;
    double arrival_s = 0.0;
    int markers = 0;
  };
  FrameRecorder() = default;
  void EncodeLoop();

  std::filesystem::path take_dir_;
  std::vector<CameraId> camera_ids_;
  std::vector<std::string> folders_;
  std::ofstream index_;
  mutable std::mutex mutex_;
  std::condition_variable wake_;
  std::vector<std::unique_ptr<Job>> free_;
  std::deque<std::unique_ptr<Job>> queued_;
  bool closing_ = false;
  bool wait_when_full_ = false;
  std::condition_variable freed_;
  std::int64_t written_ = 0;
  std::int64_t skipped_ = 0;
  std::int64_t failed_ = 0;
  Status error_;
  std::thread encoder_;
};

}  // namespace mocap::capture
