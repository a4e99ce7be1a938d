#include "calibrate_command.h"

namespace mocap::apps {

void AddCalibrateCommand(CLI::App& app, int* exit_code) {
  CLI::App* calibrate = app.add_subcommand(
      "calibrate",
      "Calibrate cameras: intrinsics from board images, the rig from a wand wave (or one waved "
      "marker), the floor from an L-frame; compare rigs");
  calibrate->require_subcommand(1);
  AddCalibrateIntrinsicsCommand(*calibrate, exit_code);
  AddCalibrateRigCommands(*calibrate, exit_code);
  AddCalibrateFloorCommand(*calibrate, exit_code);
  AddCalibrateCompareCommand(*calibrate, exit_code);
}

}  // namespace mocap::apps
