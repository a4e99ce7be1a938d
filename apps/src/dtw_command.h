// `mocap dtw A.csv B.csv`: the DTW distance (the paper's formula (2)) between
// two point sequences stored as CSV, one point per row.
#pragma once

#include <CLI/CLI.hpp>

namespace mocap::apps {

// Adds the subcommand to `app`; it runs when parsed and sets `*exit_code`.
void AddDtwCommand(CLI::App& app, int* exit_code);

}  // namespace mocap::apps
