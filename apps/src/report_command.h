// `mocap report paper`: the paper's tables measured on our data.
#pragma once

#include <CLI/CLI.hpp>

namespace mocap::apps {

void AddReportCommand(CLI::App& app, int* exit_code);

}  // namespace mocap::apps
