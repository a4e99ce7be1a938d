// `mocap calibrate intrinsics|wand|points|floor|compare`: camera and rig
// calibration.
#pragma once

#include <CLI/CLI.hpp>

namespace mocap::apps {

void AddCalibrateCommand(CLI::App& app, int* exit_code);

// The subcommands AddCalibrateCommand registers under `calibrate`, one file
// each: calibrate_intrinsics_command.cc, calibrate_rig_command.cc (wand and
// points), calibrate_floor_command.cc, calibrate_compare_command.cc.
void AddCalibrateIntrinsicsCommand(CLI::App& calibrate, int* exit_code);
void AddCalibrateRigCommands(CLI::App& calibrate, int* exit_code);
void AddCalibrateFloorCommand(CLI::App& calibrate, int* exit_code);
void AddCalibrateCompareCommand(CLI::App& calibrate, int* exit_code);

}  // namespace mocap::apps
