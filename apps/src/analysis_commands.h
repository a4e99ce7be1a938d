// `mocap db build`, `mocap index`, `mocap recognize`, `mocap search`: the
// analysis core over the motion database.
#pragma once

#include <CLI/CLI.hpp>

namespace mocap::apps {

// All four below.
void AddAnalysisCommands(CLI::App& app, int* exit_code);

void AddDbCommand(CLI::App& app, int* exit_code);         // db_build_command.cc
void AddIndexCommand(CLI::App& app, int* exit_code);      // index_command.cc
void AddRecognizeCommand(CLI::App& app, int* exit_code);  // recognize_command.cc
void AddSearchCommand(CLI::App& app, int* exit_code);     // search_command.cc

}  // namespace mocap::apps
