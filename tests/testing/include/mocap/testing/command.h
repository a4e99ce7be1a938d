// Running the `mocap` binary from a test, as a user would.
#pragma once

#include <filesystem>
#include <string>

namespace mocap::testing {

struct CommandResult {
  int exit_code = -1;
  std::string stdout_text;
  std::string stderr_text;
  std::string output;  // stdout followed by stderr
};

// Runs `binary args` through the shell and captures both streams.
CommandResult RunCommand(const std::string& binary, const std::string& args);

// 'path' quoted for the shell.
std::string ShellQuote(const std::filesystem::path& path);

}  // namespace mocap::testing
