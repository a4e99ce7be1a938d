#include "mocap/testing/cli.h"

#include <unistd.h>

#include <cerrno>

namespace mocap::testing {

std::string MocapBinary() { return MOCAP_BINARY; }

CommandResult Mocap(const std::string& args) { return RunCommand(MOCAP_BINARY, args); }

std::filesystem::path TempDir() {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() /
      (std::string(program_invocation_short_name) + "_" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  return dir;
}

}  // namespace mocap::testing
