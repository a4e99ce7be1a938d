// Where each camera has seen the wand while it is waved: an 8x8 grid over
// the image, and the count of frames in which the camera saw every wand
// marker (the frames the rig solve can use). The console colours the grid
// and turns a camera green when it has enough.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <span>
#include <vector>

namespace mocap::live {

class CoverageGrid {
 public:
  static constexpr int kCells = 8;  // per side

  // `image_sizes_px`: width and height of each camera.
  CoverageGrid(std::vector<Eigen::Vector2i> image_sizes_px, int wand_markers);

  // One camera's blobs in one frame set: a sample when it saw exactly the
  // wand's markers; each of their cells counts it.
  void Add(int camera, std::span<const Eigen::Vector2d> blobs_px);
  void Reset();

  int cameras() const { return static_cast<int>(sizes_.size()); }
  std::int64_t samples(int camera) const { return samples_[camera]; }
  // Row-major, row 0 at the top of the image.
  std::span<const std::int64_t> cells(int camera) const;
  // Share of the 64 cells with at least one sample, in [0, 1].
  double filled_fraction(int camera) const;

 private:
  std::vector<Eigen::Vector2i> sizes_;
  int wand_markers_;
  std::vector<std::int64_t> samples_;
  std::vector<std::int64_t> cells_;  // camera-major, kCells * kCells each
};

// Blobs that stay put (other cameras' strobes, reflections) are not the
// wand: a blob within `radius_px` of where blobs have been for
// `static_frames` consecutive-ish frames is static. Per camera, at most
// `max_places` places are followed (a crowded image just counts as none).
class StaticBlobFilter {
 public:
  StaticBlobFilter(int cameras, double radius_px = 1.5, int static_frames = 60,
                   int max_places = 64);
  // The blobs of `camera` in frame `frame` that are not static, into `moving`.
  void Filter(int camera, std::int64_t frame, std::span<const Eigen::Vector2d> blobs_px,
              std::vector<Eigen::Vector2d>* moving);

 private:
  struct Place {
    Eigen::Vector2d at_px;
    int hits = 0;
    std::int64_t last_frame = 0;
  };
  double radius_px_;
  int static_frames_;
  std::size_t max_places_;
  std::vector<std::vector<Place>> places_;  // per camera
};

}  // namespace mocap::live
