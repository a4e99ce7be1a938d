// Command-line parsing shared by every verb: input checks and the mapping
// of CLI11's outcomes to the exit statuses of cli_output.h.
#pragma once

#include <CLI/CLI.hpp>

namespace mocap::apps {

// An input that must be a readable regular file (not a folder, FIFO or
// device); a failure is an input error (exit 1), not a usage error.
const CLI::Validator& InputFile();
// An input folder that must exist.
const CLI::Validator& InputFolder();

// Parses and runs the verb; returns the process's exit status: 0 success,
// 1 an error (including a missing or unreadable input file), 2 a usage
// error (unknown verb or option, missing or malformed argument). An
// unknown verb is answered with the nearest verb.
int RunCommandLine(CLI::App& app, int argc, char** argv, const int& verb_exit_code);

}  // namespace mocap::apps
