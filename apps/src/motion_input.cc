#include "motion_input.h"

#include <filesystem>
#include <iostream>
#include <optional>

#include "cli_args.h"
#include "mocap/core/asf_amc.h"
#include "mocap/core/body_parts.h"
#include "mocap/core/bvh.h"
#include "mocap/core/text.h"

namespace mocap::apps {

void AddMotionInputOptions(CLI::App* cmd, MotionInputOptions* in) {
  cmd->add_option("--skeleton", in->skeleton, "ASF skeleton of an AMC motion")->check(InputFile());
  cmd->add_option("--bvh-unit", in->bvh_unit,
                  "length unit of a BVH file: m, cm, mm, in or cmu (default: "
                  "guessed from the skeleton's height)")
      ->check(CLI::IsMember({"m", "cm", "mm", "in", "cmu"}));
  cmd->add_option("--amc-rate", in->amc_rate_hz,
                  "frame rate of an AMC motion in Hz (AMC files do not say; default 120)")
      ->check(CLI::PositiveNumber);
}

namespace {

// A skeleton named by another tool's convention: say which segments were
// taken for the body parts, so a wrong match shows.
Result<LoadedMotion> NoteBodyParts(const std::string& path, Result<LoadedMotion> loaded) {
  if (!loaded.ok()) return loaded;
  const Skeleton& skeleton = loaded->motion.skeleton();
  const std::optional<BodyPartMap> map = DetectBodyPartMap(skeleton);
  if (map && map->convention != SkeletonConvention::kCmuAsf &&
      map->convention != SkeletonConvention::kCmuBvh) {
    std::cerr << "mocap: note: " << path << ": body parts from its "
              << SkeletonConventionName(map->convention)
              << " segment names: " << DescribeBodyPartMap(skeleton, *map) << "\n";
  }
  return loaded;
}

Result<LoadedMotion> ReadMotionInput(const std::string& path, const MotionInputOptions& in) {
  namespace fs = std::filesystem;
  const std::string ext = text::ToLower(fs::path(path).extension().string());
  if (!in.bvh_unit.empty()) {
    if (ext != ".bvh") {
      return InvalidArgumentError("--bvh-unit applies to BVH input only, not " + path);
    }
    BvhReadOptions options;
    options.length_unit = ParseLengthUnit(in.bvh_unit);
    return ReadBvh(path, options);
  }
  if (in.amc_rate_hz > 0) {
    if (ext != ".amc" || in.skeleton.empty()) {
      return InvalidArgumentError("--amc-rate applies to AMC input with --skeleton only, not " +
                                  path);
    }
    AsfAmcReadOptions options;
    options.frame_rate_hz = in.amc_rate_hz;
    return ReadAsfAmc(in.skeleton, path, options);
  }
  if (!in.skeleton.empty() && ext != ".amc") {
    return InvalidArgumentError("--skeleton is for AMC motions only, not " + path);
  }
  std::optional<fs::path> skeleton;
  if (!in.skeleton.empty()) skeleton = in.skeleton;
  return ReadMotionFile(path, skeleton);
}

}  // namespace

Result<LoadedMotion> LoadMotionInput(const std::string& path, const MotionInputOptions& in) {
  return NoteBodyParts(path, ReadMotionInput(path, in));
}

void PrintWarnings(const LoadedMotion& loaded) {
  for (const std::string& w : loaded.warnings) std::cerr << "mocap: warning: " << w << "\n";
}

void AddMotionFileArg(CLI::App* cmd, MotionFileArg* in, const char* what) {
  cmd->add_option("input", in->path, what)->required()->check(InputFile());
  AddMotionInputOptions(cmd, in);
}

OutputRules InputRules(const MotionFileArg& in, std::vector<std::string> extensions) {
  OutputRules rules;
  rules.extensions = std::move(extensions);
  rules.inputs = {in.path};
  if (!in.skeleton.empty()) rules.inputs.emplace_back(in.skeleton);
  return rules;
}

}  // namespace mocap::apps
