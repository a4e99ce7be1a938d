// Acclaim ASF (skeleton) and AMC (motion) reading, as the CMU and HDM05
// databases write them. Each ASF bone becomes a segment whose origin is the
// bone's proximal joint and whose frame is the bone's "axis" frame; leaf
// bones get an end-site segment "<bone>_end" at their tip.
#pragma once

#include <filesystem>
#include <optional>
#include <string_view>

#include "mocap/core/motion_file.h"
#include "mocap/core/status.h"

namespace mocap {

struct AsfAmcReadOptions {
  // AMC files do not store their rate. nullopt: 120 Hz (CMU, HDM05 at 120),
  // with a warning saying so.
  std::optional<double> frame_rate_hz;
};

// Skeleton only: a motion with zero frames.
Result<LoadedMotion> ReadAsf(const std::filesystem::path& asf_path);
Result<LoadedMotion> ReadAsfAmc(const std::filesystem::path& asf_path,
                                const std::filesystem::path& amc_path,
                                const AsfAmcReadOptions& options = {});
// File names are used in error messages only. An empty amc_text with an
// empty amc_name reads the skeleton only.
Result<LoadedMotion> ParseAsfAmc(std::string_view asf_text,
                                 std::string_view asf_name,
                                 std::string_view amc_text,
                                 std::string_view amc_name,
                                 const AsfAmcReadOptions& options = {});

}  // namespace mocap
