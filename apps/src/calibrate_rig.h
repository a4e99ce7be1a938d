// `mocap calibrate wand|points`: what the rig-solve subcommands share
// between their wiring (calibrate_rig_command.cc) and their inputs
// (calibrate_rig_inputs.cc).
#pragma once

#include <CLI/CLI.hpp>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "mocap/calib/observations.h"
#include "mocap/calib/rig.h"
#include "mocap/calib/rig_calibration.h"
#include "mocap/calib/wand.h"
#include "mocap/core/ids.h"
#include "mocap/core/status.h"
#include "take_detections.h"

namespace mocap::apps {

struct RigSolveArgs {
  std::string take;
  std::string detections;
  std::string intrinsics;
  std::string wand;
  std::string scale;  // points: "CAM_A,CAM_B,MM"
  bool refine_intrinsics = false;
  bool refine_distortion = false;
  bool shared_lens = false;
  bool keep_static = false;
  int min_frames = 20;
  int threads = 1;
  bool json = false;
  bool quiet = false;
  std::string report;
  std::string out;
};

// The cameras with their initial models, the detections and the blob frames
// (static blobs left out unless --keep-static).
struct RigInputs {
  std::vector<calib::RigCamera> cameras;
  std::vector<CameraId> ids;    // of `cameras`
  std::string intrinsics_from;  // the models' file, for messages and provenance
  TakeDetections detections;
  std::vector<calib::BlobFrame> frames;
};

// Loads the inputs, printing the take's warnings and progress notes on
// stderr as `command` ("mocap calibrate wand").
Result<RigInputs> LoadRigInputs(const RigSolveArgs& args, const std::string& command);

// --wand, else the take's wand.yaml.
Result<calib::WandGeometry> LoadWand(const RigSolveArgs& args);

// --scale CAM_A,CAM_B,MM into options.scale_cameras / scale_distance_m.
Status ApplyScale(const std::string& scale, const std::vector<CameraId>& ids,
                  calib::RigSolveOptions* options);

// The options both subcommands take.
void AddRigSolveOptions(CLI::App* cmd, const std::shared_ptr<RigSolveArgs>& args);

// Progress on stderr (none when `quiet`): one line per round, iterations on a
// live line when stderr is a terminal.
std::function<void(const calib::SolveProgress&)> ProgressPrinter(bool quiet);

}  // namespace mocap::apps
