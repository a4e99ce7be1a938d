// `mocap cameras list`: the V4L2 and PS3 Eye cameras on this machine with
// the stable ids that rig files refer to.
#pragma once

#include <CLI/CLI.hpp>

namespace mocap::apps {

void AddCamerasCommand(CLI::App& app, int* exit_code);

}  // namespace mocap::apps
