#include "mocap/calib/wand_identification.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <iostream>
#include <utility>

namespace mocap::calib {
namespace {

// The most markers a wand file may have (wand.cc refuses more).
constexpr std::size_t kMaxWandMarkers = 16;

struct Candidate {
  // Blob indices from one end to the other, ordered along the line.
  std::array<int, kMaxWandMarkers> blobs{};
  bool reversed = false;  // true: the last blob is wand marker 0
};

// Largest |log(image ratio / nominal ratio)| over consecutive spacings, with
// the image spacings read forwards or backwards.
double RatioError(const double* spacing_px, std::size_t spacings,
                  const std::vector<double>& log_nominal, bool backwards) {
  double worst = 0.0;
  for (std::size_t k = 0; k + 1 < spacings; ++k) {
    const double a = backwards ? spacing_px[spacings - 1 - k] : spacing_px[k];
    const double b = backwards ? spacing_px[spacings - 2 - k] : spacing_px[k + 1];
    worst = std::max(worst, std::abs(std::log(b / a) - log_nominal[k]));
  }
  return worst;
}

enum class Outcome { kIdentified, kTooFew, kNoWand, kAmbiguous, kTooMany };

// Searches one camera's blobs; reused across views so its scratch vectors
// stop allocating once grown.
class ViewSearch {
 public:
  ViewSearch(const WandGeometry& wand, const WandIdentificationOptions& options)
      : options_(options), markers_(wand.marker_positions_m.size()) {
    for (std::size_t k = 2; k < markers_; ++k) {
      const std::vector<double>& x = wand.marker_positions_m;
      log_nominal_.push_back(std::log((x[k] - x[k - 1]) / (x[k - 1] - x[k - 2])));
    }
  }

  Outcome Run(const std::vector<Eigen::Vector2d>& blobs, Candidate* found) {
    if (blobs.size() < markers_) return Outcome::kTooFew;
    if (static_cast<int>(blobs.size()) > options_.max_blobs) return Outcome::kTooMany;
    blobs_ = &blobs;
    fitting_ = 0;
    clear_ = false;
    const int n = static_cast<int>(blobs.size());
    // Each set of collinear blobs has exactly one pair of extremes, so
    // enumerating unordered end pairs and the blobs between them visits
    // every set once.
    for (int a = 0; a < n; ++a) {
      for (int b = a + 1; b < n; ++b) {
        const Eigen::Vector2d axis =
            blobs[static_cast<std::size_t>(b)] - blobs[static_cast<std::size_t>(a)];
        const double length_px = axis.norm();
        if (!(length_px >= options_.min_image_length_px)) continue;
        const Eigen::Vector2d u = axis / length_px;
        const double tolerance_px =
            options_.line_tolerance_px + options_.line_tolerance_fraction * length_px;
        inner_.clear();
        for (int c = 0; c < n; ++c) {
          if (c == a || c == b) continue;
          const Eigen::Vector2d d =
              blobs[static_cast<std::size_t>(c)] - blobs[static_cast<std::size_t>(a)];
          const double along_px = d.dot(u);
          const double off_px = std::abs(d.x() * u.y() - d.y() * u.x());
          if (off_px <= tolerance_px && along_px > 0.0 && along_px < length_px) {
            inner_.push_back({along_px, c});
          }
        }
        if (inner_.size() < markers_ - 2) continue;
        std::sort(inner_.begin(), inner_.end());
        chosen_.assign(markers_ - 2, 0);
        if (Choose(a, b, 0, 0, found)) return Outcome::kAmbiguous;
      }
    }
    if (fitting_ == 0) return Outcome::kNoWand;
    return clear_ ? Outcome::kIdentified : Outcome::kAmbiguous;
  }

 private:
  // Picks inner blobs chosen_[depth..] from inner_[from..] in order; true as
  // soon as the view is known to be ambiguous (a second fitting set).
  bool Choose(int a, int b, std::size_t depth, std::size_t from, Candidate* found) {
    if (depth == markers_ - 2) return Evaluate(a, b, found);
    for (std::size_t i = from; i + (markers_ - 2 - depth) <= inner_.size(); ++i) {
      chosen_[depth] = i;
      if (Choose(a, b, depth + 1, i + 1, found)) return true;
    }
    return false;
  }

  bool Evaluate(int a, int b, Candidate* found) {
    const std::vector<Eigen::Vector2d>& blobs = *blobs_;
    Candidate candidate;
    candidate.blobs[0] = a;
    for (std::size_t k = 0; k < markers_ - 2; ++k)
      candidate.blobs[k + 1] = inner_[chosen_[k]].second;
    candidate.blobs[markers_ - 1] = b;
    std::array<double, kMaxWandMarkers> spacing_px{};
    for (std::size_t k = 0; k + 1 < markers_; ++k) {
      spacing_px[k] = (blobs[static_cast<std::size_t>(candidate.blobs[k + 1])] -
                       blobs[static_cast<std::size_t>(candidate.blobs[k])])
                          .norm();
      if (!(spacing_px[k] > 0.0)) return false;  // coincident blobs fit nothing
    }
    const double forwards = RatioError(spacing_px.data(), markers_ - 1, log_nominal_, false);
    const double backwards = RatioError(spacing_px.data(), markers_ - 1, log_nominal_, true);
    if (std::min(forwards, backwards) > options_.max_log_ratio_error) return false;
    if (++fitting_ > 1) return true;
    clear_ = std::abs(forwards - backwards) >= options_.orientation_margin;
    candidate.reversed = backwards < forwards;
    *found = candidate;
    return false;
  }

  const WandIdentificationOptions& options_;
  std::size_t markers_;
  std::vector<double> log_nominal_;
  const std::vector<Eigen::Vector2d>* blobs_ = nullptr;
  std::vector<std::pair<double, int>> inner_;  // (distance along the line, blob)
  std::vector<std::size_t> chosen_;            // indices into inner_
  int fitting_ = 0;
  bool clear_ = false;
};

}  // namespace

WandIdentification IdentifyWand(std::span<const BlobFrame> frames, int camera_count,
                                const WandGeometry& wand,
                                const WandIdentificationOptions& options) {
  const Status valid = ValidateWandGeometry(wand);
  MOCAP_CHECK(valid.ok() && camera_count >= 0,
              "IdentifyWand: invalid arguments: " + valid.ToString() + ", camera_count " +
                  std::to_string(camera_count));
  WandIdentification result;
  result.cameras.resize(static_cast<std::size_t>(camera_count));
  ViewSearch search(wand, options);
  const std::size_t markers = wand.marker_positions_m.size();
  for (const BlobFrame& frame : frames) {
    for (const CameraBlobs& view : frame.views) {
      MOCAP_CHECK(view.camera >= 0 && view.camera < camera_count,
                  "IdentifyWand: frame " + std::to_string(frame.frame) + " names camera " +
                      std::to_string(view.camera) + " of " + std::to_string(camera_count));
      WandIdentificationStats& stats = result.cameras[static_cast<std::size_t>(view.camera)];
      ++stats.frames;
      Candidate found;
      switch (search.Run(view.blobs_px, &found)) {
        case Outcome::kTooFew:
          ++stats.too_few;
          break;
        case Outcome::kTooMany:
          ++stats.too_many;
          break;
        case Outcome::kNoWand:
          ++stats.no_wand;
          break;
        case Outcome::kAmbiguous:
          ++stats.ambiguous;
          break;
        case Outcome::kIdentified:
          ++stats.identified;
          for (std::size_t m = 0; m < markers; ++m) {
            const int blob = found.blobs[found.reversed ? markers - 1 - m : m];
            result.observations.push_back({frame.frame, view.camera, static_cast<int>(m),
                                           view.blobs_px[static_cast<std::size_t>(blob)]});
          }
          break;
      }
    }
  }
  return result;
}

}  // namespace mocap::calib
