// `mocap reconstruct` (a take's 2-D detections to labelled markers and a
// solved skeleton), `mocap evaluate reconstruction` (against a simulated
// take's truth) and `mocap demo` (the whole session on the simulator).
#pragma once

#include <CLI/CLI.hpp>

namespace mocap::apps {

void AddReconstructCommands(CLI::App& app, int* exit_code);
void AddDemoCommand(CLI::App& app, int* exit_code);

}  // namespace mocap::apps
