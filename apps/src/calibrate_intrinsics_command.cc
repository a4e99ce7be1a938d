// `mocap calibrate intrinsics`: one camera's intrinsics from images of a
// chessboard or ChArUco board, written as a one-camera rig file.
#include <fmt/format.h>

#include <filesystem>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "calibrate_command.h"
#include "cli_output.h"
#include "mocap/calib/intrinsic_calibration.h"
#include "mocap/calib/intrinsic_report.h"
#include "mocap/calib/rig.h"
#include "mocap/core/file_glob.h"
#include "mocap/core/file_io.h"

namespace mocap::apps {
namespace {

namespace fs = std::filesystem;

struct IntrinsicsArgs {
  std::vector<std::string> images;
  std::string pattern;
  double square_mm = 0.0;
  std::string camera_id = "camera";
  bool rational = false;
  bool json = false;
  double max_view_rms_px = calib::IntrinsicOptions{}.max_view_rms_px;
  int min_views = calib::IntrinsicOptions{}.min_views;
  std::string out;
};

constexpr std::string_view kCommand = "mocap calibrate intrinsics";

Status RunCalibrateIntrinsics(const IntrinsicsArgs& args) {
  if (args.camera_id.empty()) return InvalidArgumentError("--camera-id must not be empty");
  MOCAP_RETURN_IF_ERROR(CheckOutputPath(args.out, {.extensions = {".yaml", ".yml"}}, "-o"));
  MOCAP_ASSIGN_OR_RETURN(const calib::CalibrationPattern pattern,
                         calib::ParseCalibrationPattern(args.pattern, args.square_mm));
  std::vector<fs::path> images;
  for (const std::string& glob : args.images) {
    MOCAP_ASSIGN_OR_RETURN(const std::vector<fs::path> expanded, ExpandFileGlob(glob));
    images.insert(images.end(), expanded.begin(), expanded.end());
  }
  calib::IntrinsicOptions options;
  options.rational_model = args.rational;
  options.max_view_rms_px = args.max_view_rms_px;
  options.min_views = args.min_views;
  if (!args.json) std::cerr << fmt::format("calibrating from {} images...\n", images.size());
  MOCAP_ASSIGN_OR_RETURN(const calib::IntrinsicResult result,
                         calib::CalibrateIntrinsics(images, pattern, options));
  const CameraId id(args.camera_id);
  MOCAP_RETURN_IF_ERROR(calib::WriteRig(
      calib::IntrinsicRig(result, id, args.pattern, args.square_mm, images.size()), args.out));
  if (args.json) {
    nlohmann::json json = calib::IntrinsicResultJson(result, id, args.rational);
    json["output"] = args.out;
    // The camera id and paths are bytes from the command line (cli_output.h).
    PrintJson(json, kCommand);
  } else {
    std::cout << calib::IntrinsicSummaryText(result, id, args.rational) << "; wrote " << args.out
              << "\n";
  }
  return Status::Ok();
}

}  // namespace

void AddCalibrateIntrinsicsCommand(CLI::App& calibrate, int* exit_code) {
  auto args = std::make_shared<IntrinsicsArgs>();
  CLI::App* cmd = calibrate.add_subcommand(
      "intrinsics",
      "Calibrate one camera's intrinsics (pinhole + OpenCV distortion) from images of a chessboard "
      "or ChArUco board, and write them as a one-camera rig file (cam_from_world identity); prints "
      "the error of every view");
  cmd->add_option("--images", args->images,
                  "image files; quote a pattern such as 'calib/*.png' (* and ? in the file name) "
                  "and it is expanded here, sorted")
      ->required()
      ->expected(1, -1);
  cmd->add_option(
         "--pattern", args->pattern,
         "board: chessboard:COLSxROWS (inner corners, e.g. chessboard:9x6) or "
         "charuco:COLSxROWS[:DICT] (squares, e.g. charuco:5x7:DICT_4X4_50; markers 0.75 of "
         "a square)")
      ->required();
  cmd->add_option("--square-mm", args->square_mm, "side of one board square, millimetres")
      ->required();
  cmd->add_option("--camera-id", args->camera_id, "camera id to write in the rig file")
      ->capture_default_str();
  cmd->add_flag("--rational", args->rational, "also solve the rational distortion terms k4-k6");
  cmd->add_option("--max-view-rms", args->max_view_rms_px,
                  "reject views whose reprojection error exceeds this (pixels) and 3x the median, "
                  "then solve again")
      ->capture_default_str();
  cmd->add_option("--min-views", args->min_views, "fewest usable views to accept")
      ->capture_default_str();
  cmd->add_flag("--json", args->json, "print the result as JSON instead of the table");
  cmd->add_option("-o,--out", args->out, "rig YAML file to write (only on success)")->required();
  cmd->callback([args, exit_code] {
    const Status s = RunCalibrateIntrinsics(*args);
    *exit_code = s.ok() ? 0 : Fail(kCommand, s);
  });
}

}  // namespace mocap::apps
