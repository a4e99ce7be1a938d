#include "mocap/core/file_io.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <system_error>

namespace mocap {
namespace fs = std::filesystem;
namespace {

// A write failure: permission problems say so, anything else is an I/O
// error (a missing folder included), always with the system's reason.
Status WriteError(const std::string& path, std::string_view action, int errno_value) {
  const std::string message = path + ": " + std::string(action) + ": " + std::strerror(errno_value);
  if (errno_value == EACCES || errno_value == EPERM || errno_value == EROFS) {
    return PermissionDeniedError(message);
  }
  return IoError(message);
}

std::string_view FileTypeName(mode_t mode) {
  if (S_ISDIR(mode)) return "a folder";
  if (S_ISFIFO(mode)) return "a FIFO";
  if (S_ISCHR(mode)) return "a character device";
  if (S_ISBLK(mode)) return "a block device";
  if (S_ISSOCK(mode)) return "a socket";
  return "not a regular file";
}

// Opens `path` for reading as a regular file. O_NONBLOCK so that opening a
// FIFO cannot block; the descriptor is then checked with fstat.
Result<int> OpenRegularForReading(const fs::path& path, std::string_view what) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) return ErrnoError(path.string(), "cannot open " + std::string(what), errno);
  struct stat info {};
  if (::fstat(fd, &info) != 0) {
    const int err = errno;
    ::close(fd);
    return ErrnoError(path.string(), "cannot read " + std::string(what), err);
  }
  if (!S_ISREG(info.st_mode)) {
    ::close(fd);
    return IoError(path.string() + ": is " + std::string(FileTypeName(info.st_mode)) + ", expected a " +
                   std::string(what));
  }
  // Back to blocking reads for a regular file.
  (void)::fcntl(fd, F_SETFL, ::fcntl(fd, F_GETFL) & ~O_NONBLOCK);
  return fd;
}

std::string LowerExtension(const fs::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext;
}

// Where a write to `path` lands: a symlink chain resolved to its final
// target (which may not exist yet).
Result<fs::path> ResolveOutput(const fs::path& path) {
  fs::path target = path;
  for (int hops = 0; hops < 40; ++hops) {
    struct stat info {};
    if (::lstat(target.c_str(), &info) != 0) {
      if (errno == ENOENT) return target;
      return WriteError(path.string(), "cannot write", errno);
    }
    if (!S_ISLNK(info.st_mode)) {
      if (!S_ISREG(info.st_mode)) {
        return InvalidArgumentError(path.string() + ": is " + std::string(FileTypeName(info.st_mode)) +
                                    "; refusing to replace it with a file");
      }
      return target;
    }
    std::error_code ec;
    const fs::path link = fs::read_symlink(target, ec);
    if (ec) return IoError(path.string() + ": cannot read the symlink: " + ec.message());
    target = link.is_absolute() ? link : target.parent_path() / link;
  }
  return IoError(path.string() + ": too many levels of symbolic links");
}

}  // namespace

Status CheckInputFile(const fs::path& path, std::string_view what) {
  MOCAP_ASSIGN_OR_RETURN(const int fd, OpenRegularForReading(path, what));
  ::close(fd);
  return Status::Ok();
}

Result<std::string> ReadInputFile(const fs::path& path, std::string_view what) {
  MOCAP_ASSIGN_OR_RETURN(const int fd, OpenRegularForReading(path, what));
  std::string bytes;
  struct stat info {};
  if (::fstat(fd, &info) == 0 && info.st_size > 0) bytes.reserve(static_cast<std::size_t>(info.st_size));
  char buffer[65536];
  for (;;) {
    const ssize_t n = ::read(fd, buffer, sizeof buffer);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      const int err = errno;
      ::close(fd);
      return ErrnoError(path.string(), "read failed", err);
    }
    if (n == 0) break;
    bytes.append(buffer, static_cast<std::size_t>(n));
  }
  ::close(fd);
  return bytes;
}

Status CheckOutputPath(const fs::path& output, const OutputRules& rules, std::string_view option) {
  const std::string shown = std::string(option) + " " + output.string();
  if (output.empty()) return InvalidArgumentError(std::string(option) + ": empty path");
  if (!rules.extensions.empty()) {
    const std::string ext = LowerExtension(output);
    if (std::find(rules.extensions.begin(), rules.extensions.end(), ext) == rules.extensions.end()) {
      std::string allowed;
      for (const std::string& e : rules.extensions) allowed += (allowed.empty() ? "" : ", ") + e;
      return InvalidArgumentError(shown + ": expected a file ending in " + allowed);
    }
  }
  std::error_code ec;
  const bool exists = fs::exists(fs::symlink_status(output, ec));
  if (exists) {
    auto target = ResolveOutput(output);
    if (!target.ok()) return target.status().WithContext(std::string(option));
  }
  if (!exists || !fs::exists(output, ec)) return Status::Ok();  // a new file (or a dangling link)
  for (const fs::path& input : rules.inputs) {
    if (fs::equivalent(output, input, ec) && !ec) {
      return InvalidArgumentError(shown + ": is an input of this command (" + input.string() +
                                  "); refusing to write over it");
    }
  }
  const fs::path output_folder = fs::canonical(output, ec).parent_path();
  if (ec) return Status::Ok();
  for (const fs::path& folder : rules.input_folders) {
    // The folder itself or any folder inside it (a take's frames/).
    for (fs::path inside = output_folder; !inside.empty(); inside = inside.parent_path()) {
      std::error_code folder_ec;
      if (fs::equivalent(inside, folder, folder_ec) && !folder_ec) {
        return InvalidArgumentError(shown + ": is a file of the take being read (" + folder.string() +
                                    "); refusing to write over it, write elsewhere");
      }
      if (inside == inside.root_path()) break;
    }
  }
  return Status::Ok();
}

Result<AtomicFileWriter> AtomicFileWriter::Open(const fs::path& path) {
  MOCAP_ASSIGN_OR_RETURN(fs::path target, ResolveOutput(path));
  AtomicFileWriter writer;
  writer.shown_ = path.string();
  writer.target_ = target;
  writer.temporary_ = target;
  writer.temporary_ += ".partial";
  // The new file gets the mode of the one it replaces, else 0666 & ~umask.
  mode_t mode = 0666;
  struct stat info {};
  if (::stat(target.c_str(), &info) == 0) mode = info.st_mode & 07777;
  // O_NOFOLLOW: a symlink planted at the temporary name is not followed.
  writer.fd_ = ::open(writer.temporary_.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_NOFOLLOW | O_CLOEXEC, mode);
  if (writer.fd_ < 0) return WriteError(path.string(), "cannot create the file", errno);
  return writer;
}

AtomicFileWriter::AtomicFileWriter(AtomicFileWriter&& other) noexcept
    : fd_(std::exchange(other.fd_, -1)),
      target_(std::move(other.target_)),
      temporary_(std::move(other.temporary_)),
      shown_(std::move(other.shown_)),
      failure_(std::move(other.failure_)) {}

AtomicFileWriter& AtomicFileWriter::operator=(AtomicFileWriter&& other) noexcept {
  if (this != &other) {
    Abandon();
    fd_ = std::exchange(other.fd_, -1);
    target_ = std::move(other.target_);
    temporary_ = std::move(other.temporary_);
    shown_ = std::move(other.shown_);
    failure_ = std::move(other.failure_);
  }
  return *this;
}

AtomicFileWriter::~AtomicFileWriter() { Abandon(); }

void AtomicFileWriter::Abandon() {
  if (fd_ < 0) return;
  ::close(fd_);
  fd_ = -1;
  ::unlink(temporary_.c_str());
}

Status AtomicFileWriter::Write(std::string_view bytes) {
  if (!failure_.ok()) return failure_;
  if (fd_ < 0) return FailedPreconditionError(shown_ + ": the file is already committed or abandoned");
  while (!bytes.empty()) {
    const ssize_t n = ::write(fd_, bytes.data(), bytes.size());
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      failure_ = WriteError(shown_, "write failed (nothing was written under this name)", errno);
      Abandon();
      return failure_;
    }
    bytes.remove_prefix(static_cast<std::size_t>(n));
  }
  return Status::Ok();
}

Status AtomicFileWriter::Commit() {
  if (!failure_.ok()) return failure_;
  if (fd_ < 0) return FailedPreconditionError(shown_ + ": the file is already committed or abandoned");
  // Errors of delayed allocation (a full disk on NFS or ext4) show at close.
  const int closed = ::close(fd_);
  const int close_errno = errno;
  fd_ = -1;
  if (closed != 0) {
    ::unlink(temporary_.c_str());
    failure_ = WriteError(shown_, "write failed (nothing was written under this name)", close_errno);
    return failure_;
  }
  if (::rename(temporary_.c_str(), target_.c_str()) != 0) {
    const int err = errno;
    ::unlink(temporary_.c_str());
    failure_ = WriteError(shown_, "cannot replace with the new file", err);
    return failure_;
  }
  return Status::Ok();
}

Status WriteFileAtomically(const fs::path& path, std::string_view content) {
  MOCAP_ASSIGN_OR_RETURN(AtomicFileWriter writer, AtomicFileWriter::Open(path));
  MOCAP_RETURN_IF_ERROR(writer.Write(content));
  return writer.Commit();
}

}  // namespace mocap
