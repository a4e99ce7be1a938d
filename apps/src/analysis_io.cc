#include "analysis_io.h"

#include <filesystem>
#include <iostream>
#include <limits>

namespace mocap::apps {

void AddAnalysisInputOptions(CLI::App* cmd, AnalysisInputOptions* options) {
  AddMotionInputOptions(cmd, &options->motion);
  cmd->add_option("--start-frame", options->start_frame, "first frame used (0-based)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--end-frame", options->end_frame, "last frame used, inclusive (default: last)")
      ->check(CLI::Range(-1, std::numeric_limits<int>::max()));
}

Result<analysis::MotionTrajectories> LoadAnalysisInput(const std::string& path,
                                                       const AnalysisInputOptions& options,
                                                       TrajectoryFrame frame) {
  MOCAP_ASSIGN_OR_RETURN(LoadedMotion loaded, LoadMotionInput(path, options.motion));
  for (const std::string& w : loaded.warnings) std::cerr << "mocap: warning: " << w << "\n";
  MOCAP_ASSIGN_OR_RETURN(
      analysis::MotionTrajectories t,
      analysis::ExtractTrajectories(loaded.motion, std::filesystem::path(path).stem().string(),
                                    path, frame));
  const int last = options.end_frame < 0 ? t.num_frames - 1 : options.end_frame;
  if (options.start_frame > last || last >= t.num_frames) {
    return InvalidArgumentError(path + ": frame range " + std::to_string(options.start_frame) +
                                ".." + std::to_string(last) + " is not inside 0.." +
                                std::to_string(t.num_frames - 1));
  }
  if (options.start_frame > 0 || last < t.num_frames - 1) {
    const int n = last - options.start_frame + 1;
    for (auto& part : t.parts) {
      if (part.rows() > 0) part = analysis::PointSequence(part.middleRows(options.start_frame, n));
    }
    t.num_frames = n;
  }
  return t;
}

}  // namespace mocap::apps
