// A motion file read for the analysis commands: body-part trajectories of an
// optional frame range. Frames of the result count from start_frame; commands
// add start_frame back when they print frames.
#pragma once

#include <CLI/CLI.hpp>
#include <string>

#include "mocap/core/analysis/motion_library.h"
#include "motion_input.h"

namespace mocap::apps {

struct AnalysisInputOptions {
  MotionInputOptions motion;
  int start_frame = 0;  // first frame used
  int end_frame = -1;   // last frame used (inclusive); -1: the last
  bool cut() const { return start_frame > 0 || end_frame >= 0; }
};

void AddAnalysisInputOptions(CLI::App* cmd, AnalysisInputOptions* options);
Result<analysis::MotionTrajectories> LoadAnalysisInput(
    const std::string& path, const AnalysisInputOptions& options,
    TrajectoryFrame frame = TrajectoryFrame::kRoot);

// Gives `motion` the labels of a mocap6 file (with its names file and
// frames per label) or of a label CSV, whichever is named; neither: none.
Status ReadMotionLabels(const std::string& mocap6, const std::string& names, int frames_per_label,
                        const std::string& csv, analysis::MotionTrajectories* motion);

}  // namespace mocap::apps
