// Marker trajectory files: TRC (Motion Analysis / OpenSim text) and C3D (the
// biomechanics binary standard). Readers are lenient where real writers are
// sloppy and strict where values would be silently wrong (formats.md);
// errors name the file and line (TRC) or byte offset / parameter (C3D).
// Writers produce files that read back identically: C3D as 32-bit floats
// (positions, residuals and camera masks as stored), TRC with every
// coordinate in its shortest round-trip decimal form.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "mocap/core/motion_file.h"
#include "mocap/core/status.h"
#include "mocap/reconstruct/marker_trajectories.h"

namespace mocap::reconstruct {

enum class MarkerFileFormat { kTrc, kC3d };
std::string_view MarkerFileFormatName(MarkerFileFormat format);  // "TRC", "C3D"

// Trajectories plus what the file said about itself.
struct LoadedMarkers {
  MarkerFileFormat format = MarkerFileFormat::kTrc;
  MarkerTrajectories trajectories;  // metres
  std::string length_unit;          // as in the file ("mm", "m", ...)
  // C3D only: "Intel", "DEC" or "MIPS"; "float" or "integer" storage;
  // analog channels present (read past, not kept).
  std::string processor;
  std::string storage;
  int analog_channels = 0;
  std::vector<std::string> warnings;  // accepted oddities (NumFrames disagrees, ...)
  // TRC only: the Time column as written, one per row (NaN where empty).
  // It can disagree with DataRate (OpenSim's downsampled files keep the
  // original rate); the reader then warns, and the rows still count as
  // consecutive frames at DataRate.
  std::vector<double> frame_times_s;
};

// TRC: tabs or spaces, padded header values, NumFrames disagreeing with the
// rows (the rows win, with a warning), missing markers as empty cells or NaN
// in any case, CRLF, e-notation, a blank line before the data. Units from
// the header (mm, cm, m). Up axis Y unless the caller knows better.
// The writer puts missing samples as empty cells and keeps coordinates as
// they are (TRC records no up axis).
Result<LoadedMarkers> ReadTrc(const std::filesystem::path& path);
Result<LoadedMarkers> ParseTrc(std::string_view text, std::string_view file_name);

struct TrcWriteOptions {
  LengthUnit unit = LengthUnit::kMillimetre;  // mm, cm or m
  // Shown on line 1 (informational); WriteTrc uses the file's name.
  std::string file_name;
};
Result<std::string> FormatTrc(const MarkerTrajectories& trajectories,
                              const TrcWriteOptions& options = {});
Status WriteTrc(const MarkerTrajectories& trajectories, const std::filesystem::path& path,
                const TrcWriteOptions& options = {});

// C3D: Intel, DEC (VAX floats) and MIPS (big-endian) files; float and
// scaled-integer storage; POINT:LABELS continued in LABELS2.. past 255
// points; POINT:FRAMES (or the data to the end of the file) past 65535
// frames; analog samples skipped. A header frame range that disagrees with
// the data, or a file cut short, gives the complete frames with a warning;
// no complete frame is an error. Residual < 0 marks a missing sample.
// Otherwise the residual word's low byte times |POINT:SCALE| is the
// residual (file units) and bits 8..14 the camera mask (float files hold
// the 16-bit word as a float number, as the C3D user guide says). Up axis: the axis
// named by POINT:Y_SCREEN (the vertical one on screen, "+Z" -> Z), Z if
// absent. Frame number 1 is time 0 (first_time_s = (first frame - 1) / rate).
Result<LoadedMarkers> ReadC3d(const std::filesystem::path& path);
Result<LoadedMarkers> ParseC3d(std::string_view bytes, std::string_view file_name);

struct C3dWriteOptions {
  LengthUnit unit = LengthUnit::kMillimetre;  // POINT:UNITS: mm, cm or m
};
// Intel processor, float storage, no analog data. More than 255 markers go
// on in POINT:LABELS2..; more than 65535 frames are recorded in
// POINT:FRAMES (the header's 16-bit last frame then saturates).
// Also written: POINT:RATE (as a float: a rate that is not a float reads
// back rounded), POINT:UNITS, POINT:X_SCREEN/Y_SCREEN from the up axis
// (Z up: "+X"/"+Z"; Y up: "+X"/"+Y"; X up: "+Y"/"+X"), TRIAL:ACTUAL_START_FIELD
// and ACTUAL_END_FIELD (32-bit first and last frame), header first frame =
// first_frame_number (0..65535). Residuals are stored in 8 bits of
// |POINT:SCALE|, a power of two chosen to fit the largest residual (at
// least ~10 um); an unknown residual (-1) of a present sample is written
// as 0. Camera masks keep bits 0..6 (bit 7 is the word's sign).
Result<std::string> FormatC3d(const MarkerTrajectories& trajectories,
                              const C3dWriteOptions& options = {});
Status WriteC3d(const MarkerTrajectories& trajectories, const std::filesystem::path& path,
                const C3dWriteOptions& options = {});

// By extension (.trc, .c3d, case-insensitive).
Result<LoadedMarkers> ReadMarkerFile(const std::filesystem::path& path);
bool IsMarkerFile(const std::filesystem::path& path);
Status WriteMarkerFile(const MarkerTrajectories& trajectories, const std::filesystem::path& path,
                       LengthUnit unit = LengthUnit::kMillimetre);

}  // namespace mocap::reconstruct
