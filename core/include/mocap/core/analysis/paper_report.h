// The paper's experiments on our data (`mocap report paper`): Table 1
// (clustering of the library), Table 2 (automatic indexing of a held-out
// motion) and per-frame recognition accuracy of each method against the
// held-out motion's labels, as Markdown and JSON, plus what the plots show.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

#include "mocap/core/analysis/motion_library.h"
#include "mocap/core/analysis/recognition.h"
#include "mocap/core/status.h"

namespace mocap::analysis {

// File names of the plots, relative to the report's folder.
inline constexpr std::string_view kSegmentedTrajectoryPlot = "segmented_trajectory.png";
inline constexpr std::string_view kSymbolTablePlot = "symbol_table.png";

struct PaperReport {
  // Ends with a section linking the two plots (kSegmentedTrajectoryPlot,
  // kSymbolTablePlot), which the caller draws from `repaired` and
  // `recognition`.
  std::string markdown;
  nlohmann::json json;   // db, test, table1, table2, recognition (per method)
  SymbolTable repaired;  // the held-out motion's symbol table after repair
  // Nearest-reference recognition of the held-out motion; empty when it is
  // unlabelled or the library has no references.
  Recognition recognition;
};

// `db_name` and `test_name` are the paths the report names. Labels of `test`
// (may be empty) are the truth the recognition is scored against.
Result<PaperReport> BuildPaperReport(const MotionLibrary& library, const MotionTrajectories& test,
                                     std::string_view db_name, std::string_view test_name);

}  // namespace mocap::analysis
