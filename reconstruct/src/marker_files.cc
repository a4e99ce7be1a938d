// File access and format dispatch for the TRC and C3D marker files.
#include "mocap/reconstruct/marker_files.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <fstream>
#include <iterator>
#include <string>
#include <system_error>
#include <vector>

#include "mocap/core/file_io.h"
#include "mocap/core/text.h"

namespace mocap::reconstruct {
namespace {

namespace fs = std::filesystem;

Result<std::string> ReadBytes(const fs::path& path) { return ReadInputFile(path); }

std::string LowerExtension(const fs::path& path) {
  std::string ext = path.extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext;
}

// "12 analog channels (Fx1, Fy1, Fz1, ...)".
std::string AnalogChannels(const LoadedMarkers& source) {
  std::string out = std::to_string(source.analog_channels) + " analog channel" +
                    (source.analog_channels == 1 ? "" : "s");
  const std::vector<std::string>& labels = source.analog.labels;
  if (!labels.empty()) {
    out += " (";
    for (std::size_t i = 0; i < labels.size() && i < 6; ++i) out += (i > 0 ? ", " : "") + labels[i];
    out += labels.size() > 6 ? ", ...)" : ")";
  }
  return out;
}

// What a C3D written from a TRC says about time: frame k (from 0) of the
// file is at (first_frame - 1 + k) / rate. The TRC's Time column decides
// where it is a regular grid (downsampled files step by several DataRate
// frames); else DataRate and Frame# do, and the warnings say how far the
// times move.
struct C3dTiming {
  double rate_hz;
  int first_frame;
  std::vector<std::string> warnings;
};

C3dTiming TimingForC3d(const LoadedMarkers& source, const std::string& out) {
  const MarkerTrajectories& t = source.trajectories;
  C3dTiming timing{t.frame_rate_hz, t.first_frame_number, {}};
  const std::vector<double>& times = source.frame_times_s;
  const auto n = static_cast<std::size_t>(t.num_frames);
  if (times.size() != n || n == 0) return timing;
  // Rows with a time; rows without one have nothing to keep.
  std::vector<std::size_t> timed;
  for (std::size_t i = 0; i < n; ++i) {
    if (std::isfinite(times[i])) timed.push_back(i);
  }
  if (timed.empty()) return timing;
  const std::size_t a = timed.front(), b = timed.back();
  double rate_hz = t.frame_rate_hz;
  if (b > a) {
    const double step_s = (times[b] - times[a]) / static_cast<double>(b - a);
    if (step_s > 0) {
      // A whole number of DataRate frames per row (downsampled), else 1/step.
      const double frames_per_row = step_s * t.frame_rate_hz;
      const double whole = std::round(frames_per_row);
      rate_hz = whole >= 1 && std::abs(frames_per_row - whole) < 0.1 ? t.frame_rate_hz / whole
                                                                     : 1.0 / step_s;
    }
  }
  // On the grid: within a quarter frame (times written rounded to the ms).
  const double start = times[a] - static_cast<double>(a) / rate_hz;
  bool regular = true;
  for (std::size_t i : timed) {
    regular &= std::abs(times[i] - (start + static_cast<double>(i) / rate_hz)) <= 0.25 / rate_hz;
  }
  const double start_frames = start * rate_hz;
  const double first = std::round(start_frames) + 1;
  if (regular && std::abs(start_frames - (first - 1)) <= 0.25 && first >= 0 && first <= 65535) {
    timing.rate_hz = rate_hz;
    timing.first_frame = static_cast<int>(first);
    if (rate_hz != t.frame_rate_hz) {
      timing.warnings.push_back(
          out + ": the Time column steps by " + text::FormatSignificant(1.0 / rate_hz, 9) +
          " s where DataRate " + text::FormatSignificant(t.frame_rate_hz, 9) + " Hz steps by " +
          text::FormatSignificant(1.0 / t.frame_rate_hz, 9) + " s: the C3D is written at " +
          text::FormatSignificant(rate_hz, 9) + " Hz, keeping the times");
    }
    const std::vector<long long>& numbers = source.frame_numbers;
    for (std::size_t i = 0; i < numbers.size(); ++i) {
      if (numbers[i] != timing.first_frame + static_cast<long long>(i)) {
        timing.warnings.push_back(
            out + ": Frame# " + std::to_string(numbers[i]) + " (row " + std::to_string(i + 1) +
            ") becomes C3D frame " +
            std::to_string(timing.first_frame + static_cast<long long>(i)) +
            ": C3D numbers frames consecutively from the time (frame 1 at 0 s)");
        break;
      }
    }
    return timing;
  }
  // Not representable: DataRate and Frame# as before, and how far times move.
  double worst_s = 0;
  std::size_t worst_row = 0;
  for (std::size_t i : timed) {
    const double c3d_s = (timing.first_frame - 1 + static_cast<double>(i)) / timing.rate_hz;
    if (std::abs(c3d_s - times[i]) > worst_s) {
      worst_s = std::abs(c3d_s - times[i]);
      worst_row = i;
    }
  }
  if (worst_s > 0.25 / timing.rate_hz) {
    timing.warnings.push_back(
        out + ": the Time column is not a regular grid that C3D can hold (" +
        (regular ? "its first time " + text::FormatSignificant(start, 9) + " s is between frames"
                 : std::string("uneven steps")) +
        "); the C3D has frames at DataRate " + text::FormatSignificant(timing.rate_hz, 9) +
        " Hz from Frame# " + std::to_string(timing.first_frame) + ", which moves row " +
        std::to_string(worst_row + 1) + " from " + text::FormatSignificant(times[worst_row], 9) +
        " s to " +
        text::FormatSignificant(
            (timing.first_frame - 1 + static_cast<double>(worst_row)) / timing.rate_hz, 9) +
        " s");
  }
  return timing;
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

Result<std::vector<std::string>> WriteMarkerFile(const LoadedMarkers& source, const fs::path& path,
                                                 LengthUnit unit) {
  const std::string ext = LowerExtension(path);
  const std::string out = path.string();
  const MarkerTrajectories& t = source.trajectories;
  const auto frames = static_cast<std::size_t>(t.num_frames);
  std::vector<std::string> warnings;
  const bool from_c3d = source.format == MarkerFileFormat::kC3d;
  if (ext == ".trc") {
    TrcWriteOptions options;
    options.unit = unit;
    if (!from_c3d && source.frame_numbers.size() == frames &&
        source.frame_times_s.size() == frames) {
      options.frame_numbers = source.frame_numbers;
      options.frame_times_s = source.frame_times_s;
    }
    if (source.analog_channels > 0) {
      warnings.push_back(out + ": " + AnalogChannels(source) +
                         " not written: TRC holds marker positions only");
    }
    bool residuals = false;
    for (std::size_t i = 0; i < t.positions_m.size() && !residuals; ++i) {
      residuals =
          t.positions_m[i].allFinite() && ((!t.residual_m.empty() && t.residual_m[i] > 0) ||
                                           (!t.camera_mask.empty() && t.camera_mask[i] != 0));
    }
    if (residuals) {
      warnings.push_back(out +
                         ": residuals and camera masks not written: TRC holds positions only");
    }
    if (!source.c3d_parameters.empty()) {
      std::vector<std::string> groups;
      for (const C3dParameter& p : source.c3d_parameters) {
        if (std::find(groups.begin(), groups.end(), p.group) == groups.end()) {
          groups.push_back(p.group);
        }
      }
      std::string names;
      for (const std::string& g : groups) names += (names.empty() ? "" : ", ") + g;
      warnings.push_back(out + ": " + std::to_string(source.c3d_parameters.size()) +
                         " C3D parameters (" + names + ") not written: TRC has no place for them");
    }
    MOCAP_RETURN_IF_ERROR(WriteTrc(t, path, options));
    return warnings;
  }
  if (ext == ".c3d") {
    C3dWriteOptions options;
    options.unit = unit;
    if (from_c3d) {
      if (source.analog.num_channels() > 0) options.analog = &source.analog;
      if (source.analog_channels > source.analog.num_channels()) {
        warnings.push_back(
            out + ": " + AnalogChannels(source) +
            " not written: the source's analog layout was not understood (see its warning)");
      }
      options.parameters = &source.c3d_parameters;
      MOCAP_RETURN_IF_ERROR(WriteC3d(t, path, options));
      return warnings;
    }
    C3dTiming timing = TimingForC3d(source, out);
    warnings.insert(warnings.end(), timing.warnings.begin(), timing.warnings.end());
    if (timing.rate_hz == t.frame_rate_hz && timing.first_frame == t.first_frame_number) {
      MOCAP_RETURN_IF_ERROR(WriteC3d(t, path, options));
    } else {
      MarkerTrajectories timed = t;
      timed.frame_rate_hz = timing.rate_hz;
      timed.first_frame_number = timing.first_frame;
      timed.first_time_s = (timing.first_frame - 1) / timing.rate_hz;
      MOCAP_RETURN_IF_ERROR(WriteC3d(timed, path, options));
    }
    return warnings;
  }
  return InvalidArgumentError(out + ": marker output must end in .trc or .c3d");
}

}  // namespace mocap::reconstruct
