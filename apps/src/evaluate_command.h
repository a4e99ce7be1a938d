// `mocap evaluate reconstruction`: a reconstruction against a simulated
// take's truth.
#pragma once

#include <CLI/CLI.hpp>

namespace mocap::apps {

void AddEvaluateCommand(CLI::App& app, int* exit_code);

}  // namespace mocap::apps
