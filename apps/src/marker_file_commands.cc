#include "marker_file_commands.h"

#include <iostream>
#include <nlohmann/json.hpp>
#include <vector>

#include "cli_output.h"
#include "mocap/reconstruct/marker_file_info.h"
#include "mocap/reconstruct/marker_files.h"

namespace mocap::apps {
namespace {

constexpr std::string_view kCommand = "mocap";

Result<reconstruct::LoadedMarkers> LoadMarkers(const MotionFileArg& in) {
  if (!in.skeleton.empty() || !in.bvh_unit.empty() || in.amc_rate_hz > 0) {
    return InvalidArgumentError(
        "--skeleton, --bvh-unit and --amc-rate apply to motions, not to the marker file " +
        in.path);
  }
  return reconstruct::ReadMarkerFile(in.path);
}

void PrintWarnings(const std::vector<std::string>& warnings, const char* verb) {
  for (const std::string& w : warnings) std::cerr << "mocap " << verb << ": warning: " << w << "\n";
}

nlohmann::json MarkerInfoJson(const std::string& path, const reconstruct::LoadedMarkers& loaded) {
  const reconstruct::MarkerTrajectories& t = loaded.trajectories;
  nlohmann::json j;
  j["file"] = path;
  j["format"] = std::string(reconstruct::MarkerFileFormatName(loaded.format));
  j["markers"] = t.num_markers();
  j["marker_names"] = t.marker_names;
  j["frames"] = t.num_frames;
  j["frame_rate_hz"] = t.frame_rate_hz;
  j["duration_s"] = t.num_frames / t.frame_rate_hz;
  j["first_frame"] = t.first_frame_number;
  j["length_unit"] = loaded.length_unit;
  j["up_axis"] = std::string(AxisName(t.up_axis));
  j["missing_fraction"] = reconstruct::MissingFraction(t);
  if (loaded.format == reconstruct::MarkerFileFormat::kC3d) {
    j["processor"] = loaded.processor;
    j["storage"] = loaded.storage;
    j["analog_channels"] = loaded.analog_channels;
  }
  j["warnings"] = loaded.warnings;
  return j;
}

}  // namespace

int RunMarkerInfo(const MotionFileArg& in, bool json) {
  auto loaded = LoadMarkers(in);
  if (!loaded.ok()) return Fail(kCommand, loaded.status());
  if (json) {
    PrintJson(MarkerInfoJson(in.path, *loaded), "mocap");
    return 0;
  }
  const reconstruct::MarkerTrajectories& t = loaded->trajectories;
  const bool c3d = loaded->format == reconstruct::MarkerFileFormat::kC3d;
  PrintWarnings(loaded->warnings, "info");
  PrintOut("file:          %s\n", in.path.c_str());
  if (c3d) {
    PrintOut("format:        C3D (%s, %s storage, %d analog channels%s)\n",
             loaded->processor.c_str(), loaded->storage.c_str(), loaded->analog_channels,
             loaded->analog.num_channels() == loaded->analog_channels ? "" : " not read");
  } else {
    PrintOut("format:        TRC\n");
  }
  PrintOut("markers:       %d\n", t.num_markers());
  PrintOut("frames:        %d at %.6g Hz (%.3f s), first frame %d\n", t.num_frames, t.frame_rate_hz,
           t.num_frames / t.frame_rate_hz, t.first_frame_number);
  PrintOut("units:         length %s (read as metres)\n", loaded->length_unit.c_str());
  PrintOut("up axis:       %s%s\n", std::string(AxisName(t.up_axis)).c_str(),
           c3d ? "" : " (TRC does not say; Y assumed)");
  PrintOut("missing:       %.1f%% of samples\n", 100.0 * reconstruct::MissingFraction(t));
  return 0;
}

int RunMarkerConvert(const MotionFileArg& in, const std::string& out, const std::string& unit,
                     bool units_given, bool htr_options_given, bool json) {
  if (htr_options_given) {
    return Fail(kCommand, InvalidArgumentError("--euler-order and --radians apply to HTR output, "
                                               "not to marker files"));
  }
  const std::optional<reconstruct::MarkerFileFormat> out_format =
      reconstruct::MarkerFileFormatOf(out);
  if (!out_format) {
    return Fail(kCommand,
                InvalidArgumentError("output " + out +
                                     " must end in .trc or .c3d for the marker file " + in.path));
  }
  if (Status s = CheckOutputPath(out, {.inputs = {in.path}}, "output"); !s.ok())
    return Fail(kCommand, s);
  auto loaded = LoadMarkers(in);
  if (!loaded.ok()) return Fail(kCommand, loaded.status());
  if (!json) PrintWarnings(loaded->warnings, "convert");
  const LengthUnit out_unit = units_given
                                  ? *ParseLengthUnit(unit)
                                  : reconstruct::ConvertedMarkerFileUnit(loaded->length_unit);
  if (out_unit == LengthUnit::kInch) {
    return Fail(kCommand, InvalidArgumentError("marker files are written in mm, cm or m, not in"));
  }
  // What the output cannot hold of the input (analog channels into TRC, ...)
  // is said, never dropped silently.
  auto written = reconstruct::WriteMarkerFile(*loaded, out, out_unit);
  if (!written.ok()) return Fail(kCommand, written.status());
  if (!json) PrintWarnings(*written, "convert");
  loaded->warnings.insert(loaded->warnings.end(), written->begin(), written->end());
  const reconstruct::MarkerTrajectories& t = loaded->trajectories;
  const std::string in_name(reconstruct::MarkerFileFormatName(loaded->format));
  const std::string out_name(reconstruct::MarkerFileFormatName(*out_format));
  if (json) {
    nlohmann::json j{{"input", in.path},
                     {"input_format", in_name},
                     {"output", out},
                     {"output_format", out_name},
                     {"markers", t.num_markers()},
                     {"frames", t.num_frames},
                     {"frame_rate_hz", t.frame_rate_hz},
                     {"length_unit", std::string(LengthUnitName(out_unit))},
                     {"warnings", loaded->warnings}};
    PrintJson(j, "mocap");
    return 0;
  }
  PrintOut("wrote %s: %d markers, %d frames at %.6g Hz, %s (%s -> %s)\n", out.c_str(),
           t.num_markers(), t.num_frames, t.frame_rate_hz,
           std::string(LengthUnitName(out_unit)).c_str(), in_name.c_str(), out_name.c_str());
  return 0;
}

}  // namespace mocap::apps
