// The queue and sender thread every stream output shares (stream.h): the
// outputs differ only in how one frame goes out.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "mocap/live/stream.h"

namespace mocap::live::internal {

// What one output does with a frame, on its sender thread.
class FrameSender {
 public:
  virtual ~FrameSender() = default;
  // Sends `frame` stamped `sent_us`: 0, or the errno value it failed with.
  // Must not block for long (non-blocking sockets).
  virtual int Send(const StreamFrame& frame, std::int64_t sent_us) = 0;
  // The reason for an error Send returned, for the warning.
  virtual std::string ErrorText(int error) const;
};

inline constexpr int kStreamQueueFrames = 8;

// An output that queues up to `queue_frames` frames for `sender`, which
// runs on a thread of its own.
std::unique_ptr<StreamOutput> MakeQueuedOutput(std::string name,
                                               std::unique_ptr<FrameSender> sender,
                                               int queue_frames = kStreamQueueFrames);

}  // namespace mocap::live::internal
