// The calibration props' geometry: the wand (collinear markers at known
// positions along it) and the L-frame (markers at known places on the floor).
// Stored as small versioned YAML files in millimetres, so a user can type them
// from a tape measure; held here in metres.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "mocap/core/status.h"

namespace mocap::calib {

inline constexpr int kPropFileVersion = 1;

struct WandGeometry {
  std::string name = "wand";
  // Marker centres along the wand axis, metres from the first marker:
  // strictly increasing, first 0, neighbours at least a marker diameter
  // apart. 3 to 16; the spacings must differ (at least 10% between
  // neighbours' ratio and its inverse) so the two ends can be told apart in
  // an image.
  std::vector<double> marker_positions_m;
  double marker_diameter_m = 0.014;
  double length_m() const { return marker_positions_m.empty() ? 0.0 : marker_positions_m.back(); }
};
Status ValidateWandGeometry(const WandGeometry& wand);

// File form:
//   # mocap wand: marker centres along the wand axis, millimetres
//   version: 1
//   name: wand-500
//   units: mm
//   marker_positions_mm: [0, 200, 500]
//   marker_diameter_mm: 14
Result<WandGeometry> ReadWandGeometry(const std::filesystem::path& path);
Result<WandGeometry> ParseWandGeometry(std::string_view text, std::string_view file_name);
std::string FormatWandGeometry(const WandGeometry& wand);
Status WriteWandGeometry(const WandGeometry& wand, const std::filesystem::path& path);

// L-frame frame: origin on the floor below the corner marker, x along the
// long arm, y along the short arm, z up (right-handed). Placing the L-frame
// defines the world frame: world = L-frame frame.
struct LFrameGeometry {
  std::string name = "lframe";
  // Marker centres in the L-frame frame, metres (z is the centre's height
  // above the floor). 3 to 16, at least a diameter apart, not collinear (one
  // 5 mm or more off the line through the farthest pair), and each marker
  // identifiable from pairwise distances: no relabelling but the identity
  // keeps every pairwise distance within 5 mm. (Single equal distances are
  // fine: the usual 4-marker frame has 0-3 and 1-2 both 300 mm.)
  std::vector<Eigen::Vector3d> markers_m;
  double marker_diameter_m = 0.014;
};
Status ValidateLFrameGeometry(const LFrameGeometry& lframe);

// File form:
//   # mocap L-frame: marker centres, millimetres; x long arm, y short arm, z up
//   version: 1
//   name: lframe
//   units: mm
//   markers_mm: [[0, 0, 17], [200, 0, 17], [500, 0, 17], [0, 300, 17]]
//   marker_diameter_mm: 14
Result<LFrameGeometry> ReadLFrameGeometry(const std::filesystem::path& path);
Result<LFrameGeometry> ParseLFrameGeometry(std::string_view text, std::string_view file_name);
std::string FormatLFrameGeometry(const LFrameGeometry& lframe);
Status WriteLFrameGeometry(const LFrameGeometry& lframe, const std::filesystem::path& path);

}  // namespace mocap::calib
