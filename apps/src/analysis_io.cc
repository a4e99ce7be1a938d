#include "analysis_io.h"

#include <filesystem>
#include <iostream>
#include <limits>

#include "mocap/core/analysis/labels.h"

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
  PrintWarnings(loaded);
  MOCAP_ASSIGN_OR_RETURN(
      analysis::MotionTrajectories t,
      analysis::ExtractTrajectories(loaded.motion, std::filesystem::path(path).stem().string(),
                                    path, frame));
  MOCAP_RETURN_IF_ERROR(analysis::CropFrames(options.start_frame, options.end_frame, &t));
  return t;
}

Status ReadMotionLabels(const std::string& mocap6, const std::string& names, int frames_per_label,
                        const std::string& csv, analysis::MotionTrajectories* motion) {
  if (!mocap6.empty()) {
    MOCAP_ASSIGN_OR_RETURN(
        motion->labels,
        analysis::ReadFrameLabels(mocap6, names, frames_per_label, motion->num_frames));
  } else if (!csv.empty()) {
    MOCAP_ASSIGN_OR_RETURN(motion->labels, analysis::ReadLabelCsv(csv, motion->num_frames));
  }
  return Status::Ok();
}

}  // namespace mocap::apps
