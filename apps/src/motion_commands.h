// `mocap info`, `mocap convert`, `mocap positions`: motion files in and out.
#pragma once

#include <CLI/CLI.hpp>

namespace mocap::apps {

// Adds the subcommands to `app`; each runs when parsed and sets `*exit_code`.
void AddMotionCommands(CLI::App& app, int* exit_code);

}  // namespace mocap::apps
