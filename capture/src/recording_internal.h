// Helpers the recording sources share (recording.cc: detections.bin and the
// take folder; session_text.cc: session.txt; detections_csv.cc: the CSV).
// Private to capture.
#pragma once

#include <algorithm>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <system_error>

#include "mocap/capture/recording.h"
#include "mocap/core/text.h"

namespace mocap::capture::recording_internal {

constexpr int kMaxCameras = 256;

// --- Times -------------------------------------------------------------------

inline std::int64_t HostNs(HostTime t) {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(t.time_since_epoch()).count();
}
inline HostTime HostFromNs(std::int64_t ns) {
  return HostTime(std::chrono::duration_cast<HostClock::duration>(std::chrono::nanoseconds(ns)));
}
// origin + offset, false on overflow (file values are untrusted).
inline bool AddNs(std::int64_t origin_ns, std::int64_t offset_ns, std::int64_t* sum_ns) {
  return !__builtin_add_overflow(origin_ns, offset_ns, sum_ns);
}

// --- Text --------------------------------------------------------------------

inline bool ParseI64(std::string_view field, std::int64_t* value) {
  long long parsed = 0;
  if (!text::ParseInt(field, &parsed)) return false;
  *value = parsed;
  return true;
}

// Shortest text that reads back to the same value.
template <typename T>
void AppendShortest(std::string& out, T value) {
  char buffer[64];
  auto [ptr, ec] = std::to_chars(buffer, buffer + sizeof(buffer), value);
  out.append(buffer, ec == std::errc() ? ptr : buffer);
}

inline void AppendI64(std::string& out, std::int64_t value) {
  char buffer[24];
  auto [ptr, ec] = std::to_chars(buffer, buffer + sizeof(buffer), value);
  out.append(buffer, ec == std::errc() ? ptr : buffer);
}

// What a camera id may be: it is a CSV field and a session.txt value.
inline bool CameraIdUsable(const std::string& id) {
  if (id.empty() || id.front() == ' ' || id.back() == ' ') return false;
  return std::all_of(id.begin(), id.end(),
                     [](char c) { return c >= 0x20 && c < 0x7F && c != ',' && c != '"'; });
}

// --- Files (recording.cc) ----------------------------------------------------

// The file's bytes, but no more than max_bytes + 1 of them: a caller that
// gets more than max_bytes knows the file is too large without reading it all.
Result<std::string> ReadFileLimited(const std::filesystem::path& path, std::int64_t max_bytes);

// --- session.txt (session_text.cc) -------------------------------------------

// session.txt but its last lines, which RecordingWriter::Close rewrites.
std::string SessionTextBody(const SessionInfo& session);
std::string SessionTextCompletion(bool complete, std::optional<std::int64_t> frame_sets);

}  // namespace mocap::capture::recording_internal
