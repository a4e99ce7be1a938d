// `mocap demo`'s pieces: its options, the runner of its `mocap` steps, and
// the stages of the session, each filling its part of the report's figures.
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "mocap/core/status.h"
#include "mocap/simulators/demo_report.h"

namespace mocap::apps {

struct DemoArgs {
  std::string out = "out/demo";
  double performer_s = 0.0;  // 0: the whole routine
  double wand_s = 25.0;
  double lframe_s = 5.0;
  unsigned seed = 1;
  std::string sync = "hardware";
};

// Runs `mocap <arguments>` as numbered, timed steps: stdout to
// logs/<name>.out, stderr to logs/<name>.log. A failed step names itself
// and shows the end of its log.
class DemoRunner {
 public:
  DemoRunner(std::string self, std::filesystem::path logs)
      : self_(std::move(self)), logs_(std::move(logs)) {}

  // What the step printed.
  Result<std::string> Step(const std::string& name, const std::string& what,
                           const std::vector<std::string>& arguments);
  // The same when only success matters.
  Status Run(const std::string& name, const std::string& what,
             const std::vector<std::string>& arguments) {
    return Step(name, what, arguments).status();
  }
  // The same, for a step that prints JSON.
  Result<nlohmann::json> JsonStep(const std::string& name, const std::string& what,
                                  const std::vector<std::string>& arguments);
  // Per step so far, what it did and its seconds.
  const std::vector<std::pair<std::string, double>>& timings() const { return timings_; }

 private:
  std::string self_;  // the mocap executable
  std::filesystem::path logs_;
  int step_ = 0;
  std::vector<std::pair<std::string, double>> timings_;
};

// The session's stages in order, into `root`: calibration (wand and
// L-frame), the performer (captured, reconstructed, evaluated), analysis
// (a library from a training performance, recognition).
Status RunCalibrationStages(const DemoArgs& args, const std::filesystem::path& root,
                            DemoRunner& runner, simulators::DemoFigures* figures);
Status RunPerformerStages(const DemoArgs& args, const std::filesystem::path& root,
                          DemoRunner& runner, simulators::DemoFigures* figures);
Status RunAnalysisStages(const DemoArgs& args, const std::filesystem::path& root,
                         DemoRunner& runner, simulators::DemoFigures* figures);

}  // namespace mocap::apps
