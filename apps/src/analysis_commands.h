// `mocap db build`, `mocap index`, `mocap recognize`, `mocap search`: the
// analysis core over the motion database.
#pragma once

#include <CLI/CLI.hpp>

namespace mocap::apps {

void AddAnalysisCommands(CLI::App& app, int* exit_code);

}  // namespace mocap::apps
