// `mocap live`: the live console (a capture session, real-time
// reconstruction and the browser page), see docs/live-console.md.
#pragma once

#include <CLI/CLI.hpp>

namespace mocap::apps {

void AddLiveCommand(CLI::App& app, int* exit_code);

}  // namespace mocap::apps
