// IR marker images for tests that feed emulated cameras: Gaussian spots on a
// dark background at known sub-pixel centres, and how far detected
// centroids are from them.
#pragma once
#include <Eigen/Core>
#include <cstdint>
#include <vector>

namespace mocap::testing {

struct MarkerSpots {
  std::vector<Eigen::Vector2d> centres_px;
  double sigma_px = 1.6;
  double peak_dn = 230.0;     // above the background
  double background_dn = 8.0;
};

// width * height grey bytes, row-major.
void DrawMarkerSpots(const MarkerSpots& spots, int width_px, int height_px, std::vector<std::uint8_t>& grey);

struct SpotMatch {
  int matched = 0;        // centres with a centroid within the distance asked
  double worst_px = 0.0;  // largest distance from a centre to its nearest centroid
};
SpotMatch MatchSpots(const MarkerSpots& spots, const std::vector<Eigen::Vector2d>& centroids_px,
                     double within_px);

}  // namespace mocap::testing
