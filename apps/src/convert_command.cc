#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "cli_args.h"
#include "cli_output.h"
#include "marker_file_commands.h"
#include "mocap/core/htr.h"
#include "mocap/reconstruct/marker_files.h"
#include "motion_commands.h"
#include "motion_input.h"

namespace mocap::apps {
namespace {

constexpr std::string_view kCommand = "mocap";

int RunConvert(const MotionFileArg& in, const std::string& out, const std::string& order,
               const std::string& unit, bool radians, bool json) {
  if (reconstruct::IsMarkerFile(out)) {
    return Fail(kCommand, InvalidArgumentError("marker files (" + out +
                                               ") are written from TRC or C3D input; " + in.path +
                                               " is a motion"));
  }
  if (Status s = CheckOutputPath(out, InputRules(in, {".htr"}), "output"); !s.ok())
    return Fail(kCommand, s);
  auto loaded = LoadMotionInput(in.path, in);
  if (!loaded.ok()) return Fail(kCommand, loaded.status());
  if (!json) PrintWarnings(*loaded);
  HtrWriteOptions options;
  options.euler_order = *ParseEulerOrder(order);
  options.length_unit = *ParseLengthUnit(unit);
  options.degrees = !radians;
  const Status written = WriteHtr(loaded->motion, out, options);
  if (!written.ok()) return Fail(kCommand, written);
  const Motion& m = loaded->motion;
  const std::string format(MotionFormatName(loaded->format));
  if (json) {
    nlohmann::json j;
    j["input"] = in.path;
    j["input_format"] = format;
    j["output"] = out;
    j["segments"] = m.num_segments();
    j["frames"] = m.num_frames();
    j["frame_rate_hz"] = m.frame_rate_hz();
    j["warnings"] = loaded->warnings;
    PrintJson(j, "mocap");
    return 0;
  }
  PrintOut("wrote %s: %d segments, %d frames at %.6g Hz (%s)\n", out.c_str(), m.num_segments(),
           m.num_frames(), m.frame_rate_hz(), format.c_str());
  return 0;
}

}  // namespace

void AddConvertCommand(CLI::App& app, int* exit_code) {
  auto in = std::make_shared<MotionFileArg>();
  auto out = std::make_shared<std::string>();
  auto order = std::make_shared<std::string>("ZYX");
  auto unit = std::make_shared<std::string>("mm");
  auto radians = std::make_shared<bool>(false);
  CLI::App* cmd = app.add_subcommand(
      "convert",
      "Convert a BVH, ASF/AMC or HTR motion to HTR, or a TRC/C3D marker file to TRC or C3D "
      "(chosen by the output's extension)");
  AddMotionFileArg(cmd, in.get(),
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

}  // namespace mocap::apps
