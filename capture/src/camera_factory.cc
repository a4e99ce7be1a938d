#include "mocap/capture/camera_factory.h"

#include <string>

#include "mocap/capture/ps3eye_source.h"
#include "mocap/capture/v4l2_source.h"

namespace mocap::capture {
namespace {

class UnavailableCamera : public FrameSource {
 public:
  UnavailableCamera(CameraId id, Status why) : FrameSource(std::move(id)), why_(std::move(why)) {}

 private:
  Status DoOpen() override { return why_; }
  Status DoConfigure(StreamConfig&) override { return why_; }
  Status DoStart() override { return why_; }
  Result<Frame> DoNext(std::chrono::nanoseconds) override { return why_; }
  void DoRelease(int) override {}
  Status DoStop() override { return Status::Ok(); }
  void DoClose() override {}
  Status why_;
};

// The kind an id names by its prefix, kAuto for none.
CameraKind KindOf(const std::string& id) {
  if (id.rfind("v4l2:", 0) == 0) return CameraKind::kV4l2;
  if (id.rfind("ps3eye:", 0) == 0) return CameraKind::kPs3Eye;
  return CameraKind::kAuto;
}

std::string KindName(CameraKind kind) { return kind == CameraKind::kV4l2 ? "v4l2" : "ps3eye"; }

}  // namespace

Result<std::unique_ptr<FrameSource>> OpenCamera(const CameraId& id, int camera_index,
                                                const CameraOpenOptions& options,
                                                const DiscoveryResult& connected) {
  const CameraKind kind = KindOf(id.str());
  if (kind == CameraKind::kAuto) {
    return InvalidArgumentError("rig camera '" + id.str() +
                                "' is not a camera id (v4l2:... or ps3eye:..., as `mocap cameras "
                                "list` prints them)");
  }
  if (options.kind != CameraKind::kAuto && options.kind != kind) {
    return InvalidArgumentError("rig camera '" + id.str() + "' is a " + KindName(kind) +
                                " camera, but --source " + KindName(options.kind) +
                                " was asked for");
  }
  const DiscoveredCamera* found = nullptr;
  for (const DiscoveredCamera& camera : connected.cameras) {
    if (camera.id == id.str()) found = &camera;
  }
  if (found == nullptr) {
    return NotFoundError("camera " + id.str() +
                         " is not connected (`mocap cameras list` shows what is)");
  }
  if (kind == CameraKind::kV4l2) {
    V4l2Options v4l2;
    // Short poll slices cost little and keep DQBUF going on devices whose
    // poll() does not reflect the queue (emulated ones).
    v4l2.poll_slice = std::chrono::milliseconds(5);
    v4l2.gain = options.gain;
    return std::unique_ptr<FrameSource>(
        std::make_unique<V4l2Source>(found->device, id, camera_index, v4l2));
  }
  Ps3EyeOptions ps3eye;  // the size comes from the session (StreamConfig)
  if (options.ps3eye_yuyv) ps3eye.mode.format = ps3eye::OutputFormat::kYuyv;
  if (options.gain >= 0) ps3eye.ir.gain = options.gain;
  return std::unique_ptr<FrameSource>(
      std::make_unique<Ps3EyeSource>(found->device, id, camera_index, ps3eye));
}

std::unique_ptr<FrameSource> MakeUnavailableCamera(CameraId id, Status why) {
  return std::make_unique<UnavailableCamera>(std::move(id), std::move(why));
}

std::vector<std::unique_ptr<FrameSource>> OpenCameras(const std::vector<CameraId>& ids,
                                                      const CameraOpenOptions& options,
                                                      const DiscoveryResult& connected) {
  std::vector<std::unique_ptr<FrameSource>> cameras;
  for (std::size_t c = 0; c < ids.size(); ++c) {
    auto camera = OpenCamera(ids[c], static_cast<int>(c), options, connected);
    cameras.push_back(camera.ok() ? std::move(camera).value()
                                  : MakeUnavailableCamera(ids[c], camera.status()));
  }
  return cameras;
}

}  // namespace mocap::capture
