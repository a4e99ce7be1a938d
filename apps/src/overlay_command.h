// `mocap overlay`: one camera frame of a simulated take with its 2-D truth
// drawn on it, as a PNG for looking at (the README's picture).
#pragma once

#include <CLI/CLI.hpp>

namespace mocap::apps {

void AddOverlayCommand(CLI::App& app, int* exit_code);

}  // namespace mocap::apps
