#include "segment_command.h"

#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "cli_args.h"
#include "cli_output.h"
#include "mocap/core/analysis/listing.h"
#include "mocap/core/analysis/segmentation.h"
#include "mocap/core/body_parts.h"
#include "mocap/core/kinematics.h"
#include "mocap/core/text.h"
#include "motion_input.h"

namespace mocap::apps {
namespace {

using analysis::SegmentationOptions;

struct SegmentArgs {
  std::string path;
  MotionInputOptions input;  // --skeleton, --bvh-unit, --amc-rate
  std::string part;          // body part name, or a segment name of the skeleton
  std::string frame = "root";
  bool literal = false;
  std::string spatial_match;  // "", "exact" or "nearest"
  bool json = false;
  // Overrides of the preset's values; applied only when given.
  double tolerance_m_per_s = 0;
  int smooth_frames = 1;
  double variance_m2 = 0;
  CLI::Option* tolerance_option = nullptr;
  CLI::Option* smooth_option = nullptr;
  CLI::Option* variance_option = nullptr;
};

constexpr std::string_view kCommand = "mocap";

SegmentationOptions OptionsOf(const SegmentArgs& args) {
  SegmentationOptions options = args.literal ? analysis::LiteralSegmentationOptions()
                                             : analysis::DefaultSegmentationOptions();
  if (*args.tolerance_option) options.zero_velocity_tolerance_m_per_s = args.tolerance_m_per_s;
  if (*args.smooth_option) options.smoothing_window_frames = args.smooth_frames;
  if (*args.variance_option) options.variance_threshold_m2 = args.variance_m2;
  if (auto match = analysis::ParseSpatialMatch(args.spatial_match)) options.spatial_match = *match;
  return options;
}

int RunSegment(const SegmentArgs& args) {
  auto loaded = LoadMotionInput(args.path, args.input);
  if (!loaded.ok()) return Fail(kCommand, loaded.status());
  const Motion& motion = loaded->motion;
  auto segment = FindBodyPartSegment(motion.skeleton(), args.part);
  if (!segment.ok()) return Fail(kCommand, segment.status());
  const std::string segment_name = motion.skeleton().segment(*segment).name;
  if (motion.num_frames() < 2) {
    return Fail(kCommand,
                InvalidArgumentError(args.path + ": " + std::to_string(motion.num_frames()) +
                                     " frames; segmentation needs at least 2"));
  }
  auto trajectories = ComputeJointTrajectories(motion, *ParseTrajectoryFrame(args.frame));
  if (!trajectories.ok()) return Fail(kCommand, trajectories.status());
  auto positions_m = analysis::JointPositions(*trajectories, segment->value(), segment_name);
  if (!positions_m.ok()) return Fail(kCommand, positions_m.status().WithContext(args.path));
  const SegmentationOptions options = OptionsOf(args);
  auto result = analysis::SegmentTrajectory(*positions_m, trajectories->frame_rate_hz, options);
  if (!result.ok()) return Fail(kCommand, result.status());
  const int frames = static_cast<int>(positions_m->rows());
  if (args.json) {
    const std::optional<BodyPart> part = ParseBodyPart(args.part);
    nlohmann::json j = analysis::SegmentationJson(*result, options);
    j["options"]["preset"] = args.literal ? "literal" : "default";
    j["input"] = args.path;
    j["part"] = part ? nlohmann::json(std::string(BodyPartName(*part))) : nlohmann::json(nullptr);
    j["segment"] = segment_name;
    j["frame"] = args.frame;
    j["frames"] = frames;
    j["frame_rate_hz"] = trajectories->frame_rate_hz;
    j["warnings"] = loaded->warnings;
    PrintJson(j, "mocap");
    return 0;
  }
  PrintWarnings(*loaded);
  PrintOut(
      "%s (segment %s, %s frame): %d frames at %.6g Hz -> %d segments (%d velocity candidates, "
      "%d after variance check; %s options)\n",
      args.part.c_str(), segment_name.c_str(), args.frame.c_str(), frames,
      trajectories->frame_rate_hz, static_cast<int>(result->breakpoints.size()) - 1,
      result->num_velocity_candidates, result->num_after_variance_check,
      args.literal ? "literal" : "default");
  PrintOut("breakpoints:");
  for (int b : result->breakpoints) PrintOut(" %d", b);
  PrintOut("\n");
  return 0;
}

}  // namespace

void AddSegmentCommand(CLI::App& app, int* exit_code) {
  auto args = std::make_shared<SegmentArgs>();
  CLI::App* cmd = app.add_subcommand(
      "segment",
      "Cut one body part's trajectory into primitive-motion segments (Osaki & Uehara, "
      "Fig. 2-4) and print the breakpoints (frame indices; first and last frame included)");
  cmd->add_option("input", args->path, "motion file (.htr, .bvh, .amc with --skeleton)")
      ->required()
      ->check(InputFile());
  AddMotionInputOptions(cmd, &args->input);
  cmd->add_option("--part", args->part,
                  "body part (" + BodyPartNames() + ") or a segment name of the skeleton")
      ->required();
  cmd->add_option("--frame", args->frame,
                  "world: lab frame; root: body frame (root at origin, heading removed); "
                  "parent: joint minus parent joint in the body frame")
      ->capture_default_str()
      ->check(CLI::IsMember({"world", "root", "parent"}));
  cmd->add_flag("--literal", args->literal,
                "start from the paper's algorithm as printed (no smoothing, exact zero "
                "velocity, variance threshold 0, exact spatial match) instead of the defaults "
                "for 120 Hz data");
  // Help texts quote the library's defaults so that they cannot drift.
  const SegmentationOptions defaults = analysis::DefaultSegmentationOptions();
  const auto num = [](double v) { return text::FormatSignificant(v, 6); };
  args->tolerance_option =
      cmd->add_option("--tolerance", args->tolerance_m_per_s,
                      "zero-velocity tolerance, m/s (default " +
                          num(defaults.zero_velocity_tolerance_m_per_s) + "; literal 0)");
  args->smooth_option =
      cmd->add_option("--smooth", args->smooth_frames,
                      "moving-average window before differentiating, frames, odd (default " +
                          std::to_string(defaults.smoothing_window_frames) + "; literal 1 = off)");
  args->variance_option =
      cmd->add_option("--variance", args->variance_m2,
                      "variance threshold of the variance check, m^2 (default " +
                          num(defaults.variance_threshold_m2) + "; literal 0)");
  cmd->add_option("--spatial-match", args->spatial_match,
                  "when the spatial check takes the middle breakpoint to be the farthest point: "
                  "exact (the paper) or nearest (default: " +
                      std::string(analysis::SpatialMatchName(defaults.spatial_match)) +
                      "; literal: exact)")
      ->check(CLI::IsMember({"exact", "nearest"}));
  cmd->add_flag("--json", args->json, "machine-readable output");
  cmd->callback([args, exit_code] { *exit_code = RunSegment(*args); });
}

}  // namespace mocap::apps
