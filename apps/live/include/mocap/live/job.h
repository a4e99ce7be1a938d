// A background job of the live console: a `mocap` subcommand run as a child
// process (posix_spawn), so a long solve never holds the station's threads
// and a failure in it cannot take the station down. Its stdout (the --json
// report) goes to a file; its stderr lines are the progress, kept in a log.
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "mocap/core/status.h"

namespace mocap::live {

class Job {
 public:
  // argv[0] is the executable's path.
  static Result<std::unique_ptr<Job>> Start(const std::vector<std::string>& argv,
                                            const std::filesystem::path& stdout_file,
                                            const std::filesystem::path& log_file);
  ~Job();  // a job still running is killed and reaped
  Job(const Job&) = delete;
  Job& operator=(const Job&) = delete;

  bool running() const;
  std::string last_line() const;  // the latest progress line on stderr
  // Once it has ended: its exit status (-1 for a signal) and the end of its
  // log, for the message of a failed job.
  int exit_status() const;
  std::string log_tail() const;
  void Kill();

  struct Impl;

 private:
  explicit Job(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// "round 2/3 ..." -> 0.67: the first "K/N" in a progress line, else -1.
double ProgressFraction(const std::string& line);

}  // namespace mocap::live
