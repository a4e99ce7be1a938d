#include "mocap/reconstruct/marker_file_info.h"

#include "mocap/core/text.h"

namespace mocap::reconstruct {

double MissingFraction(const MarkerTrajectories& trajectories) {
  if (trajectories.positions_m.empty()) return 0.0;
  std::size_t missing = 0;
  for (const Eigen::Vector3d& p : trajectories.positions_m) missing += p.allFinite() ? 0 : 1;
  return static_cast<double>(missing) / static_cast<double>(trajectories.positions_m.size());
}

std::optional<MarkerFileFormat> MarkerFileFormatOf(const std::filesystem::path& path) {
  const std::string ext = text::ToLower(path.extension().string());
  if (ext == ".trc") return MarkerFileFormat::kTrc;
  if (ext == ".c3d") return MarkerFileFormat::kC3d;
  return std::nullopt;
}

LengthUnit ConvertedMarkerFileUnit(std::string_view input_unit) {
  const std::optional<LengthUnit> unit = ParseLengthUnit(input_unit);
  if (unit && (*unit == LengthUnit::kMetre || *unit == LengthUnit::kCentimetre)) return *unit;
  return LengthUnit::kMillimetre;
}

}  // namespace mocap::reconstruct
