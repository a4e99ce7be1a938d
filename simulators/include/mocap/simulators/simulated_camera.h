// The simulator behind the capture module's FrameSource interface, so the
// capture pipeline runs on it exactly as on real cameras: one
// SimulatedCamera per rig camera, all filming one planned take. Each camera
// delivers its own frames in arrival order, with the sequence numbers and
// sensor timestamps of the timing model.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "mocap/capture/frame_source.h"
#include "mocap/core/status.h"
#include "mocap/simulators/frame_source.h"

namespace mocap::simulators {

enum class Pacing {
  kAsFastAsPossible,  // each frame at once; host times are the simulated ones
  kRealTime,          // each frame when the host clock reaches its arrival time
};

struct SimulatedCameraStats {
  std::int64_t delivered = 0;
  // Frames lost because every buffer was lent out (real-time pacing), as a
  // driver drops frames when the application does not return buffers.
  std::int64_t dropped_no_buffer = 0;
};

class SimulatedCamera : public capture::FrameSource {
 public:
  // The 2-D truth of a frame this camera delivered and has not had back.
  const CameraFrameTruth& truth(const capture::Frame& frame) const;
  double mid_exposure_host_s(const capture::Frame& frame) const;
  SimulatedCameraStats stats() const { return stats_; }
  std::string kind() const override { return "sim"; }

 private:
  friend Result<std::vector<std::unique_ptr<SimulatedCamera>>> MakeSimulatedCameras(
      std::shared_ptr<const SimulatedFrameSource>, Pacing);
  SimulatedCamera(std::shared_ptr<const SimulatedFrameSource> take, int camera, Pacing pacing,
                  std::shared_ptr<capture::SharedEpoch> epoch);

  Status DoOpen() override;
  Status DoConfigure(capture::StreamConfig& config) override;
  Status DoStart() override;
  Result<capture::Frame> DoNext(std::chrono::nanoseconds timeout) override;
  void DoRelease(int buffer) override;
  Status DoStop() override;
  void DoClose() override;

  std::shared_ptr<const SimulatedFrameSource> take_;
  int camera_;
  Pacing pacing_;
  std::vector<std::int64_t> planned_;  // indices into the plan, this camera's frames
  std::size_t next_ = 0;
  std::vector<SimulatedFrame> buffers_;
  std::vector<bool> lent_;
  std::shared_ptr<capture::SharedEpoch> epoch_;  // host time 0 of the take, shared
  HostTime start_;
  SimulatedCameraStats stats_;
};

// One camera per camera of the take's rig, ids as in the rig, sharing one
// timeline: host time 0 of the take is the first Start of any of them. The
// take must render images.
Result<std::vector<std::unique_ptr<SimulatedCamera>>> MakeSimulatedCameras(
    std::shared_ptr<const SimulatedFrameSource> take, Pacing pacing = Pacing::kAsFastAsPossible);

}  // namespace mocap::simulators
