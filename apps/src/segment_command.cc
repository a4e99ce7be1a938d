#include "segment_command.h"

#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "cli_args.h"
#include "cli_output.h"
#include "mocap/core/analysis/segmentation.h"
#include "mocap/core/body_parts.h"
#include "mocap/core/kinematics.h"
#include "mocap/core/motion_file.h"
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

std::string Num(double v) {
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%.6g", v);
  return buffer;
}

std::string PartNames() {
  std::string names;
  for (int i = 0; i < kNumBodyParts; ++i) {
    if (i > 0) names += ", ";
    names += BodyPartName(static_cast<BodyPart>(i));
  }
  return names;
}

// The segment carrying `name`: a body part through the skeleton's naming
// convention, else a segment of that name.
Result<SegmentIndex> FindSegment(const Skeleton& skeleton, const std::string& name) {
  if (const std::optional<BodyPart> part = ParseBodyPart(name)) {
    const std::optional<BodyPartMap> map = DetectBodyPartMap(skeleton);
    if (!map) {
      // A skeleton of another convention may still name a segment so.
      if (auto index = skeleton.Find(name)) return *index;
      return NotFoundError("body part '" + name +
                           "' needs a skeleton with known segment names (CMU ASF or CMU BVH); "
                           "this one has none: give a segment name instead");
    }
    if (!map->Segment(*part).valid()) {
      return NotFoundError("the skeleton (" + std::string(SkeletonConventionName(map->convention)) +
                           ") has no segment for body part '" + name + "'");
    }
    return map->Segment(*part);
  }
  if (auto index = skeleton.Find(name)) return *index;
  return NotFoundError("'" + name +
                       "' is neither a body part nor a segment of the skeleton; "
                       "body parts: " +
                       PartNames());
}

std::string_view SpatialMatchName(SegmentationOptions::SpatialMatch match) {
  return match == SegmentationOptions::SpatialMatch::kExact ? "exact" : "nearest";
}

int RunSegment(const SegmentArgs& args) {
  auto loaded = LoadMotionInput(args.path, args.input);
  if (!loaded.ok()) return Fail(kCommand, loaded.status());
  const Motion& motion = loaded->motion;
  auto segment = FindSegment(motion.skeleton(), args.part);
  if (!segment.ok()) return Fail(kCommand, segment.status());
  const std::string segment_name = motion.skeleton().segment(*segment).name;
  if (motion.num_frames() < 2) {
    return Fail(kCommand,
                InvalidArgumentError(args.path + ": " + std::to_string(motion.num_frames()) +
                                     " frames; segmentation needs at least 2"));
  }

  auto trajectories = ComputeJointTrajectories(motion, *ParseTrajectoryFrame(args.frame));
  if (!trajectories.ok()) return Fail(kCommand, trajectories.status());
  const int joint = segment->value();
  const analysis::PointSequence positions_m = trajectories->positions_m.middleCols(3 * joint, 3);
  for (Eigen::Index f = 0; f < positions_m.rows(); ++f) {
    if (!positions_m.row(f).allFinite()) {
      char time[32];
      std::snprintf(time, sizeof(time), "%.3f", SampleTime(f, trajectories->frame_rate_hz).count());
      return Fail(
          kCommand,
          InvalidArgumentError(
              args.path + ": segment '" + segment_name + "' has no position at frame " +
              std::to_string(f) + " (t = " + time +
              " s; missing sample here or in a parent segment); fill or cut the gap first"));
    }
  }

  SegmentationOptions options = args.literal ? analysis::LiteralSegmentationOptions()
                                             : analysis::DefaultSegmentationOptions();
  if (*args.tolerance_option) options.zero_velocity_tolerance_m_per_s = args.tolerance_m_per_s;
  if (*args.smooth_option) options.smoothing_window_frames = args.smooth_frames;
  if (*args.variance_option) options.variance_threshold_m2 = args.variance_m2;
  if (args.spatial_match == "exact") {
    options.spatial_match = SegmentationOptions::SpatialMatch::kExact;
  } else if (args.spatial_match == "nearest") {
    options.spatial_match = SegmentationOptions::SpatialMatch::kNearestBreakpoint;
  }
  auto result = analysis::SegmentTrajectory(positions_m, trajectories->frame_rate_hz, options);
  if (!result.ok()) return Fail(kCommand, result.status());
  const int num_segments = static_cast<int>(result->breakpoints.size()) - 1;
  const std::optional<BodyPart> part = ParseBodyPart(args.part);

  if (args.json) {
    nlohmann::json j;
    j["input"] = args.path;
    j["part"] = part ? nlohmann::json(std::string(BodyPartName(*part))) : nlohmann::json(nullptr);
    j["segment"] = segment_name;
    j["frame"] = args.frame;
    j["frames"] = positions_m.rows();
    j["frame_rate_hz"] = trajectories->frame_rate_hz;
    j["breakpoints"] = result->breakpoints;
    j["segments"] = num_segments;
    j["velocity_candidates"] = result->num_velocity_candidates;
    j["after_variance_check"] = result->num_after_variance_check;
    j["options"] = {
        {"preset", args.literal ? "literal" : "default"},
        {"zero_velocity_tolerance_m_per_s", options.zero_velocity_tolerance_m_per_s},
        {"smoothing_window_frames", options.smoothing_window_frames},
        {"variance_threshold_m2", options.variance_threshold_m2},
        {"spatial_check", options.spatial_check},
        {"spatial_match", std::string(SpatialMatchName(options.spatial_match))},
    };
    j["warnings"] = loaded->warnings;
    PrintJson(j, "mocap");
    return 0;
  }
  for (const std::string& w : loaded->warnings) std::cerr << "mocap: warning: " << w << "\n";
  PrintOut(
      "%s (segment %s, %s frame): %d frames at %.6g Hz -> %d segments (%d velocity candidates, "
      "%d after variance check; %s options)\n",
      args.part.c_str(), segment_name.c_str(), args.frame.c_str(),
      static_cast<int>(positions_m.rows()), trajectories->frame_rate_hz, num_segments,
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
                  "body part (" + PartNames() + ") or a segment name of the skeleton")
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
  args->tolerance_option =
      cmd->add_option("--tolerance", args->tolerance_m_per_s,
                      "zero-velocity tolerance, m/s (default " +
                          Num(defaults.zero_velocity_tolerance_m_per_s) + "; literal 0)");
  args->smooth_option =
      cmd->add_option("--smooth", args->smooth_frames,
                      "moving-average window before differentiating, frames, odd (default " +
                          std::to_string(defaults.smoothing_window_frames) + "; literal 1 = off)");
  args->variance_option =
      cmd->add_option("--variance", args->variance_m2,
                      "variance threshold of the variance check, m^2 (default " +
                          Num(defaults.variance_threshold_m2) + "; literal 0)");
  cmd->add_option("--spatial-match", args->spatial_match,
                  "when the spatial check takes the middle breakpoint to be the farthest point: "
                  "exact (the paper) or nearest (default: " +
                      std::string(SpatialMatchName(defaults.spatial_match)) + "; literal: exact)")
      ->check(CLI::IsMember({"exact", "nearest"}));
  cmd->add_flag("--json", args->json, "machine-readable output");
  cmd->callback([args, exit_code] { *exit_code = RunSegment(*args); });
}

}  // namespace mocap::apps
