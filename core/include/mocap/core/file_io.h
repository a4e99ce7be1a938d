// Reading input files and writing output files under one policy, so that no
// command blocks on a FIFO, destroys one of its own inputs, replaces a device
// node or a symlink, or leaves a half-written file behind.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "mocap/core/status.h"

namespace mocap {

// The whole of an input file. Refuses a folder, a FIFO (which would block),
// a device or socket, and names the system's reason on failure ("permission
// denied"); `what` says what kind of file it is for the message.
Result<std::string> ReadInputFile(const std::filesystem::path& path, std::string_view what = "file");

// The same checks without reading: `path` can be opened as a regular file.
Status CheckInputFile(const std::filesystem::path& path, std::string_view what = "file");

// What an output path must not be, checked before a command does any work.
struct OutputRules {
  // Allowed extensions, lower case with the dot (".htr"); empty: any.
  std::vector<std::string> extensions = {};
  // Files the command reads: never written over (compared as files, so a
  // symlink or hard link to an input is caught too).
  std::vector<std::filesystem::path> inputs = {};
  // Folders the command reads (a take): files in them that exist when the
  // command starts are never written over; new files may be added.
  std::vector<std::filesystem::path> input_folders = {};
};

// OK when `output` may be written: its extension is allowed, it is not an
// input, not an existing file of an input folder, and it is a regular file
// (or a symlink to one) or does not exist yet. `option` names the
// command-line option for the message ("--c3d").
Status CheckOutputPath(const std::filesystem::path& output, const OutputRules& rules,
                       std::string_view option);

// Writes `content` to a temporary file beside `path` and renames it over
// `path`: a failure never leaves a half-written file under the final name
// and never destroys the previous one. A symlink at `path` is followed (its
// target is replaced, the link stays); anything there that is not a regular
// file is refused. On any failure the temporary file is removed and the
// error names `path` and the system's reason.
Status WriteFileAtomically(const std::filesystem::path& path, std::string_view content);

// The same for output written piece by piece (a large CSV). Commit() makes
// the file appear under its name; destroying an uncommitted writer removes
// the temporary file.
class AtomicFileWriter {
 public:
  static Result<AtomicFileWriter> Open(const std::filesystem::path& path);
  AtomicFileWriter(AtomicFileWriter&& other) noexcept;
  AtomicFileWriter& operator=(AtomicFileWriter&& other) noexcept;
  AtomicFileWriter(const AtomicFileWriter&) = delete;
  AtomicFileWriter& operator=(const AtomicFileWriter&) = delete;
  ~AtomicFileWriter();

  // Appends; the first failure is kept and returned by Commit as well.
  Status Write(std::string_view bytes);
  Status Commit();

 private:
  AtomicFileWriter() = default;
  void Abandon();

  int fd_ = -1;
  std::filesystem::path target_;     // where the file appears (a symlink resolved)
  std::filesystem::path temporary_;  // beside it
  std::string shown_;                // the path as the user gave it, for messages
  Status failure_;
};

}  // namespace mocap
