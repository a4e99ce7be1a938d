// Tests of the `mocap` command line: run the built binary as a user would.
// Link mocap_testing_cli (mocap_add_cli_test does).
#pragma once

#include <filesystem>
#include <string>

#include "mocap/testing/command.h"

namespace mocap::testing {

// Path of the built `mocap` binary.
std::string MocapBinary();

// Runs `mocap args` through the shell, capturing both streams.
CommandResult Mocap(const std::string& args);

// This test executable's scratch folder ("<executable>_<pid>" under the
// temporary directory), created when absent and kept between calls, so the
// tests of one executable share it.
std::filesystem::path TempDir();

}  // namespace mocap::testing
