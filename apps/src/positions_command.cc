#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "cli_args.h"
#include "cli_output.h"
#include "mocap/core/joint_csv.h"
#include "mocap/core/kinematics.h"
#include "motion_commands.h"
#include "motion_input.h"

namespace mocap::apps {
namespace {

constexpr std::string_view kCommand = "mocap";

int RunPositions(const MotionFileArg& in, const std::string& frame_name, const std::string& out,
                 bool json) {
  if (Status s = CheckOutputPath(out, InputRules(in, {".csv"}), "-o"); !s.ok())
    return Fail(kCommand, s);
  auto loaded = LoadMotionInput(in.path, in);
  if (!loaded.ok()) return Fail(kCommand, loaded.status());
  if (!json) PrintWarnings(*loaded);
  auto trajectories = ComputeJointTrajectories(loaded->motion, *ParseTrajectoryFrame(frame_name));
  if (!trajectories.ok()) return Fail(kCommand, trajectories.status());
  if (Status s = WriteJointTrajectoriesCsv(*trajectories, out); !s.ok()) return Fail(kCommand, s);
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

void AddPositionsCommand(CLI::App& app, int* exit_code) {
  auto in = std::make_shared<MotionFileArg>();
  auto frame = std::make_shared<std::string>("root");
  auto out = std::make_shared<std::string>();
  CLI::App* cmd = app.add_subcommand(
      "positions",
      "Write per-joint 3-D positions (metres) as CSV: frame,time_s,<joint>_x,_y,_z,...");
  AddMotionFileArg(cmd, in.get(), "motion file (.htr, .bvh, .amc with --skeleton)");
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

}  // namespace mocap::apps
