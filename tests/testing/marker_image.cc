#include "mocap/testing/marker_image.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace mocap::testing {

void DrawMarkerSpots(const MarkerSpots& spots, int width_px, int height_px, std::vector<std::uint8_t>& grey) {
  const std::size_t w = static_cast<std::size_t>(width_px);
  grey.assign(w * static_cast<std::size_t>(height_px),
              static_cast<std::uint8_t>(std::lround(spots.background_dn)));
  const int reach = static_cast<int>(std::ceil(4.0 * spots.sigma_px));
  for (const Eigen::Vector2d& c : spots.centres_px) {
    const int x0 = std::max(0, static_cast<int>(c.x()) - reach);
    const int x1 = std::min(width_px - 1, static_cast<int>(c.x()) + reach);
    const int y0 = std::max(0, static_cast<int>(c.y()) - reach);
    const int y1 = std::min(height_px - 1, static_cast<int>(c.y()) + reach);
    for (int y = y0; y <= y1; ++y) {
      for (int x = x0; x <= x1; ++x) {
        const double r2 = (x - c.x()) * (x - c.x()) + (y - c.y()) * (y - c.y());
        const double v = spots.background_dn + spots.peak_dn * std::exp(-r2 / (2.0 * spots.sigma_px * spots.sigma_px));
        grey[static_cast<std::size_t>(y) * w + static_cast<std::size_t>(x)] =
            static_cast<std::uint8_t>(std::lround(std::min(255.0, v)));
      }
    }
  }
}

SpotMatch MatchSpots(const MarkerSpots& spots, const std::vector<Eigen::Vector2d>& centroids_px,
                     double within_px) {
  SpotMatch match;
  for (const Eigen::Vector2d& c : spots.centres_px) {
    double best = std::numeric_limits<double>::infinity();
    for (const Eigen::Vector2d& centroid : centroids_px) best = std::min(best, (centroid - c).norm());
    if (best <= within_px) ++match.matched;
    match.worst_px = std::max(match.worst_px, best);
  }
  return match;
}

}  // namespace mocap::testing
