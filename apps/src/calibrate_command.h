// `mocap calibrate intrinsics|wand|points|floor`: camera and rig calibration.
#pragma once

#include <CLI/CLI.hpp>

namespace mocap::apps {

void AddCalibrateCommand(CLI::App& app, int* exit_code);

// `mocap calibrate intrinsics` (calibrate_intrinsics_command.cc), registered
// by AddCalibrateCommand under its `calibrate` subcommand.
void AddCalibrateIntrinsicsCommand(CLI::App& calibrate, int* exit_code);

}  // namespace mocap::apps
