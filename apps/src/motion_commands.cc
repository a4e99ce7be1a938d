#include "motion_commands.h"

#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "cli_args.h"
#include "cli_output.h"
#include "mocap/core/asf_amc.h"
#include "mocap/core/body_parts.h"
#include "mocap/core/bvh.h"
#include "mocap/core/file_io.h"
#include "mocap/core/htr.h"
#include "mocap/core/kinematics.h"
#include "mocap/core/motion_file.h"
#include "mocap/reconstruct/marker_files.h"
#include "motion_input.h"

namespace mocap::apps {
namespace {

namespace fs = std::filesystem;

// A motion file argument and the options for reading it.
struct InputOptions : MotionInputOptions {
  std::string path;
};

void AddInputOptions(CLI::App* cmd, InputOptions* in, const char* what) {
  cmd->add_option("input", in->path, what)->required()->check(InputFile());
  AddMotionInputOptions(cmd, in);
}

Result<LoadedMotion> Load(const InputOptions& in) { return LoadMotionInput(in.path, in); }

// What an output of a command reading `in` must not be.
OutputRules InputRules(const InputOptions& in, std::vector<std::string> extensions) {
  OutputRules rules;
  rules.extensions = std::move(extensions);
  rules.inputs = {in.path};
  if (!in.skeleton.empty()) rules.inputs.emplace_back(in.skeleton);
  return rules;
}

constexpr std::string_view kCommand = "mocap";

void PrintWarnings(const LoadedMotion& loaded) {
  for (const std::string& w : loaded.warnings) std::cerr << "mocap: warning: " << w << "\n";
}

// ---- TRC / C3D marker files

Status RejectMotionOptions(const InputOptions& in) {
  if (!in.skeleton.empty() || !in.bvh_unit.empty() || in.amc_rate_hz > 0) {
    return InvalidArgumentError(
        "--skeleton, --bvh-unit and --amc-rate apply to motions, not to the "
        "marker file " +
        in.path);
  }
  return Status::Ok();
}

Result<reconstruct::LoadedMarkers> LoadMarkers(const InputOptions& in) {
  MOCAP_RETURN_IF_ERROR(RejectMotionOptions(in));
  return reconstruct::ReadMarkerFile(in.path);
}

void PrintWarnings(const std::vector<std::string>& warnings, const char* verb) {
  for (const std::string& w : warnings) std::cerr << "mocap " << verb << ": warning: " << w << "\n";
}

double MissingFraction(const reconstruct::MarkerTrajectories& t) {
  if (t.positions_m.empty()) return 0.0;
  std::size_t missing = 0;
  for (const Eigen::Vector3d& p : t.positions_m) missing += p.allFinite() ? 0 : 1;
  return static_cast<double>(missing) / static_cast<double>(t.positions_m.size());
}

int RunMarkerInfo(const InputOptions& in, bool json) {
  auto loaded = LoadMarkers(in);
  if (!loaded.ok()) return Fail(kCommand, loaded.status());
  const reconstruct::MarkerTrajectories& t = loaded->trajectories;
  const std::string format(reconstruct::MarkerFileFormatName(loaded->format));
  const bool c3d = loaded->format == reconstruct::MarkerFileFormat::kC3d;
  const double duration_s = t.num_frames / t.frame_rate_hz;
  if (json) {
    nlohmann::json j;
    j["file"] = in.path;
    j["format"] = format;
    j["markers"] = t.num_markers();
    j["marker_names"] = t.marker_names;
    j["frames"] = t.num_frames;
    j["frame_rate_hz"] = t.frame_rate_hz;
    j["duration_s"] = duration_s;
    j["first_frame"] = t.first_frame_number;
    j["length_unit"] = loaded->length_unit;
    j["up_axis"] = std::string(AxisName(t.up_axis));
    j["missing_fraction"] = MissingFraction(t);
    if (c3d) {
      j["processor"] = loaded->processor;
      j["storage"] = loaded->storage;
      j["analog_channels"] = loaded->analog_channels;
    }
    j["warnings"] = loaded->warnings;
    PrintJson(j, "mocap");
    return 0;
  }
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
           duration_s, t.first_frame_number);
  PrintOut("units:         length %s (read as metres)\n", loaded->length_unit.c_str());
  PrintOut("up axis:       %s%s\n", std::string(AxisName(t.up_axis)).c_str(),
           c3d ? "" : " (TRC does not say; Y assumed)");
  PrintOut("missing:       %.1f%% of samples\n", 100.0 * MissingFraction(t));
  return 0;
}

// TRC/C3D -> TRC/C3D by the output's extension. Without --units the output
// keeps the input's unit where it can (mm, cm, m), else millimetres.
int RunMarkerConvert(const InputOptions& in, const std::string& out, const std::string& unit,
                     bool units_given, bool htr_options_given, bool json) {
  if (htr_options_given) {
    return Fail(kCommand,
                InvalidArgumentError("--euler-order and --radians apply to HTR output, not to "
                                     "marker files"));
  }
  if (!reconstruct::IsMarkerFile(out)) {
    return Fail(kCommand,
                InvalidArgumentError("output " + out +
                                     " must end in .trc or .c3d for the marker file " + in.path));
  }
  if (Status s = CheckOutputPath(out, {.inputs = {in.path}}, "output"); !s.ok())
    return Fail(kCommand, s);
  auto loaded = LoadMarkers(in);
  if (!loaded.ok()) return Fail(kCommand, loaded.status());
  if (!json) PrintWarnings(loaded->warnings, "convert");
  LengthUnit out_unit = LengthUnit::kMillimetre;
  if (units_given) {
    out_unit = *ParseLengthUnit(unit);
    if (out_unit == LengthUnit::kInch) {
      return Fail(kCommand,
                  InvalidArgumentError("marker files are written in mm, cm or m, not in"));
    }
  } else if (auto file_unit = ParseLengthUnit(loaded->length_unit);
             file_unit &&
             (*file_unit == LengthUnit::kMetre || *file_unit == LengthUnit::kCentimetre)) {
    out_unit = *file_unit;
  }
  // What the output cannot hold of the input (analog channels into TRC, ...)
  // is said, never dropped silently.
  auto written = reconstruct::WriteMarkerFile(*loaded, out, out_unit);
  if (!written.ok()) return Fail(kCommand, written.status());
  if (!json) PrintWarnings(*written, "convert");
  loaded->warnings.insert(loaded->warnings.end(), written->begin(), written->end());
  const reconstruct::MarkerTrajectories& t = loaded->trajectories;
  std::string out_format = fs::path(out).extension().string().substr(1);
  for (char& c : out_format) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  if (json) {
    nlohmann::json j;
    j["input"] = in.path;
    j["input_format"] = std::string(reconstruct::MarkerFileFormatName(loaded->format));
    j["output"] = out;
    j["output_format"] = out_format;
    j["markers"] = t.num_markers();
    j["frames"] = t.num_frames;
    j["frame_rate_hz"] = t.frame_rate_hz;
    j["length_unit"] = std::string(LengthUnitName(out_unit));
    j["warnings"] = loaded->warnings;
    PrintJson(j, "mocap");
    return 0;
  }
  PrintOut(
      "wrote %s: %d markers, %d frames at %.6g Hz, %s (%s -> %s)\n", out.c_str(), t.num_markers(),
      t.num_frames, t.frame_rate_hz, std::string(LengthUnitName(out_unit)).c_str(),
      std::string(reconstruct::MarkerFileFormatName(loaded->format)).c_str(), out_format.c_str());
  return 0;
}

// ---- motions

int RunInfo(const InputOptions& in, bool json) {
  if (reconstruct::IsMarkerFile(in.path)) return RunMarkerInfo(in, json);
  auto loaded = Load(in);
  if (!loaded.ok()) return Fail(kCommand, loaded.status());
  const Motion& m = loaded->motion;
  const Skeleton& s = m.skeleton();
  int joints = 0;
  for (const Segment& seg : s.segments()) joints += seg.end_site ? 0 : 1;
  const auto parts = DetectBodyPartMap(s);
  const double duration_s = m.frame_rate_hz() > 0 ? m.num_frames() / m.frame_rate_hz() : 0.0;
  std::vector<std::string> roots;
  for (SegmentIndex r : s.Roots()) roots.push_back(s.segment(r).name);
  if (json) {
    nlohmann::json j;
    j["file"] = in.path;
    j["format"] = std::string(MotionFormatName(loaded->format));
    j["segments"] = s.size();
    j["joints"] = joints;
    j["end_sites"] = s.size() - joints;
    j["roots"] = roots;
    j["frames"] = m.num_frames();
    j["frame_rate_hz"] = m.frame_rate_hz();
    j["duration_s"] = duration_s;
    j["length_unit"] = loaded->length_unit;
    j["angle_unit"] = loaded->angle_unit;
    j["up_axis"] = std::string(AxisName(m.up_axis()));
    j["body_part_convention"] =
        parts ? nlohmann::json(std::string(SkeletonConventionName(parts->convention)))
              : nlohmann::json(nullptr);
    j["warnings"] = loaded->warnings;
    PrintJson(j, "mocap");
    return 0;
  }
  PrintWarnings(*loaded);
  PrintOut("file:          %s\n", in.path.c_str());
  PrintOut("format:        %s\n", std::string(MotionFormatName(loaded->format)).c_str());
  PrintOut("segments:      %d (%d joints, %d end sites), roots: ", s.size(), joints,
           s.size() - joints);
  for (std::size_t i = 0; i < roots.size(); ++i) {
    PrintOut("%s%s", i ? ", " : "", roots[i].c_str());
  }
  PrintOut("\nframes:        %d at %.6g Hz (%.3f s)\n", m.num_frames(), m.frame_rate_hz(),
           duration_s);
  PrintOut("units:         length %s, angles %s (read as metres, radians)\n",
           loaded->length_unit.c_str(), loaded->angle_unit.c_str());
  PrintOut("up axis:       %s\n", std::string(AxisName(m.up_axis())).c_str());
  PrintOut("body parts:    %s\n",
           parts ? std::string(SkeletonConventionName(parts->convention)).c_str()
                 : "no known naming convention");
  return 0;
}

int RunConvert(const InputOptions& in, const std::string& out, const std::string& order,
               const std::string& unit, bool radians, bool json) {
  if (reconstruct::IsMarkerFile(out)) {
    return Fail(kCommand, InvalidArgumentError("marker files (" + out +
                                               ") are written from TRC or C3D input; " + in.path +
                                               " is a motion"));
  }
  if (Status s = CheckOutputPath(out, InputRules(in, {".htr"}), "output"); !s.ok())
    return Fail(kCommand, s);
  auto loaded = Load(in);
  if (!loaded.ok()) return Fail(kCommand, loaded.status());
  if (!json) PrintWarnings(*loaded);
  HtrWriteOptions options;
  options.euler_order = *ParseEulerOrder(order);
  options.length_unit = *ParseLengthUnit(unit);
  options.degrees = !radians;
  const Status written = WriteHtr(loaded->motion, out, options);
  if (!written.ok()) return Fail(kCommand, written);
  if (json) {
    nlohmann::json j;
    j["input"] = in.path;
    j["input_format"] = std::string(MotionFormatName(loaded->format));
    j["output"] = out;
    j["segments"] = loaded->motion.num_segments();
    j["frames"] = loaded->motion.num_frames();
    j["frame_rate_hz"] = loaded->motion.frame_rate_hz();
    j["warnings"] = loaded->warnings;
    PrintJson(j, "mocap");
    return 0;
  }
  PrintOut("wrote %s: %d segments, %d frames at %.6g Hz (%s)\n", out.c_str(),
           loaded->motion.num_segments(), loaded->motion.num_frames(),
           loaded->motion.frame_rate_hz(), std::string(MotionFormatName(loaded->format)).c_str());
  return 0;
}

int RunPositions(const InputOptions& in, const std::string& frame_name, const std::string& out,
                 bool json) {
  if (Status s = CheckOutputPath(out, InputRules(in, {".csv"}), "-o"); !s.ok())
    return Fail(kCommand, s);
  auto loaded = Load(in);
  if (!loaded.ok()) return Fail(kCommand, loaded.status());
  if (!json) PrintWarnings(*loaded);
  auto trajectories = ComputeJointTrajectories(loaded->motion, *ParseTrajectoryFrame(frame_name));
  if (!trajectories.ok()) return Fail(kCommand, trajectories.status());
  // Written in pieces through a temporary file: a failure (a full disk)
  // leaves neither a partial file nor a damaged previous one.
  auto file = AtomicFileWriter::Open(out);
  if (!file.ok()) return Fail(kCommand, file.status());
  std::string csv = "frame,time_s";
  for (const std::string& name : trajectories->joint_names) {
    csv += "," + name + "_x," + name + "_y," + name + "_z";
  }
  csv += '\n';
  char buffer[32];
  for (int f = 0; f < trajectories->num_frames(); ++f) {
    std::snprintf(buffer, sizeof(buffer), "%.6f",
                  SampleTime(f, trajectories->frame_rate_hz).count());
    csv += std::to_string(f) + ',' + buffer;
    for (Eigen::Index c = 0; c < trajectories->positions_m.cols(); ++c) {
      const double v = trajectories->positions_m(f, c);
      csv += ',';
      if (std::isfinite(v)) {  // missing samples are empty cells
        std::snprintf(buffer, sizeof(buffer), "%.9g", v);
        csv += buffer;
      }
    }
    csv += '\n';
    if (csv.size() >= (1u << 20)) {
      if (Status s = file->Write(csv); !s.ok()) return Fail(kCommand, s);
      csv.clear();
    }
  }
  if (Status s = file->Write(csv); !s.ok()) return Fail(kCommand, s);
  if (Status s = file->Commit(); !s.ok()) return Fail(kCommand, s);
  if (json) {
    nlohmann::json j;
    j["input"] = in.path;
    j["output"] = out;
    j["frame"] = frame_name;
    j["joints"] = trajectories->joint_names;
    j["frames"] = trajectories->num_frames();
    j["frame_rate_hz"] = trajectories->frame_rate_hz;
    j["unit"] = "m";
    j["warnings"] = loaded->warnings;
    PrintJson(j, "mocap");
    return 0;
  }
  PrintOut("wrote %s: %d joints x %d frames, %s frame, metres\n", out.c_str(),
           trajectories->num_joints(), trajectories->num_frames(), frame_name.c_str());
  return 0;
}

}  // namespace

void AddMotionCommands(CLI::App& app, int* exit_code) {
  {
    auto in = std::make_shared<InputOptions>();
    auto json = std::make_shared<bool>(false);
    CLI::App* cmd = app.add_subcommand(
        "info",
        "Print format, segment/joint count, frame count, frame rate and units of a "
        "motion file (HTR, BVH, ASF, ASF/AMC), or marker count, frame count, rate and "
        "units of a marker file (TRC, C3D)");
    AddInputOptions(cmd, in.get(), "motion or marker file (.htr, .bvh, .asf, .amc, .trc, .c3d)");
    cmd->add_flag("--json", *json, "machine-readable output");
    cmd->callback([=] { *exit_code = RunInfo(*in, *json); });
  }
  {
    auto in = std::make_shared<InputOptions>();
    auto out = std::make_shared<std::string>();
    auto order = std::make_shared<std::string>("ZYX");
    auto unit = std::make_shared<std::string>("mm");
    auto radians = std::make_shared<bool>(false);
    CLI::App* cmd = app.add_subcommand(
        "convert",
        "Convert a BVH, ASF/AMC or HTR motion to HTR, or a TRC/C3D marker file to TRC or C3D "
        "(chosen by the output's extension)");
    AddInputOptions(cmd, in.get(),
                    "motion file (.htr, .bvh, .amc with --skeleton) or marker file (.trc, .c3d)");
    cmd->add_option("output", *out, "output .htr file (motions) or .trc/.c3d file (markers)")
        ->required();
    CLI::Option* order_option =
        cmd->add_option("--euler-order", *order, "EulerRotationOrder of the output")
            ->capture_default_str()
            ->check(CLI::IsMember({"XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"}));
    CLI::Option* units_option =
        cmd->add_option("--units", *unit,
                        "CalibrationUnits of an HTR output; length unit of a TRC/C3D output "
                        "(mm, cm or m; default there: the input's unit)")
            ->capture_default_str()
            ->check(CLI::IsMember({"mm", "cm", "m", "in"}));
    CLI::Option* radians_option =
        cmd->add_flag("--radians", *radians, "write angles in radians (default degrees)");
    auto json = std::make_shared<bool>(false);
    cmd->add_flag("--json", *json, "machine-readable summary");
    cmd->callback([=] {
      if (reconstruct::IsMarkerFile(in->path)) {
        *exit_code =
            RunMarkerConvert(*in, *out, *unit, units_option->count() > 0,
                             order_option->count() > 0 || radians_option->count() > 0, *json);
        return;
      }
      *exit_code = RunConvert(*in, *out, *order, *unit, *radians, *json);
    });
  }
  {
    auto in = std::make_shared<InputOptions>();
    auto frame = std::make_shared<std::string>("root");
    auto out = std::make_shared<std::string>();
    CLI::App* cmd = app.add_subcommand(
        "positions",
        "Write per-joint 3-D positions (metres) as CSV: frame,time_s,<joint>_x,_y,_z,...");
    AddInputOptions(cmd, in.get(), "motion file (.htr, .bvh, .amc with --skeleton)");
    cmd->add_option("--frame", *frame,
                    "world: lab frame; root: body frame (root at origin, heading "
                    "removed); parent: joint minus parent joint in the body frame")
        ->capture_default_str()
        ->check(CLI::IsMember({"world", "root", "parent"}));
    cmd->add_option("-o,--output", *out, "output .csv file")->required();
    auto json = std::make_shared<bool>(false);
    cmd->add_flag("--json", *json, "machine-readable summary");
    cmd->callback([=] { *exit_code = RunPositions(*in, *frame, *out, *json); });
  }
}

}  // namespace mocap::apps
