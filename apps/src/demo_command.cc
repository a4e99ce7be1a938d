// `mocap demo`: the whole session on the simulator, each stage run as the
// `mocap` subcommand a user would type (so the demo exercises exactly what
// the README documents), ending with a report of every stage's figures.
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>

#include "demo.h"
#include "mocap/core/file_io.h"
#include "mocap/core/status.h"
#include "mocap/simulators/demo_report.h"
#include "reconstruct_command.h"

namespace mocap::apps {
namespace {

namespace fs = std::filesystem;

int RunDemo(const DemoArgs& args, const std::string& self) {
  const fs::path root = args.out;
  std::error_code ec;
  if (fs::exists(root) && !fs::is_empty(root, ec)) {
    std::cerr << "mocap demo: error: " << root.string()
              << " exists and is not empty; nothing recorded is overwritten: remove it or pass "
                 "another --out\n";
    return 1;
  }
  const fs::path logs = root / "logs";
  fs::create_directories(logs, ec);
  if (ec) {
    std::cerr << "mocap demo: error: cannot create " << logs.string() << ": " << ec.message()
              << "\n";
    return 1;
  }
  auto fail = [](const Status& s) {
    std::cerr << "mocap demo: error: " << s.message() << "\n";
    return 1;
  };
  std::cout << "mocap demo: a six-camera session on the simulator into " << root.string()
            << " (no hardware)\n";
  DemoRunner runner(self, logs);
  simulators::DemoFigures figures;
  figures.seed = args.seed;
  figures.sync = args.sync;
  for (auto* stages : {&RunCalibrationStages, &RunPerformerStages, &RunAnalysisStages}) {
    if (Status s = stages(args, root, runner, &figures); !s.ok()) return fail(s);
  }
  figures.stage_seconds = runner.timings();
  const std::string report = simulators::DemoReportMarkdown(figures);
  if (Status s = WriteFileAtomically(root / "report.md", report); !s.ok()) return fail(s);
  std::cout << "\n" << report << "\nreport: " << (root / "report.md").string() << "\n";
  return 0;
}

}  // namespace

void AddDemoCommand(CLI::App& app, int* exit_code) {
  auto args = std::make_shared<DemoArgs>();
  CLI::App* cmd = app.add_subcommand(
      "demo",
      "the whole session on the simulator: wand and L-frame calibration, the calisthenics routine "
      "captured through the pipeline, reconstruction, HTR, recognition, and a report");
  cmd->add_option("--out", args->out, "output folder (must not exist or be empty)")
      ->capture_default_str();
  cmd->add_option("--seconds", args->performer_s,
                  "seconds of the routine to capture (0 = all, about 58)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1000.0));
  cmd->add_option("--wand-seconds", args->wand_s, "seconds of wand wave")
      ->capture_default_str()
      ->check(CLI::Range(5.0, 600.0));
  cmd->add_option("--lframe-seconds", args->lframe_s, "seconds of L-frame")
      ->capture_default_str()
      ->check(CLI::Range(0.5, 60.0));
  cmd->add_option("--seed", args->seed, "simulator seed")->capture_default_str();
  cmd->add_option("--sync", args->sync, "camera timing: hardware or free")
      ->capture_default_str()
      ->check(CLI::IsMember({"hardware", "free"}));
  cmd->callback([args, exit_code] {
    std::error_code ec;
    const fs::path self = fs::read_symlink("/proc/self/exe", ec);
    if (ec) {
      std::cerr << "mocap demo: error: cannot find the mocap executable (/proc/self/exe): "
                << ec.message() << "\n";
      *exit_code = 1;
      return;
    }
    *exit_code = RunDemo(*args, self.string());
  });
}

}  // namespace mocap::apps
