#include "motion_commands.h"

namespace mocap::apps {

void AddMotionCommands(CLI::App& app, int* exit_code) {
  AddInfoCommand(app, exit_code);
  AddConvertCommand(app, exit_code);
  AddPositionsCommand(app, exit_code);
}

}  // namespace mocap::apps
