#include <fmt/format.h>
#include <sys/wait.h>

#include <chrono>
#include <cstdlib>
#include <iostream>

#include "demo.h"
#include "mocap/core/file_io.h"
#include "mocap/core/text.h"

namespace mocap::apps {

Result<std::string> DemoRunner::Step(const std::string& name, const std::string& what,
                                     const std::vector<std::string>& arguments) {
  ++step_;
  std::cout << fmt::format("[{}] {} ...", step_, what) << std::flush;
  const std::filesystem::path out = logs_ / (name + ".out");
  const std::filesystem::path log = logs_ / (name + ".log");
  std::string command = text::ShellQuote(self_);
  for (const std::string& a : arguments) command += " " + text::ShellQuote(a);
  command += " > " + text::ShellQuote(out.string()) + " 2> " + text::ShellQuote(log.string());
  const auto started = std::chrono::steady_clock::now();
  const int status = std::system(command.c_str());
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  timings_.emplace_back(what, seconds);
  if (status != 0) {
    std::cout << " FAILED\n";
    const Result<std::string> log_text = ReadInputFile(log, "log");
    std::string tail = log_text.ok() ? *log_text : std::string();
    if (tail.size() > 2000) tail = tail.substr(tail.size() - 2000);
    return InternalError(fmt::format("demo step '{}' failed (exit {}): mocap {}\n{}", what,
                                     WIFEXITED(status) ? WEXITSTATUS(status) : -1,
                                     fmt::join(arguments, " "), tail));
  }
  std::cout << fmt::format(" {:.1f} s\n", seconds);
  return ReadInputFile(out, "step output");
}

Result<nlohmann::json> DemoRunner::JsonStep(const std::string& name, const std::string& what,
                                            const std::vector<std::string>& arguments) {
  MOCAP_ASSIGN_OR_RETURN(const std::string text, Step(name, what, arguments));
  auto json = nlohmann::json::parse(text, nullptr, false);
  if (json.is_discarded()) {
    return InternalError("demo step '" + what + "' printed no JSON (see " +
                         (logs_ / (name + ".out")).string() + ")");
  }
  return json;
}

}  // namespace mocap::apps
