// `mocap detect`: run the marker detector over the frames of a take and
// write the 2-D detections as CSV; on a simulated take, compare with truth.
#pragma once

#include <CLI/CLI.hpp>

namespace mocap::apps {

void AddDetectCommand(CLI::App& app, int* exit_code);

}  // namespace mocap::apps
