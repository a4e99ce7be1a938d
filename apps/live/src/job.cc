#include "mocap/live/job.h"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <fstream>
#include <mutex>
#include <regex>
#include <thread>

extern char** environ;

namespace mocap::live {

struct Job::Impl {
  pid_t pid = -1;
  int stderr_fd = -1;
  std::thread reader;
  mutable std::mutex mutex;
  std::string last_line;
  std::string tail;  // last few KB of stderr
  std::atomic<bool> running{true};
  int exit_status = -1;
  std::ofstream log;

  // Reads stderr to its end, then reaps the child.
  void Read() {
    char buffer[4096];
    std::string partial;
    for (;;) {
      const ssize_t n = read(stderr_fd, buffer, sizeof buffer);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) break;
      log.write(buffer, n);
      log.flush();
      std::lock_guard lock(mutex);
      tail.append(buffer, static_cast<std::size_t>(n));
      if (tail.size() > 4000) tail.erase(0, tail.size() - 4000);
      partial.append(buffer, static_cast<std::size_t>(n));
      // Progress lines end in \n, or in \r when a line is redrawn.
      std::size_t end;
      while ((end = partial.find_first_of("\r\n")) != std::string::npos) {
        if (end > 0) last_line = partial.substr(0, end);
        partial.erase(0, end + 1);
      }
    }
    close(stderr_fd);
    int status = 0;
    while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
    }
    std::lock_guard lock(mutex);  // with Kill: no signal to a reused pid
    exit_status = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    pid = -1;
    running.store(false);
  }
};

Result<std::unique_ptr<Job>> Job::Start(const std::vector<std::string>& argv,
                                        const std::filesystem::path& stdout_file,
                                        const std::filesystem::path& log_file) {
  if (argv.empty()) return InvalidArgumentError("job: no command");
  auto impl = std::make_unique<Impl>();
  impl->log.open(log_file, std::ios::binary | std::ios::trunc);
  if (!impl->log) return InternalError("job: cannot write its log " + log_file.string());
  int pipe_fds[2];
  if (pipe2(pipe_fds, O_CLOEXEC) != 0) return InternalError("job: no pipe");
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, stdout_file.c_str(),
                                   O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&actions, pipe_fds[1], STDERR_FILENO);
  posix_spawn_file_actions_addopen(&actions, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
  std::vector<char*> args;
  for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  const int error =
      posix_spawn(&impl->pid, argv[0].c_str(), &actions, nullptr, args.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  close(pipe_fds[1]);
  if (error != 0) {
    close(pipe_fds[0]);
    return InternalError("job: cannot run " + argv[0] + ": " + std::strerror(error));
  }
  impl->stderr_fd = pipe_fds[0];
  Impl* raw = impl.get();
  impl->reader = std::thread([raw] { raw->Read(); });
  return std::unique_ptr<Job>(new Job(std::move(impl)));
}

Job::Job(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

Job::~Job() {
  Kill();
  // A child that ignores SIGTERM gets SIGKILL after 2 s.
  for (int i = 0; i < 200 && impl_->running.load(); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  {
    std::lock_guard lock(impl_->mutex);
    if (impl_->pid > 0) kill(impl_->pid, SIGKILL);
  }
  if (impl_->reader.joinable()) impl_->reader.join();
}

bool Job::running() const { return impl_->running.load(); }

std::string Job::last_line() const {
  std::lock_guard lock(impl_->mutex);
  return impl_->last_line;
}

int Job::exit_status() const {
  std::lock_guard lock(impl_->mutex);
  return impl_->exit_status;
}

std::string Job::log_tail() const {
  std::lock_guard lock(impl_->mutex);
  return impl_->tail;
}

void Job::Kill() {
  std::lock_guard lock(impl_->mutex);
  if (impl_->pid > 0) kill(impl_->pid, SIGTERM);
}

double ProgressFraction(const std::string& line) {
  static const std::regex kRatio(R"((\d+)\s*/\s*(\d+))");
  std::smatch match;
  if (!std::regex_search(line, match, kRatio)) return -1.0;
  const double n = std::strtod(match[2].str().c_str(), nullptr);
  return n > 0 ? std::min(1.0, std::strtod(match[1].str().c_str(), nullptr) / n) : -1.0;
}

}  // namespace mocap::live
