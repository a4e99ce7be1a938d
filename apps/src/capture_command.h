// `mocap capture`: run a capture session (cameras, detection, sync) and
// record its 2-D detections to a take folder.
#pragma once

#include <CLI/CLI.hpp>

namespace mocap::apps {

void AddCaptureCommand(CLI::App& app, int* exit_code);

}  // namespace mocap::apps
