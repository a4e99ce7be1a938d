// File access and format dispatch for the TRC and C3D marker files.
#include <cctype>
#include <fstream>
#include <iterator>
#include <string>
#include <system_error>

#include "mocap/core/file_io.h"
#include "mocap/reconstruct/marker_files.h"

namespace mocap::reconstruct {
namespace {

namespace fs = std::filesystem;

Result<std::string> ReadBytes(const fs::path& path) {
  std::error_code ec;
  if (!fs::exists(path, ec)) return NotFoundError(path.string() + ": no such file");
  if (fs::is_directory(path, ec)) return IoError(path.string() + ": is a directory");
  std::ifstream in(path, std::ios::binary);
  if (!in) return IoError(path.string() + ": cannot open for reading");
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) return IoError(path.string() + ": read failed");
  return bytes;
}

std::string LowerExtension(const fs::path& path) {
  std::string ext = path.extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext;
}

}  // namespace

std::string_view MarkerFileFormatName(MarkerFileFormat format) {
  return format == MarkerFileFormat::kTrc ? "TRC" : "C3D";
}

Result<LoadedMarkers> ReadTrc(const fs::path& path) {
  MOCAP_ASSIGN_OR_RETURN(std::string text, ReadBytes(path));
  return ParseTrc(text, path.string());
}

Status WriteTrc(const MarkerTrajectories& trajectories, const fs::path& path,
                const TrcWriteOptions& options) {
  TrcWriteOptions named = options;
  if (named.file_name.empty()) named.file_name = path.filename().string();
  MOCAP_ASSIGN_OR_RETURN(std::string text, FormatTrc(trajectories, named));
  return WriteFileAtomically(path, text);
}

Result<LoadedMarkers> ReadC3d(const fs::path& path) {
  MOCAP_ASSIGN_OR_RETURN(std::string bytes, ReadBytes(path));
  return ParseC3d(bytes, path.string());
}

Status WriteC3d(const MarkerTrajectories& trajectories, const fs::path& path,
                const C3dWriteOptions& options) {
  MOCAP_ASSIGN_OR_RETURN(std::string bytes, FormatC3d(trajectories, options));
  return WriteFileAtomically(path, bytes);
}

bool IsMarkerFile(const fs::path& path) {
  const std::string ext = LowerExtension(path);
  return ext == ".trc" || ext == ".c3d";
}

Result<LoadedMarkers> ReadMarkerFile(const fs::path& path) {
  const std::string ext = LowerExtension(path);
  if (ext == ".trc") return ReadTrc(path);
  if (ext == ".c3d") return ReadC3d(path);
  return UnsupportedError(path.string() + ": not a marker file (expected .trc or .c3d)");
}

Status WriteMarkerFile(const MarkerTrajectories& trajectories, const fs::path& path,
                       LengthUnit unit) {
  const std::string ext = LowerExtension(path);
  if (ext == ".trc") {
    TrcWriteOptions options;
    options.unit = unit;
    return WriteTrc(trajectories, path, options);
  }
  if (ext == ".c3d") {
    C3dWriteOptions options;
    options.unit = unit;
    return WriteC3d(trajectories, path, options);
  }
  return InvalidArgumentError(path.string() + ": marker output must end in .trc or .c3d");
}

}  // namespace mocap::reconstruct
