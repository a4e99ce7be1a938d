// `mocap simulate`: film a virtual scene with a virtual rig into a take folder.
#pragma once

#include <CLI/CLI.hpp>

namespace mocap::apps {

void AddSimulateCommand(CLI::App& app, int* exit_code);

}  // namespace mocap::apps
