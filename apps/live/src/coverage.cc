#include "mocap/live/coverage.h"

#include <algorithm>
#include <cmath>

namespace mocap::live {

CoverageGrid::CoverageGrid(std::vector<Eigen::Vector2i> image_sizes_px, int wand_markers)
    : sizes_(std::move(image_sizes_px)), wand_markers_(wand_markers) {
  Reset();
}

void CoverageGrid::Reset() {
  samples_.assign(sizes_.size(), 0);
  cells_.assign(sizes_.size() * kCells * kCells, 0);
}

void CoverageGrid::Add(int camera, std::span<const Eigen::Vector2d> blobs_px) {
  if (camera < 0 || camera >= cameras()) return;
  if (static_cast<int>(blobs_px.size()) != wand_markers_) return;
  const Eigen::Vector2i& size = sizes_[camera];
  ++samples_[camera];
  for (const Eigen::Vector2d& blob : blobs_px) {
    if (!blob.allFinite()) continue;
    // Pixel centres run from 0 to size - 1; cells split [-0.5, size - 0.5).
    // Clamped as doubles: a wild centroid must not overflow the cast.
    const auto cell = [](double at_px, int size_px) {
      return static_cast<int>(
          std::clamp(std::floor((at_px + 0.5) * kCells / size_px), 0.0, kCells - 1.0));
    };
    const int column = cell(blob.x(), size.x());
    const int row = cell(blob.y(), size.y());
    ++cells_[static_cast<std::size_t>(camera) * kCells * kCells + row * kCells + column];
  }
}

std::span<const std::int64_t> CoverageGrid::cells(int camera) const {
  return std::span<const std::int64_t>(cells_).subspan(
      static_cast<std::size_t>(camera) * kCells * kCells, kCells * kCells);
}

double CoverageGrid::filled_fraction(int camera) const {
  const auto c = cells(camera);
  return static_cast<double>(std::count_if(c.begin(), c.end(), [](auto n) { return n > 0; })) /
         (kCells * kCells);
}

StaticBlobFilter::StaticBlobFilter(int cameras, double radius_px, int static_frames, int max_places)
    : radius_px_(radius_px),
      static_frames_(static_frames),
      max_places_(static_cast<std::size_t>(max_places)),
      places_(static_cast<std::size_t>(std::max(0, cameras))) {}

void StaticBlobFilter::Filter(int camera, std::int64_t frame,
                              std::span<const Eigen::Vector2d> blobs_px,
                              std::vector<Eigen::Vector2d>* moving) {
  moving->clear();
  if (camera < 0 || camera >= static_cast<int>(places_.size())) return;
  std::vector<Place>& places = places_[camera];
  // A place not seen for a few frames is forgotten: a moving marker leaves
  // one behind every frame.
  std::erase_if(places, [&](const Place& p) { return frame - p.last_frame > 5; });
  const double radius2 = radius_px_ * radius_px_;
  for (const Eigen::Vector2d& blob : blobs_px) {
    Place* near = nullptr;
    for (Place& place : places) {
      if ((place.at_px - blob).squaredNorm() <= radius2) {
        near = &place;
        break;
      }
    }
    if (near != nullptr) {
      if (near->last_frame != frame) ++near->hits;
      near->last_frame = frame;
      if (near->hits >= static_frames_) continue;  // static: not the wand
    } else if (places.size() < max_places_) {
      places.push_back({blob, 1, frame});
    }
    moving->push_back(blob);
  }
}

}  // namespace mocap::live
