// `mocap segment`: the paper's segmentation (Fig. 2-4) of one body part's
// trajectory, printed as breakpoint frame indices.
#pragma once

#include <CLI/CLI.hpp>

namespace mocap::apps {

// Adds the subcommand to `app`; it runs when parsed and sets `*exit_code`.
void AddSegmentCommand(CLI::App& app, int* exit_code);

}  // namespace mocap::apps
