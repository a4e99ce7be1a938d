// Reading any supported motion file, and what the file said about itself.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "mocap/core/motion.h"
#include "mocap/core/status.h"

namespace mocap {

enum class MotionFormat { kHtr, kBvh, kAsfAmc };
std::string_view MotionFormatName(MotionFormat format);  // "HTR", "BVH", "ASF/AMC"

// Length units found in motion files, with their size in metres.
enum class LengthUnit { kMetre, kCentimetre, kMillimetre, kInch, kCmuAsf };
std::string_view LengthUnitName(LengthUnit unit);  // "m", "cm", "mm", "in", "cmu"
double MetresPerUnit(LengthUnit unit);
std::optional<LengthUnit> ParseLengthUnit(std::string_view text);

// A motion plus what its file said (units as written, before conversion to
// SI) and anything the reader accepted but wants the user to know.
struct LoadedMotion {
  MotionFormat format = MotionFormat::kHtr;
  Motion motion;
  std::string length_unit;  // as in the file, e.g. "mm", or how it was chosen
  std::string angle_unit;   // "degrees" or "radians"
  std::vector<std::string> warnings;
};

// Picks the reader from the extension (.htr, .bvh, .amc; an AMC needs
// `skeleton_path`, its ASF).
Result<LoadedMotion> ReadMotionFile(
    const std::filesystem::path& path,
    const std::optional<std::filesystem::path>& skeleton_path = std::nullopt);

}  // namespace mocap
