#include "mocap/calib/observations.h"

#include <algorithm>
#include <cmath>
#include <unordered_map>

namespace mocap::calib {
namespace {

// Blobs whose cell index would be beyond this (or not finite) are no place
// (casting a double beyond int's range is undefined); the margin leaves room
// for the neighbouring cells looked at.
constexpr double kMaxCell = 1 << 30;

// Grid cell of a pixel; cells are radius_px wide, so a static blob's
// centroid jitter stays within a cell and its neighbours.
std::int64_t CellKey(int x, int y) { return (static_cast<std::int64_t>(x) << 32) ^ static_cast<std::uint32_t>(y); }

}  // namespace

std::vector<std::int64_t> RemoveStaticBlobs(std::span<BlobFrame> frames, int camera_count,
                                            const StaticBlobOptions& options) {
  const auto cameras = static_cast<std::size_t>(std::max(camera_count, 0));
  std::vector<std::int64_t> removed(cameras, 0);
  std::vector<std::int64_t> frames_of_camera(cameras, 0);
  // Per camera: cell -> frames with a blob in it (each frame counted once).
  std::vector<std::unordered_map<std::int64_t, std::int64_t>> counts(cameras);
  std::vector<std::int64_t> seen_cells;
  const double cell = std::max(options.radius_px, 1e-3);
  auto has_place = [cell](const Eigen::Vector2d& p) {
    return std::abs(p.x() / cell) < kMaxCell && std::abs(p.y() / cell) < kMaxCell;  // false for NaN
  };
  auto cell_of = [cell](const Eigen::Vector2d& p) {
    return std::pair<int, int>(static_cast<int>(std::floor(p.x() / cell)), static_cast<int>(std::floor(p.y() / cell)));
  };
  for (const BlobFrame& frame : frames) {
    for (const CameraBlobs& view : frame.views) {
      if (view.camera < 0 || static_cast<std::size_t>(view.camera) >= cameras) continue;
      const auto c = static_cast<std::size_t>(view.camera);
      ++frames_of_camera[c];
      seen_cells.clear();
      for (const Eigen::Vector2d& blob : view.blobs_px) {
        if (!has_place(blob)) continue;  // the solve refuses a non-finite one, naming it
        const auto [x, y] = cell_of(blob);
        seen_cells.push_back(CellKey(x, y));
      }
      std::sort(seen_cells.begin(), seen_cells.end());
      seen_cells.erase(std::unique(seen_cells.begin(), seen_cells.end()), seen_cells.end());
      for (std::int64_t key : seen_cells) ++counts[c][key];
    }
  }
  for (BlobFrame& frame : frames) {
    for (CameraBlobs& view : frame.views) {
      if (view.camera < 0 || static_cast<std::size_t>(view.camera) >= cameras) continue;
      const auto c = static_cast<std::size_t>(view.camera);
      if (frames_of_camera[c] < options.min_frames) continue;
      const double limit = options.min_fraction * static_cast<double>(frames_of_camera[c]);
      auto is_static = [&](const Eigen::Vector2d& blob) {
        if (!has_place(blob)) return false;
        const auto [x, y] = cell_of(blob);
        // A static blob near a cell edge splits its count between cells:
        // take the 2x2 block of cells around it with the most.
        const int dx = (blob.x() / cell - x) < 0.5 ? -1 : 1;
        const int dy = (blob.y() / cell - y) < 0.5 ? -1 : 1;
        std::int64_t sum = 0;
        for (int i : {0, dx}) {
          for (int j : {0, dy}) {
            auto it = counts[c].find(CellKey(x + i, y + j));
            if (it != counts[c].end()) sum += it->second;
          }
        }
        return static_cast<double>(sum) >= limit;
      };
      const auto before = view.blobs_px.size();
      view.blobs_px.erase(std::remove_if(view.blobs_px.begin(), view.blobs_px.end(), is_static), view.blobs_px.end());
      removed[c] += static_cast<std::int64_t>(before - view.blobs_px.size());
    }
  }
  return removed;
}

}  // namespace mocap::calib
