// `mocap info`, `mocap convert`, `mocap positions`: motion files in and out.
#pragma once

#include <CLI/CLI.hpp>

namespace mocap::apps {

// Adds the subcommands to `app`; each runs when parsed and sets `*exit_code`.
void AddMotionCommands(CLI::App& app, int* exit_code);

void AddInfoCommand(CLI::App& app, int* exit_code);       // info_command.cc
void AddConvertCommand(CLI::App& app, int* exit_code);    // convert_command.cc
void AddPositionsCommand(CLI::App& app, int* exit_code);  // positions_command.cc

}  // namespace mocap::apps
