// `mocap calibrate floor`: the world frame (and, for a rig without one, the
// scale) from an L-frame on the floor.
#include <filesystem>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <system_error>
#include <vector>

#include "calibrate_command.h"
#include "cli_args.h"
#include "cli_output.h"
#include "mocap/calib/floor.h"
#include "mocap/calib/rig.h"
#include "mocap/calib/wand.h"
#include "mocap/core/file_io.h"
#include "take_detections.h"

namespace mocap::apps {
namespace {

namespace fs = std::filesystem;

struct FloorArgs {
  std::string take;
  std::string detections;
  std::string rig;
  std::string lframe;
  bool json = false;
  std::string out;
};

// The output may be the input rig (the floor is added to it), but not the
// take's files or the L-frame.
Status CheckFloorOutput(const FloorArgs& args) {
  OutputRules rules{.extensions = {".yaml", ".yml"}};
  for (const std::string* input : {&args.detections, &args.lframe}) {
    if (!input->empty()) rules.inputs.emplace_back(*input);
  }
  std::error_code ec;
  const bool into_rig = fs::equivalent(args.out, args.rig, ec) && !ec;
  if (!args.take.empty() && !into_rig) rules.input_folders.emplace_back(args.take);
  return CheckOutputPath(args.out, rules, "-o");
}

// --lframe, else the take's lframe.yaml.
Result<calib::LFrameGeometry> LoadLFrame(const FloorArgs& args) {
  fs::path lframe_file = args.lframe;
  if (lframe_file.empty()) {
    if (args.take.empty() || !fs::exists(fs::path(args.take) / "lframe.yaml")) {
      return InvalidArgumentError(
          "no L-frame file: pass --lframe LFRAME.yaml (marker centres in mm)");
    }
    lframe_file = fs::path(args.take) / "lframe.yaml";
  }
  return calib::ReadLFrameGeometry(lframe_file);
}

Status RunFloor(const FloorArgs& args) {
  MOCAP_RETURN_IF_ERROR(CheckFloorOutput(args));
  MOCAP_ASSIGN_OR_RETURN(const calib::Rig rig, calib::ReadRig(args.rig));
  std::vector<CameraId> ids;
  for (const auto& camera : rig.cameras) ids.push_back(camera.id);
  if (args.take.empty() == args.detections.empty()) {
    return InvalidArgumentError("give exactly one of --take DIR and --detections CSV");
  }
  MOCAP_ASSIGN_OR_RETURN(
      const TakeDetections detections,
      args.take.empty() ? LoadDetectionsCsv(args.detections, ids) : LoadTakeDetections(args.take));
  PrintTakeWarnings(detections, "mocap calibrate floor");
  MOCAP_ASSIGN_OR_RETURN(const std::vector<calib::BlobFrame> frames, ToBlobFrames(detections, ids));
  MOCAP_ASSIGN_OR_RETURN(const calib::LFrameGeometry lframe, LoadLFrame(args));
  const calib::FloorOptions options = calib::FloorOptionsForRig(rig);
  MOCAP_ASSIGN_OR_RETURN(const calib::FloorResult floor,
                         calib::CalibrateFloor(rig, frames, lframe, options));
  MOCAP_RETURN_IF_ERROR(calib::WriteRig(floor.rig, args.out));
  if (args.json) {
    nlohmann::json json = calib::FloorResultJson(floor);
    json["rig"] = args.out;
    PrintJson(json, "mocap calibrate");
    return Status::Ok();
  }
  std::cout << calib::FloorSummaryText(floor, lframe, options)
            << "world frame: origin on the floor at the L-frame's corner, x along its long arm, z "
               "up; wrote "
            << args.out << "\n";
  return Status::Ok();
}

}  // namespace

void AddCalibrateFloorCommand(CLI::App& calibrate, int* exit_code) {
  auto floor = std::make_shared<FloorArgs>();
  CLI::App* floor_cmd =
      calibrate.add_subcommand("floor",
                               "Set the world frame from an L-frame on the floor: origin at its "
                               "corner, x along the long arm, "
                               "z up (and the scale, for a rig calibrated without one)");
  floor_cmd
      ->add_option("--take", floor->take,
                   "take of the L-frame (detections.bin, detections.csv or frames)")
      ->check(InputFolder());
  floor_cmd->add_option("--detections", floor->detections, "2-D detections CSV of the L-frame")
      ->check(InputFile());
  floor_cmd->add_option("--rig", floor->rig, "calibrated rig file")->required()->check(InputFile());
  floor_cmd
      ->add_option("--lframe", floor->lframe,
                   "L-frame file (marker centres in mm; default: the take's lframe.yaml)")
      ->check(InputFile());
  floor_cmd->add_flag("--json", floor->json, "print the figures as JSON");
  floor_cmd->add_option("-o,--out", floor->out, "rig file to write (may be the input)")->required();
  floor_cmd->callback([floor, exit_code] {
    const Status s = RunFloor(*floor);
    *exit_code = s.ok() ? 0 : Fail("mocap calibrate floor", s);
  });
}

}  // namespace mocap::apps
