#include "camera_sources.h"
#include "cli_output.h"

#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>

#include "mocap/core/file_io.h"
#include "mocap/capture/camera_discovery.h"
#include "mocap/capture/ps3eye_source.h"
#include "mocap/capture/v4l2_source.h"

namespace mocap::apps {
namespace {

// A rig camera that cannot be driven: opening it reports why.
class UnavailableCamera : public capture::FrameSource {
 public:
  UnavailableCamera(CameraId id, Status why) : FrameSource(std::move(id)), why_(std::move(why)) {}

 private:
  Status DoOpen() override { return why_; }
  Status DoConfigure(capture::StreamConfig&) override { return why_; }
  Status DoStart() override { return why_; }
  Result<capture::Frame> DoNext(std::chrono::nanoseconds) override { return why_; }
  void DoRelease(int) override {}
  Status DoStop() override { return Status::Ok(); }
  void DoClose() override {}
  Status why_;
};

std::string KindOf(const std::string& id) {
  if (id.rfind("v4l2:", 0) == 0) return "v4l2";
  if (id.rfind("ps3eye:", 0) == 0) return "ps3eye";
  return "";
}

}  // namespace

Result<HardwareCameras> MakeHardwareCameras(const calib::Rig& rig, const HardwareOptions& options) {
  capture::ps3eye::Mode mode;  // the size comes from the rig (StreamConfig)
  if (options.ps3eye_format == "yuyv") {
    mode.format = capture::ps3eye::OutputFormat::kYuyv;
  } else if (options.ps3eye_format != "raw") {
    return InvalidArgumentError("--ps3eye-format: expected raw or yuyv, got '" +
                                options.ps3eye_format + "'");
  }
  MOCAP_ASSIGN_OR_RETURN(capture::DiscoveryResult found, capture::DiscoverCameras());
  std::map<std::string, const capture::DiscoveredCamera*> by_id;
  for (const auto& camera : found.cameras) by_id[camera.id] = &camera;

  HardwareCameras out;
  out.warnings = found.warnings;
  for (std::size_t c = 0; c < rig.cameras.size(); ++c) {
    const CameraId& id = rig.cameras[c].id;
    const std::string kind = KindOf(id.str());
    HardwareCamera camera;
    std::unique_ptr<capture::FrameSource> source;
    const auto it = by_id.find(id.str());
    if (kind.empty()) {
      source = std::make_unique<UnavailableCamera>(
          id, InvalidArgumentError("rig camera '" + id.str() +
                                   "' is not a camera id (v4l2:... or ps3eye:..., as `mocap "
                                   "cameras list` prints them)"));
    } else if (options.source != "auto" && options.source != kind) {
      source = std::make_unique<UnavailableCamera>(
          id, InvalidArgumentError("rig camera '" + id.str() + "' is a " + kind +
                                   " camera, but --source " + options.source + " was asked for"));
    } else if (it == by_id.end()) {
      source = std::make_unique<UnavailableCamera>(
          id, Status(ErrorCode::kNotFound, "camera " + id.str() +
                                               " is not connected (`mocap cameras list` shows "
                                               "what is)"));
    } else {
      camera.kind = kind;
      camera.device = it->second->device;
      if (kind == "v4l2") {
        capture::V4l2Options v4l2;
        // Short poll slices cost little and keep DQBUF going on devices
        // whose poll() does not reflect the queue (emulated ones).
        v4l2.poll_slice = std::chrono::milliseconds(5);
        v4l2.gain = options.gain;
        source = std::make_unique<capture::V4l2Source>(camera.device, id, static_cast<int>(c), v4l2);
      } else {
        capture::Ps3EyeOptions ps3eye;
        ps3eye.mode = mode;
        if (options.gain >= 0) ps3eye.ir.gain = options.gain;
        source = std::make_unique<capture::Ps3EyeSource>(camera.device, id, static_cast<int>(c), ps3eye);
      }
    }
    camera.source = source.get();
    out.sources.push_back(std::move(source));
    out.cameras.push_back(camera);
  }
  return out;
}

std::vector<std::string> DriverWarnings(const HardwareCamera& camera) {
  if (camera.source == nullptr) return {};
  if (camera.kind == "ps3eye") return static_cast<const capture::Ps3EyeSource*>(camera.source)->warnings();
  if (camera.kind == "v4l2") return static_cast<const capture::V4l2Source*>(camera.source)->warnings();
  return {};
}

Status WriteCameraReport(const std::string& take_dir, const std::vector<CameraReportEntry>& cameras) {
  nlohmann::json list = nlohmann::json::array();
  for (const CameraReportEntry& camera : cameras) {
    const std::string status = camera.stats.failed_at_start ? "failed at start"
                               : !camera.stats.error.empty() ? "failed during take"
                                                             : "ok";
    list.push_back({{"id", camera.id},
                    {"kind", camera.kind},
                    {"device", camera.device},
                    {"status", status},
                    {"error", camera.stats.error},
                    {"frames", camera.stats.frames},
                    {"dropped", camera.dropped},
                    {"rejected", camera.rejected},
                    {"pipeline_drops", camera.stats.queue_drops},
                    {"warnings", camera.warnings},
                    {"sync",
                     {{"frames_in_sets", camera.sync.frames_in_sets},
                      {"sets_missed", camera.sync.sets_missed},
                      {"late", camera.sync.late},
                      {"held_out", camera.sync.held_out},
                      {"displaced", camera.sync.displaced},
                      {"out_of_order", camera.sync.out_of_order},
                      {"repeated", camera.sync.repeated},
                      {"realignments", camera.sync.realignments},
                      {"clock_jumps", camera.sync.clock_jumps}}}});
  }
  const std::filesystem::path path = std::filesystem::path(take_dir) / "cameras.json";
  return WriteFileAtomically(path, JsonFileText(nlohmann::json{{"version", 1}, {"cameras", list}}, "mocap capture"));
}

}  // namespace mocap::apps
