// Inputs of `mocap calibrate wand|points`: camera models, detections and the
// wand file.
#include <fmt/format.h>

#include <iostream>

#include "calibrate_rig.h"
#include "mocap/calib/rig.h"
#include "mocap/capture/recording.h"

namespace mocap::apps {
namespace {

namespace fs = std::filesystem;

// The cameras to calibrate with their intrinsics. From --intrinsics (a rig
// file naming every camera, or a single-camera file from `calibrate
// intrinsics` used for all), else from the take's rig.yaml; poses are not
// used.
Result<std::vector<calib::RigCamera>> InitialCameras(const RigSolveArgs& args,
                                                     const std::vector<CameraId>& take_ids,
                                                     std::string* where) {
  fs::path file;
  if (!args.intrinsics.empty()) {
    file = args.intrinsics;
  } else if (!args.take.empty() && fs::exists(fs::path(args.take) / "rig.yaml")) {
    file = fs::path(args.take) / "rig.yaml";
  } else {
    return InvalidArgumentError(
        "no camera intrinsics: pass --intrinsics RIG.yaml (from `mocap calibrate intrinsics` or a "
        "rig file)");
  }
  MOCAP_ASSIGN_OR_RETURN(const calib::Rig models, calib::ReadRig(file));
  *where = file.string();
  std::vector<CameraId> ids = take_ids;
  if (ids.empty() && !args.detections.empty() && models.cameras.size() == 1) {
    // One camera from `calibrate intrinsics`: the CSV names the cameras.
    MOCAP_ASSIGN_OR_RETURN(ids, capture::ReadDetectionsCsvCameras(args.detections));
  }
  bool one_model_for_all = false;
  auto cameras = calib::InitialCameras(models, ids, file.string(), &one_model_for_all);
  if (one_model_for_all) *where += " (one model for all cameras)";
  return cameras;
}

}  // namespace

Result<RigInputs> LoadRigInputs(const RigSolveArgs& args, const std::string& command) {
  RigInputs inputs;
  // Camera ids: the take's, or the intrinsics file's for a CSV.
  std::vector<CameraId> take_ids;
  if (!args.take.empty()) {
    MOCAP_ASSIGN_OR_RETURN(inputs.detections, LoadTakeDetections(args.take));
    take_ids = inputs.detections.cameras;
  }
  MOCAP_ASSIGN_OR_RETURN(inputs.cameras, InitialCameras(args, take_ids, &inputs.intrinsics_from));
  for (const auto& camera : inputs.cameras) inputs.ids.push_back(camera.id);
  if (args.take.empty()) {
    MOCAP_ASSIGN_OR_RETURN(inputs.detections, LoadDetectionsCsv(args.detections, inputs.ids));
  }
  PrintTakeWarnings(inputs.detections, command);
  MOCAP_ASSIGN_OR_RETURN(inputs.frames, ToBlobFrames(inputs.detections, inputs.ids));
  if (!args.quiet) {
    std::cerr << fmt::format("{} frame sets from {}; intrinsics from {}\n", inputs.frames.size(),
                             inputs.detections.source, inputs.intrinsics_from);
  }
  if (!args.keep_static) {
    const std::vector<std::int64_t> removed =
        calib::RemoveStaticBlobs(inputs.frames, static_cast<int>(inputs.ids.size()));
    for (std::size_t c = 0; c < inputs.ids.size(); ++c) {
      if (removed[c] > 0 && !args.quiet && !args.json) {
        std::cerr << fmt::format("camera {}: left out {} static blobs (strobes, reflections)\n",
                                 inputs.ids[c].str(), removed[c]);
      }
    }
  }
  return inputs;
}

Result<calib::WandGeometry> LoadWand(const RigSolveArgs& args) {
  fs::path wand_file = args.wand;
  if (wand_file.empty()) {
    if (args.take.empty() || !fs::exists(fs::path(args.take) / "wand.yaml")) {
      return InvalidArgumentError("no wand file: pass --wand WAND.yaml (marker positions in mm)");
    }
    wand_file = fs::path(args.take) / "wand.yaml";
  }
  return calib::ReadWandGeometry(wand_file);
}

}  // namespace mocap::apps
