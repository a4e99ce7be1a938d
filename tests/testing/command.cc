#include "mocap/testing/command.h"

#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <atomic>
#include <cstdio>
#include <fstream>
#include <iterator>

#include "mocap/core/text.h"

namespace mocap::testing {

CommandResult RunCommand(const std::string& binary, const std::string& args) {
  static std::atomic<int> counter{0};
  CommandResult result;
  const std::filesystem::path err =
      std::filesystem::temp_directory_path() /
      ("mocap_cmd_err_" + std::to_string(getpid()) + "_" + std::to_string(counter++));
  const std::string command = binary + " " + args + " 2>" + ShellQuote(err);
  FILE* pipe = popen(command.c_str(), "r");
  if (pipe == nullptr) return result;
  std::array<char, 4096> buffer;
  std::size_t n = 0;
  while ((n = fread(buffer.data(), 1, buffer.size(), pipe)) > 0) {
    result.stdout_text.append(buffer.data(), n);
  }
  const int status = pclose(pipe);
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  std::ifstream e(err);
  result.stderr_text.assign(std::istreambuf_iterator<char>(e), {});
  std::error_code ec;
  std::filesystem::remove(err, ec);
  result.output = result.stdout_text + result.stderr_text;
  return result;
}

std::string ShellQuote(const std::filesystem::path& path) {
  return text::ShellQuote(path.string());
}

std::filesystem::path ScratchDir(const std::string& name) {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / (name + "_" + std::to_string(getpid()));
  std::error_code ec;
  std::filesystem::remove_all(dir, ec);
  std::filesystem::create_directories(dir);
  return dir;
}

std::string ReadFileText(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

}  // namespace mocap::testing
