// The report of a simulated session (`mocap demo`): every stage's figures
// as the stage's `mocap` command printed them, the recognition scored
// against the performer's true labels, and the time each stage took, as
// Markdown.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "mocap/core/analysis/motion_library.h"
#include "mocap/core/analysis/recognition.h"

namespace mocap::simulators {

struct DemoFigures {
  unsigned seed = 1;              // the simulator's
  std::string sync = "hardware";  // camera timing: hardware or free
  std::string wand_seconds;       // the wand and L-frame takes' lengths as given ("25")
  std::string lframe_seconds;
  // What each stage printed: `mocap calibrate wand|floor|compare --json`,
  // `mocap capture` (its last line is the take's summary), `mocap
  // reconstruct --json`, `mocap evaluate reconstruction --json`.
  nlohmann::json wand, floor, compare;
  std::string capture_output;
  nlohmann::json reconstruction, evaluation;
  // `mocap recognize --json` on the solved motion (its frames are the
  // evaluation's frame_offset before the truth's) and on the true motion.
  std::string recognition_method;
  nlohmann::json recognised, baseline;
  std::vector<analysis::LabelInterval> true_labels;           // the performer's, in truth frames
  int true_frames = 0;                                        // frames of the true motion
  std::vector<std::pair<std::string, double>> stage_seconds;  // per stage, in order
};

// The intervals `mocap recognize --json` printed, `offset_frames` later
// (into the truth's frames).
analysis::Recognition PrintedRecognition(const nlohmann::json& printed, int offset_frames);

// The Markdown report: a table of the stages' figures, the recognition per
// exercise on the solved and the true motion, and the stage times.
std::string DemoReportMarkdown(const DemoFigures& figures);

}  // namespace mocap::simulators
