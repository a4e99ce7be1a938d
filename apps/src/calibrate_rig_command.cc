// `mocap calibrate wand|points`: rig calibration from a wand wave or one
// waved marker; writes the rig and its quality report.
#include <filesystem>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "calibrate_command.h"
#include "calibrate_rig.h"
#include "cli_args.h"
#include "cli_output.h"
#include "mocap/calib/calibration_report.h"
#include "mocap/calib/wand_identification.h"
#include "mocap/core/file_io.h"

namespace mocap::apps {
namespace {

namespace fs = std::filesystem;

Status CheckRigSolveArgs(const RigSolveArgs& args) {
  if (args.take.empty() == args.detections.empty()) {
    return InvalidArgumentError("give exactly one of --take DIR and --detections CSV");
  }
  OutputRules rules{.extensions = {".yaml", ".yml"}};
  for (const std::string* input : {&args.detections, &args.intrinsics, &args.wand}) {
    if (!input->empty()) rules.inputs.emplace_back(*input);
  }
  if (!args.take.empty()) rules.input_folders.emplace_back(args.take);
  return CheckOutputPath(args.out, rules, "-o");
}

calib::RigSolveOptions SolveOptions(const RigSolveArgs& args, std::size_t camera_count) {
  calib::RigSolveOptions options;
  options.refine_intrinsics = args.refine_intrinsics;
  options.refine_distortion = args.refine_distortion;
  if (args.shared_lens) options.lens_groups.assign(camera_count, 0);
  options.min_frames_per_camera = args.min_frames;
  options.threads = args.threads;
  options.progress = ProgressPrinter(args.quiet || args.json);
  return options;
}

fs::path ReportDir(const RigSolveArgs& args) {
  if (!args.report.empty()) return args.report;
  fs::path out(args.out);
  return out.parent_path() / (out.stem().string() + "_report");
}

// The rig, the report and the summary (or JSON, with the wand identification
// in wand mode).
Status WriteResults(const RigSolveArgs& args, const RigInputs& inputs,
                    calib::RigCalibrationResult& result,
                    const std::vector<calib::MarkerObservation>& observations,
                    const nlohmann::json* identification) {
  result.rig.provenance["intrinsics_from"] = inputs.intrinsics_from;
  result.rig.provenance["detections"] = inputs.detections.source;
  const fs::path report = ReportDir(args);
  MOCAP_RETURN_IF_ERROR(calib::WriteCalibrationReport(result, observations, report));
  MOCAP_RETURN_IF_ERROR(calib::WriteRig(result.rig, args.out));
  if (args.json) {
    nlohmann::json json = calib::CalibrationReportJson(result);
    json["rig"] = args.out;
    json["report"] = (report / "report.md").string();
    if (identification != nullptr) json["identification"] = *identification;
    PrintJson(json, "mocap calibrate");
  } else {
    std::cout << calib::CalibrationSummaryText(result) << "wrote " << args.out << " and the report "
              << (report / "report.md").string() << "\n";
  }
  return Status::Ok();
}

Status RunRigSolve(const std::string& command, const RigSolveArgs& args) {
  MOCAP_RETURN_IF_ERROR(CheckRigSolveArgs(args));
  MOCAP_ASSIGN_OR_RETURN(RigInputs inputs, LoadRigInputs(args, "mocap calibrate " + command));
  calib::RigSolveOptions options = SolveOptions(args, inputs.ids.size());
  std::vector<calib::MarkerObservation> observations;
  if (command == "wand") {
    MOCAP_ASSIGN_OR_RETURN(const calib::WandGeometry wand, LoadWand(args));
    const calib::WandIdentification found =
        calib::IdentifyWand(inputs.frames, static_cast<int>(inputs.ids.size()), wand);
    if (!args.quiet && !args.json) std::cerr << calib::WandIdentificationText(found, inputs.ids);
    observations = found.observations;
    MOCAP_ASSIGN_OR_RETURN(
        calib::RigCalibrationResult result,
        calib::CalibrateRigFromWand(inputs.cameras, observations, wand, options));
    const nlohmann::json identification = calib::WandIdentificationJson(found, inputs.ids);
    return WriteResults(args, inputs, result, observations, &identification);
  }
  if (!args.scale.empty()) MOCAP_RETURN_IF_ERROR(ApplyScale(args.scale, inputs.ids, &options));
  observations = calib::SingleMarkerObservations(inputs.frames);
  MOCAP_ASSIGN_OR_RETURN(calib::RigCalibrationResult result,
                         calib::CalibrateRigFromPoints(inputs.cameras, observations, options));
  return WriteResults(args, inputs, result, observations, nullptr);
}

}  // namespace

void AddCalibrateRigCommands(CLI::App& calibrate, int* exit_code) {
  auto wand = std::make_shared<RigSolveArgs>();
  CLI::App* wand_cmd =
      calibrate.add_subcommand("wand",
                               "Rig calibration from a wand wave: finds the wand in every camera, "
                               "initialises the cameras from "
                               "pairwise essential matrices, solves one bundle adjustment (Ceres) "
                               "with outlier rejection; writes "
                               "the rig and a quality report");
  AddRigSolveOptions(wand_cmd, wand);
  wand_cmd
      ->add_option("--wand", wand->wand,
                   "wand file (marker positions in mm; default: the take's wand.yaml)")
      ->check(InputFile());
  wand_cmd->callback([wand, exit_code] {
    const Status s = RunRigSolve("wand", *wand);
    *exit_code = s.ok() ? 0 : Fail("mocap calibrate wand", s);
  });

  auto points = std::make_shared<RigSolveArgs>();
  CLI::App* points_cmd = calibrate.add_subcommand(
      "points",
      "Rig calibration from one waved marker or LED (frames where a camera sees exactly one blob); "
      "the scale comes from --scale or later from `mocap calibrate floor`");
  AddRigSolveOptions(points_cmd, points);
  points_cmd->add_option(
      "--scale", points->scale,
      "CAM_A,CAM_B,MM: the distance between two cameras' centres, for a metric rig");
  points_cmd->callback([points, exit_code] {
    const Status s = RunRigSolve("points", *points);
    *exit_code = s.ok() ? 0 : Fail("mocap calibrate points", s);
  });
}

}  // namespace mocap::apps
