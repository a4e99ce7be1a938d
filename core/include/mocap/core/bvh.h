// BVH (Biovision hierarchy) reading. Every joint's CHANNELS line sets its own
// channel and rotation order: "Zrotation Xrotation Yrotation" means
// R = Rz * Rx * Ry. Joints may carry position channels (six-channel joints).
// End Sites become end-site segments named "<parent>_end".
#pragma once

#include <filesystem>
#include <optional>
#include <string_view>

#include "mocap/core/motion_file.h"
#include "mocap/core/status.h"

namespace mocap {

struct BvhReadOptions {
  // Unit of OFFSET and position values. BVH files do not say; nullopt picks
  // one from the skeleton's standing height (m, cm, mm or CMU units) and
  // reports the choice in LoadedMotion::length_unit and a warning.
  std::optional<LengthUnit> length_unit;
};

Result<LoadedMotion> ReadBvh(const std::filesystem::path& path,
                             const BvhReadOptions& options = {});
Result<LoadedMotion> ParseBvh(std::string_view text, std::string_view file_name,
                              const BvhReadOptions& options = {});

// The unit ReadBvh would guess for a skeleton whose base-pose height (highest
// minus lowest joint along the up axis) is `height_in_file_units`.
std::optional<LengthUnit> GuessLengthUnitFromHeight(double height_in_file_units);

}  // namespace mocap
