#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "cli_output.h"
#include "marker_file_commands.h"
#include "mocap/core/body_parts.h"
#include "mocap/reconstruct/marker_files.h"
#include "motion_commands.h"
#include "motion_input.h"

namespace mocap::apps {
namespace {

constexpr std::string_view kCommand = "mocap";

// What `mocap info` says of a motion's skeleton.
struct SkeletonFacts {
  int joints = 0;  // segments that are not end sites
  std::vector<std::string> roots;
  std::optional<BodyPartMap> parts;
  explicit SkeletonFacts(const Skeleton& s) : parts(DetectBodyPartMap(s)) {
    for (const Segment& seg : s.segments()) joints += seg.end_site ? 0 : 1;
    for (SegmentIndex r : s.Roots()) roots.push_back(s.segment(r).name);
  }
};

nlohmann::json InfoJson(const std::string& path, const LoadedMotion& loaded,
                        const SkeletonFacts& facts, double duration_s) {
  const Motion& m = loaded.motion;
  nlohmann::json j;
  j["file"] = path;
  j["format"] = std::string(MotionFormatName(loaded.format));
  j["segments"] = m.skeleton().size();
  j["joints"] = facts.joints;
  j["end_sites"] = m.skeleton().size() - facts.joints;
  j["roots"] = facts.roots;
  j["frames"] = m.num_frames();
  j["frame_rate_hz"] = m.frame_rate_hz();
  j["duration_s"] = duration_s;
  j["length_unit"] = loaded.length_unit;
  j["angle_unit"] = loaded.angle_unit;
  j["up_axis"] = std::string(AxisName(m.up_axis()));
  j["body_part_convention"] =
      facts.parts ? nlohmann::json(std::string(SkeletonConventionName(facts.parts->convention)))
                  : nlohmann::json(nullptr);
  j["warnings"] = loaded.warnings;
  return j;
}

int RunInfo(const MotionFileArg& in, bool json) {
  if (reconstruct::IsMarkerFile(in.path)) return RunMarkerInfo(in, json);
  auto loaded = LoadMotionInput(in.path, in);
  if (!loaded.ok()) return Fail(kCommand, loaded.status());
  const Motion& m = loaded->motion;
  const SkeletonFacts facts(m.skeleton());
  const double duration_s = m.frame_rate_hz() > 0 ? m.num_frames() / m.frame_rate_hz() : 0.0;
  if (json) {
    PrintJson(InfoJson(in.path, *loaded, facts, duration_s), "mocap");
    return 0;
  }
  const int segments = m.skeleton().size();
  PrintWarnings(*loaded);
  PrintOut("file:          %s\n", in.path.c_str());
  PrintOut("format:        %s\n", std::string(MotionFormatName(loaded->format)).c_str());
  PrintOut("segments:      %d (%d joints, %d end sites), roots: ", segments, facts.joints,
           segments - facts.joints);
  for (std::size_t i = 0; i < facts.roots.size(); ++i) {
    PrintOut("%s%s", i ? ", " : "", facts.roots[i].c_str());
  }
  PrintOut("\nframes:        %d at %.6g Hz (%.3f s)\n", m.num_frames(), m.frame_rate_hz(),
           duration_s);
  PrintOut("units:         length %s, angles %s (read as metres, radians)\n",
           loaded->length_unit.c_str(), loaded->angle_unit.c_str());
  PrintOut("up axis:       %s\n", std::string(AxisName(m.up_axis())).c_str());
  PrintOut("body parts:    %s\n",
           facts.parts ? std::string(SkeletonConventionName(facts.parts->convention)).c_str()
                       : "no known naming convention");
  return 0;
}

}  // namespace

void AddInfoCommand(CLI::App& app, int* exit_code) {
  auto in = std::make_shared<MotionFileArg>();
  auto json = std::make_shared<bool>(false);
  CLI::App* cmd = app.add_subcommand(
      "info",
      "Print format, segment/joint count, frame count, frame rate and units of a "
      "motion file (HTR, BVH, ASF, ASF/AMC), or marker count, frame count, rate and "
      "units of a marker file (TRC, C3D)");
  AddMotionFileArg(cmd, in.get(), "motion or marker file (.htr, .bvh, .asf, .amc, .trc, .c3d)");
  cmd->add_flag("--json", *json, "machine-readable output");
  cmd->callback([=] { *exit_code = RunInfo(*in, *json); });
}

}  // namespace mocap::apps
