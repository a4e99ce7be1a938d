#include "detect_command.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

#include "cli_args.h"
#include "cli_output.h"
#include "mocap/capture/recording.h"
#include "mocap/core/file_io.h"
#include "mocap/simulators/detection_truth.h"
#include "take_detections.h"

namespace mocap::apps {
namespace {

namespace fs = std::filesystem;

struct DetectArgs {
  std::string take;
  std::string out;
  double threshold_dn = 0.0;  // 0 = automatic
  double min_area_px = 2.0;
  double min_roundness = 0.5;
  bool split = false;
  double match_px = 1.5;
};

constexpr std::string_view kCommand = "mocap detect";

int RunDetect(const DetectArgs& args) {
  const fs::path take(args.take);
  if (Status s = CheckOutputPath(args.out, {.extensions = {".csv"}, .input_folders = {take}}, "-o");
      !s.ok()) {
    return Fail(kCommand, s);
  }
  capture::DetectorOptions detector;
  if (args.threshold_dn > 0) {
    detector.threshold_mode = capture::ThresholdMode::kFixed;
    detector.threshold_dn = args.threshold_dn;
  }
  detector.min_area_px = args.min_area_px;
  detector.min_roundness = args.min_roundness;
  detector.split_merged_blobs = args.split;
  auto detected = DetectTakeFrames(take, detector);
  if (!detected.ok()) return Fail(kCommand, detected.status());
  PrintTakeWarnings(*detected, "mocap detect");
  const std::vector<capture::FrameSet>& sets = detected->sets;
  const std::vector<CameraId>& ids = detected->cameras;
  if (Status s = capture::WriteDetectionsCsv(args.out, sets, ids, detected->origin); !s.ok())
    return Fail(kCommand, s);
  std::int64_t blobs = 0;
  std::int64_t frames = 0;
  for (const auto& set : sets) {
    for (const auto& slot : set.cameras) {
      if (!slot.present) continue;
      ++frames;
      blobs += static_cast<std::int64_t>(slot.detections.blobs.size());
    }
  }
  std::cout << fmt::format("wrote {}: {} frame sets, {} frames, {} blobs\n", args.out, sets.size(),
                           frames, blobs);

  // A simulated take knows where every marker really is.
  if (!fs::exists(take / "truth_2d.csv")) return 0;
  auto scored = simulators::ScoreDetections(sets, ids, take, args.match_px);
  if (!scored.ok()) return Fail(kCommand, scored.status());
  const simulators::DetectionScore& score = *scored;
  std::cout << fmt::format(
      "against the take's truth: {} of {} markers found within {:g} px ({:.1f}%), centroid error "
      "RMS {:.4f} px, max {:.4f} px; {} blobs are not markers (strobes, reflections, merges)\n",
      score.found, score.markers, args.match_px, score.found_percent(), score.rms_error_px,
      score.max_error_px, score.blobs - score.found);
  return 0;
}

}  // namespace

void AddDetectCommand(CLI::App& app, int* exit_code) {
  auto args = std::make_shared<DetectArgs>();
  CLI::App* cmd = app.add_subcommand(
      "detect",
      "Run the marker detector (and frame-set synchronisation) over the frames of a take "
      "(mocap simulate's, or mocap capture --frames') and write the detections as CSV; on a "
      "simulated take, also report the centroid error against its 2-D truth");
  cmd->add_option("take", args->take, "take folder with frames.csv and frames/")
      ->required()
      ->check(InputFolder());
  cmd->add_option("-o,--out", args->out, "detections CSV to write")->required();
  cmd->add_option("--threshold-dn", args->threshold_dn,
                  "fixed threshold in DN (8-bit scale); default automatic (background + 6 sigma)")
      ->check(CLI::Range(0.0, 65535.0));
  cmd->add_option("--min-area", args->min_area_px, "smallest blob, pixels")
      ->check(CLI::Range(0.0, 1e6))
      ->capture_default_str();
  cmd->add_option("--min-roundness", args->min_roundness, "minor / major axis, 0-1")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  cmd->add_flag("--split", args->split, "split blobs of two touching markers");
  cmd->add_option("--match-px", args->match_px,
                  "truth comparison: largest distance to count a marker found, pixels")
      ->check(CLI::Range(0.01, 100.0))
      ->capture_default_str();
  cmd->callback([args, exit_code] { *exit_code = RunDetect(*args); });
}

}  // namespace mocap::apps
