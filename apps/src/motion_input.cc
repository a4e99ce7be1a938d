#include "motion_input.h"
#include "cli_args.h"

#include <cctype>
#include <filesystem>
#include <optional>

#include "mocap/core/asf_amc.h"
#include "mocap/core/bvh.h"

namespace mocap::apps {

void AddMotionInputOptions(CLI::App* cmd, MotionInputOptions* in) {
  cmd->add_option("--skeleton", in->skeleton, "ASF skeleton of an AMC motion")
      ->check(InputFile());
  cmd->add_option("--bvh-unit", in->bvh_unit,
                  "length unit of a BVH file: m, cm, mm, in or cmu (default: "
                  "guessed from the skeleton's height)")
      ->check(CLI::IsMember({"m", "cm", "mm", "in", "cmu"}));
  cmd->add_option("--amc-rate", in->amc_rate_hz,
                  "frame rate of an AMC motion in Hz (AMC files do not say; default 120)")
      ->check(CLI::PositiveNumber);
}

Result<LoadedMotion> LoadMotionInput(const std::string& path, const MotionInputOptions& in) {
  namespace fs = std::filesystem;
  std::string ext = fs::path(path).extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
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

}  // namespace mocap::apps
