// A motion file read for the analysis commands: body-part trajectories of an
// optional frame range. Frames of the result count from start_frame; commands
// add start_frame back when they print frames.
#pragma once

#include <string>

#include <CLI/CLI.hpp>

#include "mocap/core/analysis/motion_library.h"
#include "motion_input.h"

namespace mocap::apps {

struct AnalysisInputOptions {
  MotionInputOptions motion;
  int start_frame = 0;   // first frame used
  int end_frame = -1;    // last frame used (inclusive); -1: the last
  bool cut() const { return start_frame > 0 || end_frame >= 0; }
};

void AddAnalysisInputOptions(CLI::App* cmd, AnalysisInputOptions* options);
Result<analysis::MotionTrajectories> LoadAnalysisInput(
    const std::string& path, const AnalysisInputOptions& options,
    TrajectoryFrame frame = TrajectoryFrame::kRoot);

}  // namespace mocap::apps
