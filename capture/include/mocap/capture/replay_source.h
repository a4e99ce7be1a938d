// Replays recorded frames as a camera: the frames a take holds (frames.csv
// plus one PNG per frame, as `mocap simulate` and `mocap capture --frames`
// write them) come back with their sequence numbers and timestamps, so the
// pipeline can be run again on what was captured.
#pragma once

#include <filesystem>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "mocap/capture/frame_source.h"
#include "mocap/core/status.h"

namespace mocap::capture {

enum class ReplayPacing {
  kAsFastAsPossible,  // each frame at once; arrival times as recorded, from Start
  kRealTime,          // each frame when its recorded arrival time comes round again
};

class ReplayFrameSource : public FrameSource {
 public:
  // The frames of camera `camera_id` in the take folder `take_dir`; the
  // cameras of one replay share `epoch`, the host instant the recorded
  // arrival times (seconds from the recording's start) count from.
  // Open fails (naming frames.csv:line) when the index is malformed or the
  // camera has no frames.
  ReplayFrameSource(std::filesystem::path take_dir, CameraId camera_id, int camera_index,
                    std::shared_ptr<SharedEpoch> epoch,
                    ReplayPacing pacing = ReplayPacing::kAsFastAsPossible);

  std::string kind() const override { return "replay"; }

 private:
  struct Entry {
    std::int64_t sequence;
    double exposure_sensor_s;
    double arrival_s;
    std::string image;  // relative to the take folder
  };

  Status DoOpen() override;
  Status DoConfigure(StreamConfig& config) override;
  Status DoStart() override;
  Result<Frame> DoNext(std::chrono::nanoseconds timeout) override;
  void DoRelease(int buffer) override;
  Status DoStop() override;
  void DoClose() override;

  std::filesystem::path take_dir_;
  int camera_index_;
  ReplayPacing pacing_;
  std::vector<Entry> entries_;
  FrameFormat native_;
  std::size_t next_ = 0;
  std::vector<std::vector<std::uint8_t>> buffers_;
  std::vector<bool> lent_;
  std::shared_ptr<SharedEpoch> epoch_;
  HostTime start_;
};

// Camera ids in the take's frames.csv, in order of first appearance.
Result<std::vector<CameraId>> ListReplayCameras(const std::filesystem::path& take_dir);

// The take's cameras in the order of `session_order` (a rig's ids, the
// order the take was captured in); a camera of the take that
// `session_order` lacks is an error naming it.
Result<std::vector<CameraId>> OrderReplayCameras(const std::filesystem::path& take_dir,
                                                 std::span<const CameraId> session_order);

// One source per camera of `ids` (session order), sharing one timeline.
std::vector<std::unique_ptr<FrameSource>> MakeReplayCameras(const std::filesystem::path& take_dir,
                                                            std::span<const CameraId> ids,
                                                            ReplayPacing pacing);

}  // namespace mocap::capture
