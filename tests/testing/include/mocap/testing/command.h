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

// 'path' quoted for the shell (text::ShellQuote).
std::string ShellQuote(const std::filesystem::path& path);

// A fresh, empty folder under the temporary directory for one test
// ("<name>_<pid>"), removed first if a previous run left it.
std::filesystem::path ScratchDir(const std::string& name);

// The whole file as bytes; empty when it cannot be read.
std::string ReadFileText(const std::filesystem::path& path);

}  // namespace mocap::testing
