// The part of the stream outputs they all share: the bounded queue, the
// sender thread, the counters and the rate-limited warning.
#include <fmt/format.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <mutex>
#include <system_error>
#include <thread>
#include <utility>
#include <vector>

#include "mocap/core/time.h"
#include "mocap/live/stream.h"
#include "stream_internal.h"

namespace mocap::live {

std::int64_t MonotonicMicros() {
  return std::chrono::duration_cast<std::chrono::microseconds>(HostClock::now().time_since_epoch())
      .count();
}

namespace internal {

std::string FrameSender::ErrorText(int error) const {
  return std::error_code(error, std::generic_category()).message();
}

namespace {

// A send error is reported at once, then at most this often.
constexpr std::int64_t kWarningIntervalUs = 10'000'000;

class QueuedOutput final : public StreamOutput {
 public:
  QueuedOutput(std::string name, std::unique_ptr<FrameSender> sender, int queue_frames)
      : name_(std::move(name)), sender_(std::move(sender)), slots_(queue_frames) {
    thread_ = std::thread([this] { Run(); });
  }

  ~QueuedOutput() override {
    {
      std::lock_guard lock(mutex_);
      stopping_ = true;
    }
    wake_.notify_one();
    thread_.join();
  }

  const std::string& name() const override { return name_; }

  // The slots are allocated once: a push only moves a pointer, under the
  // mutex, and the sender holds the mutex only to pop one.
  void Publish(std::shared_ptr<const StreamFrame> frame) override {
    MOCAP_CHECK(frame != nullptr, "StreamOutput::Publish needs a frame");
    {
      std::lock_guard lock(mutex_);
      ++published_;
      if (size_ == slots_.size()) {
        ++dropped_;
        return;
      }
      slots_[(head_ + size_) % slots_.size()] = std::move(frame);
      ++size_;
    }
    wake_.notify_one();
  }

  StreamCounters Counters() const override {
    StreamCounters counters;
    // The sender's counts first: every frame they count was published before.
    counters.sent = sent_.load();
    counters.errors = errors_.load();
    std::lock_guard lock(mutex_);
    counters.published = published_;
    counters.dropped = dropped_;
    return counters;
  }

 private:
  void Run() {
    for (;;) {
      std::shared_ptr<const StreamFrame> frame;
      {
        std::unique_lock lock(mutex_);
        wake_.wait(lock, [this] { return stopping_ || size_ > 0; });
        if (stopping_) return;
        frame = std::move(slots_[head_]);
        head_ = (head_ + 1) % slots_.size();
        --size_;
      }
      const int error = sender_->Send(*frame, MonotonicMicros());
      if (error == 0) {
        sent_.fetch_add(1);
      } else {
        Warn(error, errors_.fetch_add(1) + 1);
      }
    }
  }

  void Warn(int error, std::int64_t errors) {
    const std::int64_t now_us = MonotonicMicros();
    if (warned_ && now_us - last_warning_us_ < kWarningIntervalUs) return;
    warned_ = true;
    last_warning_us_ = now_us;
    fmt::print(stderr, "mocap: {}: send failed: {} ({} errors so far; said at most every 10 s)\n",
               name_, sender_->ErrorText(error), errors);
    std::fflush(stderr);
  }

  const std::string name_;
  const std::unique_ptr<FrameSender> sender_;

  mutable std::mutex mutex_;
  std::condition_variable wake_;
  std::vector<std::shared_ptr<const StreamFrame>> slots_;  // a ring of queued frames
  std::size_t head_ = 0;                                   // oldest queued frame
  std::size_t size_ = 0;
  bool stopping_ = false;
  std::int64_t published_ = 0;
  std::int64_t dropped_ = 0;

  std::atomic<std::int64_t> sent_{0};
  std::atomic<std::int64_t> errors_{0};
  bool warned_ = false;  // the sender thread's own
  std::int64_t last_warning_us_ = 0;

  std::thread thread_;  // last: starts once everything above exists
};

}  // namespace

std::unique_ptr<StreamOutput> MakeQueuedOutput(std::string name,
                                               std::unique_ptr<FrameSender> sender,
                                               int queue_frames) {
  MOCAP_CHECK(sender != nullptr && queue_frames > 0, "a queued output needs a sender and a queue");
  return std::make_unique<QueuedOutput>(std::move(name), std::move(sender), queue_frames);
}

}  // namespace internal
}  // namespace mocap::live
