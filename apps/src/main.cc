// The `mocap` command line: argument parsing and wiring only.
#include <CLI/CLI.hpp>
#include <iostream>

#include "analysis_commands.h"
#include "calibrate_command.h"
#include "cameras_command.h"
#include "capture_command.h"
#include "cli_args.h"
#include "cli_output.h"
#include "detect_command.h"
#include "dtw_command.h"
#include "live_command.h"
#include "motion_commands.h"
#include "overlay_command.h"
#include "reconstruct_command.h"
#include "report_command.h"
#include "segment_command.h"
#include "simulate_command.h"

int main(int argc, char** argv) {
  CLI::App app{
      "mocap: optical motion-capture station (capture, calibration, "
      "reconstruction, motion analysis).\nConventions (frames, units, "
      "transforms): see docs/conventions.md."};
  app.require_subcommand(1);
  app.set_version_flag("--version", "mocap 0.1.0");
  int exit_code = 0;
  mocap::apps::AddMotionCommands(app, &exit_code);
  mocap::apps::AddDtwCommand(app, &exit_code);
  mocap::apps::AddSegmentCommand(app, &exit_code);
  mocap::apps::AddAnalysisCommands(app, &exit_code);
  mocap::apps::AddReportCommand(app, &exit_code);
  mocap::apps::AddSimulateCommand(app, &exit_code);
  mocap::apps::AddOverlayCommand(app, &exit_code);
  mocap::apps::AddCamerasCommand(app, &exit_code);
  mocap::apps::AddCaptureCommand(app, &exit_code);
  mocap::apps::AddDetectCommand(app, &exit_code);
  mocap::apps::AddCalibrateCommand(app, &exit_code);
  mocap::apps::AddReconstructCommands(app, &exit_code);
  mocap::apps::AddDemoCommand(app, &exit_code);
  mocap::apps::AddLiveCommand(app, &exit_code);
  mocap::apps::InstallSafeTerminalStreams();
  return mocap::apps::RunCommandLine(app, argc, argv, exit_code);
}
