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

// C3D analog channels (force plates, EMG, ...) kept as the file stores them,
// so that a C3D written from them holds the same numbers: the value of a
// sample is (raw - offset) * scale * gen_scale, in the channel's units.
struct C3dAnalog {
  double rate_hz = 0.0;       // ANALOG:RATE as in the file
  int samples_per_frame = 0;  // per channel and point frame (ANALOG:RATE / POINT:RATE)
  float gen_scale = 1.0f;     // ANALOG:GEN_SCALE
  // One per channel; LABELS, DESCRIPTIONS, UNITS are "" where the file has
  // none, SCALE 1 and OFFSET 0 where it has none.
  std::vector<std::string> labels;
  std::vector<std::string> descriptions;
  std::vector<std::string> units;
  std::vector<float> scale;
  std::vector<int> offset;
  // [(frame * samples_per_frame + sample) * num_channels() + channel]: the
  // stored numbers (integers as their value, DEC floats converted).
  std::vector<float> raw;
  int num_channels() const { return static_cast<int>(labels.size()); }
  double Value(int frame, int sample, int channel) const {
    const std::size_t c = static_cast<std::size_t>(channel);
    const std::size_t i =
        (static_cast<std::size_t>(frame) * static_cast<std::size_t>(samples_per_frame) +
         static_cast<std::size_t>(sample)) *
            labels.size() +
        c;
    return (static_cast<double>(raw[i]) - offset[c]) * scale[c] * gen_scale;
  }
};

// A C3D parameter kept as the file holds it (numbers re-encoded as Intel:
// little-endian words, IEEE floats), so that a C3D written from the file
// carries what this library does not interpret (FORCE_PLATFORM, EVENT,
// SUBJECTS, POINT:DESCRIPTIONS, ...).
struct C3dParameter {
  std::string group;  // upper case
  std::string name;   // upper case
  int type = -1;      // -1 char, 1 byte, 2 int16, 4 float
  std::vector<int> dims;
  std::string data;  // product(dims) * |type| bytes
  std::string description;
};

// Trajectories plus what the file said about itself.
struct LoadedMarkers {
  MarkerFileFormat format = MarkerFileFormat::kTrc;
  MarkerTrajectories trajectories;  // metres
  std::string length_unit;          // as in the file ("mm", "m", ...)
  // C3D only: "Intel", "DEC" or "MIPS"; "float" or "integer" storage;
  // analog channels present.
  std::string processor;
  std::string storage;
  int analog_channels = 0;
  // C3D only: the analog channels, when their layout is understood
  // (analog.num_channels() == analog_channels; else they were read past,
  // with a warning), and every parameter the C3D writer does not derive
  // from the trajectories and the analog channels (file order).
  C3dAnalog analog;
  std::vector<C3dParameter> c3d_parameters;
  std::vector<std::string> warnings;  // accepted oddities (NumFrames disagrees, ...)
  // TRC only: the Frame# and Time columns as written, one per row (time
  // NaN where empty). They can disagree with DataRate (OpenSim's downsampled
  // files keep the original rate); the reader then warns, and the rows
  // still count as consecutive frames at DataRate in `trajectories`, while
  // WriteMarkerFile(LoadedMarkers) writes the columns back as they were.
  std::vector<long long> frame_numbers;
  std::vector<double> frame_times_s;
};

// TRC: tabs or spaces, padded header values, NumFrames disagreeing with the
// rows (the rows win, with a warning), missing markers as empty cells or NaN
// in any case, CRLF, e-notation, a blank line before the data. Units from
// the header (mm, cm, m). Up axis Y unless the caller knows better.
// Warnings name file:line for a last row that ends without a newline (its
// last value may be cut) or holds fewer values than the rows before it.
// Refused, naming the line: NumFrames or NumMarkers larger than the file
// could hold, and marker names x rows out of proportion to the data's
// bytes (memory stays a small multiple of the file's size).
// The writer puts missing samples as empty cells and keeps coordinates as
// they are (TRC records no up axis).
Result<LoadedMarkers> ReadTrc(const std::filesystem::path& path);
Result<LoadedMarkers> ParseTrc(std::string_view text, std::string_view file_name);

struct TrcWriteOptions {
  LengthUnit unit = LengthUnit::kMillimetre;  // mm, cm or m
  // Shown on line 1 (informational); WriteTrc uses the file's name.
  std::string file_name;
  // The Frame# and Time columns, one per frame (times in seconds, NaN: an
  // empty cell), written as given: a TRC converted to TRC keeps its own
  // (downsampled or irregular) columns. Empty: Frame# counts up from
  // first_frame_number, Time from first_time_s at the frame rate.
  std::vector<long long> frame_numbers{};
  std::vector<double> frame_times_s{};
};
Result<std::string> FormatTrc(const MarkerTrajectories& trajectories,
                              const TrcWriteOptions& options = {});
Status WriteTrc(const MarkerTrajectories& trajectories, const std::filesystem::path& path,
                const TrcWriteOptions& options = {});

// C3D: Intel, DEC (VAX floats) and MIPS (big-endian) files; float and
// scaled-integer storage; POINT:LABELS continued in LABELS2.. past 255
// points; POINT:FRAMES (or the data to the end of the file) past 65535
// frames; analog channels kept (C3dAnalog) where ANALOG:USED divides the
// frame's analog words into channels, else skipped with a warning;
// parameters the writer does not derive kept (C3dParameter). Refused:
// POINT:USED or ANALOG:USED past 65535. A header frame range that disagrees with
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
  // Analog channels written after each frame's points, one frame of them
  // per trajectory frame; null: none. ANALOG:RATE is written as POINT:RATE
  // x samples_per_frame.
  const C3dAnalog* analog = nullptr;
  // Parameters written as well (a C3D read before); those this writer
  // derives itself (POINT:USED, RATE, LABELS.., ANALOG:SCALE, ..,
  // TRIAL:ACTUAL_*, the MANUFACTURER group) are skipped. They should
  // describe the same points and channels. Null: none.
  const std::vector<C3dParameter>* parameters = nullptr;
};
// Intel processor, float storage. More than 255 markers (or channels) go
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
// Conversion: writes `source` (as read) by `path`'s extension with what
// that format holds of the source's own record: TRC->TRC keeps Frame# and
// Time; TRC->C3D takes rate and first frame from the Time column where it
// is a regular grid; C3D->C3D keeps the analog channels and parameters.
// Returns one warning for each thing the output does not hold (analog
// channels, residuals and camera masks into TRC; times off C3D's grid),
// so that no conversion loses data without a word.
Result<std::vector<std::string>> WriteMarkerFile(const LoadedMarkers& source,
                                                 const std::filesystem::path& path,
                                                 LengthUnit unit = LengthUnit::kMillimetre);

}  // namespace mocap::reconstruct
