// Finds marker images in IR frames: bright blobs on a dark background, each
// reduced to an intensity-weighted sub-pixel centroid with the background
// removed, filtered by area and roundness.
//
// The algorithm, in short (details in marker_detector.cc):
// - Threshold: fixed, or automatic per frame: the background level and the
//   noise are estimated from a sparse sample of pixels (a few rows, every
//   n-th pixel, sigma-clipped), threshold = background + max(k noise, minimum
//   contrast).
// - One pass over the rows finds runs of lit pixels (value > threshold, not
//   masked, inside a region of interest) with a SIMD scan that skips dark
//   stretches 64 pixels at a time; runs are joined into blobs with
//   8-connectivity (run-length union-find).
// - Per blob: weights w = value - background; the centroid sums the blob's
//   pixels plus the unlit pixels of its bounding box grown by a margin
//   (weight max(0, w)), because the blur tail below the threshold carries
//   sub-pixel information; roundness from the weighted second moments of the
//   lit pixels. Optionally a merged blob (two markers touching) is split in
//   two where its intensity profile along the major axis dips between two
//   maxima (a saddle).
// - Real-time: after Create and the first frames, Detect allocates nothing,
//   throws nothing and logs nothing.
//
// Intensities in the options are DN at 8-bit scale and are multiplied by
// 2^(bits - 8) for Y10/Y16 frames, so one set of options fits every format
// (the simulator's NoiseOptions use the same convention). Pixels: (0, 0) is
// the centre of the top-left pixel.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "mocap/capture/detection.h"
#include "mocap/capture/frame.h"
#include "mocap/core/status.h"

namespace mocap::capture {

enum class ThresholdMode {
  kFixed,      // DetectorOptions::threshold_dn
  kAutomatic,  // background + max(noise_sigmas * noise, min_contrast_dn), per frame
};
std::string_view ThresholdModeName(ThresholdMode mode);  // "fixed", "automatic"

// A rectangle of pixels: columns [x_px, x_px + width_px), rows [y_px, y_px + height_px).
struct PixelRect {
  int x_px = 0;
  int y_px = 0;
  int width_px = 0;
  int height_px = 0;
  bool operator==(const PixelRect&) const = default;
};

struct DetectorOptions {
  ThresholdMode threshold_mode = ThresholdMode::kAutomatic;
  // kFixed: a pixel is lit when its value exceeds this, DN (8-bit scale).
  double threshold_dn = 40.0;
  // kAutomatic: threshold = background + max(noise_sigmas * noise,
  // min_contrast_dn). noise_sigmas in standard deviations of the dark noise;
  // min_contrast_dn in DN (8-bit scale), the floor for clean images.
  double noise_sigmas = 6.0;
  double min_contrast_dn = 12.0;
  // The background sample (both modes; the background is what the centroid
  // weights subtract): this many rows spread evenly over the frame, every
  // background_sample_step_px-th pixel of each, sigma-clipped.
  int background_sample_rows = 8;
  int background_sample_step_px = 4;
  // Blob filters: pixels above the threshold (area), and the minor / major
  // axis ratio of the intensity second moments (1 = round). Blobs outside are
  // dropped (counted in DetectionStats).
  double min_area_px = 2.0;
  double max_area_px = 5000.0;
  double min_roundness = 0.5;
  // Unlit pixels this far around a blob's bounding box join its centroid
  // (the blur tail), pixels; 0 = lit pixels only.
  int centroid_margin_px = 2;
  // Split blobs of two touching markers in two. Tried for blobs of
  // roundness below split_max_roundness; split where the intensity profile
  // along the major axis dips, between its two maxima, by at least
  // split_min_dip (fraction of the lower maximum).
  bool split_merged_blobs = false;
  double split_max_roundness = 0.8;
  double split_min_dip = 0.15;
  // Regions of interest: only pixels inside one of them are looked at;
  // empty = the whole frame. Must lie inside the frame.
  std::vector<PixelRect> regions_of_interest;
  // Work bounds (preallocated so Detect never allocates): runs of lit
  // pixels per frame and blobs output per frame. A frame that needs more
  // (flooded with light, threshold far too low) fails with an error.
  int max_runs = 16384;
  int max_blobs = 1024;
};

// Checks every field's range; the message names the field. Regions are
// checked against a frame in MarkerDetector::Create.
Status ValidateDetectorOptions(const DetectorOptions& options);

// What the last Detect call saw: useful for status lines and tests.
struct DetectionStats {
  double background_dn = 0.0;  // estimated background, DN of the frame's format
  double noise_dn = 0.0;       // estimated dark-noise standard deviation, DN of the format
  int threshold_dn = 0;        // lit = value > threshold_dn (format DN)
  int runs = 0;                // runs of lit pixels
  int candidates = 0;          // connected blobs before filtering (after splitting)
  int splits = 0;              // merged blobs split in two
  int rejected_area = 0;
  int rejected_roundness = 0;
};

// Pixels to ignore (static reflections, LEDs, shiny fixtures), one bit each.
// Learned with StaticMaskLearner, or edited by hand; a recording keeps it
// as Serialize()'s byte string.
class StaticMask {
 public:
  StaticMask() = default;  // empty (0x0): masks nothing
  // All pixels clear. Fails on a size that is not positive or above 65536.
  static Result<StaticMask> Create(int width_px, int height_px);

  int width_px() const { return width_px_; }
  int height_px() const { return height_px_; }
  bool empty() const { return width_px_ == 0; }
  bool IsMasked(int x_px, int y_px) const;  // false outside the mask
  void Set(int x_px, int y_px, bool masked = true);  // ignored outside the mask
  std::int64_t masked_count() const;
  bool operator==(const StaticMask&) const = default;

  // Compact, self-checking bytes: magic "MSKv1", width and height, the
  // row-major run lengths of alternately clear and masked pixels as LEB128
  // varints, and an FNV-1a checksum.
  std::string Serialize() const;
  // Fails (naming the problem) on a wrong magic, a bad checksum, runs that do
  // not add up to width x height, or trailing bytes.
  static Result<StaticMask> Deserialize(std::string_view bytes);

 private:
  friend class MarkerDetector;
  int width_px_ = 0;
  int height_px_ = 0;
  int words_per_row_ = 0;
  std::vector<std::uint64_t> bits_;  // row-major, bit i of word j = pixel 64 j + i
};

struct StaticMaskOptions {
  // A pixel lit (above the detector's threshold) in at least this fraction
  // of the learning frames is masked.
  double min_lit_fraction = 0.5;
  // Masked pixels grow by this many pixels in every direction (a square), so
  // the dimmer rim of a reflection and small vibrations stay masked.
  int dilation_px = 2;
};
Status ValidateStaticMaskOptions(const StaticMaskOptions& options);

class MarkerDetector;

// Learns a StaticMask from frames of the empty volume (no markers), using
// the detector options' threshold (regions of interest are not applied).
class StaticMaskLearner {
 public:
  static Result<StaticMaskLearner> Create(const FrameFormat& format,
                                          const DetectorOptions& detector_options,
                                          const StaticMaskOptions& mask_options = {});
  StaticMaskLearner(StaticMaskLearner&&) noexcept;
  StaticMaskLearner& operator=(StaticMaskLearner&&) noexcept;
  ~StaticMaskLearner();

  Status Add(const Frame& frame);
  Status Add(std::span<const std::uint8_t> pixels);
  int frames() const { return frames_; }
  // The mask from the frames so far; fails before the first frame.
  Result<StaticMask> Finish() const;

 private:
  StaticMaskLearner() = default;
  std::unique_ptr<MarkerDetector> detector_;
  StaticMaskOptions mask_options_;
  std::vector<std::uint16_t> lit_counts_;  // per pixel, saturating
  int frames_ = 0;
};

class MarkerDetector {
 public:
  // Fails on an invalid format, invalid options, or a region of interest
  // outside the frame. Allocates every buffer Detect needs.
  static Result<MarkerDetector> Create(const FrameFormat& format,
                                       const DetectorOptions& options = {});
  MarkerDetector(MarkerDetector&&) noexcept = default;
  MarkerDetector& operator=(MarkerDetector&&) noexcept = default;

  const FrameFormat& format() const { return format_; }
  const DetectorOptions& options() const { return options_; }

  // Masked pixels are ignored from now on. The mask must have the frame's
  // size; an empty mask clears it. Not for the real-time path (allocates).
  Status SetStaticMask(const StaticMask& mask);
  const StaticMask& static_mask() const { return mask_; }

  // Replaces `out` with the blobs of the frame, in order of their first
  // pixel (row-major). Fails, naming the camera, when the frame's format is
  // not the detector's or the pixel buffer is too short. `out` keeps its
  // capacity (it is reserved to max_blobs on the first call).
  Status Detect(const Frame& frame, std::vector<Blob>& out);
  // The same for a bare buffer in the detector's format.
  Status Detect(std::span<const std::uint8_t> pixels, std::vector<Blob>& out);

  const DetectionStats& last_stats() const { return stats_; }

 private:
  friend class StaticMaskLearner;
  struct Run {
    std::int32_t x0;     // first pixel
    std::int32_t x1;     // one past the last pixel
    std::int32_t y;
    std::int32_t label;  // union-find label it was given
    std::int32_t next;   // next run of the same blob, -1 at the end
  };
  struct Label {
    std::int32_t parent;
    std::int32_t head;  // first and last run of the blob's list
    std::int32_t tail;
  };
  // Per-row kernel: bit x of bits[] = pixel x above the threshold; returns
  // whether any is.
  using RowScanFn = bool (*)(const std::uint8_t* row, int width_px, int threshold_dn,
                             std::uint64_t* bits);

  MarkerDetector() = default;
  void RebuildIgnoreMap();
  Status CheckPixels(std::span<const std::uint8_t> pixels) const;
  void EstimateBackground(std::span<const std::uint8_t> pixels);
  // Threshold, runs and blobs (runs_, labels_); false if a bound was exceeded.
  bool FindRuns(std::span<const std::uint8_t> pixels);
  std::int32_t FindRoot(std::int32_t label);
  void Union(std::int32_t a, std::int32_t b);
  template <typename Pixel>
  Status MeasureBlobs(std::span<const std::uint8_t> pixels, std::vector<Blob>& out);

  FrameFormat format_;
  DetectorOptions options_;
  StaticMask mask_;
  double gain_ = 1.0;  // format DN per DN at 8-bit scale
  RowScanFn scan_row_ = nullptr;
  DetectionStats stats_;
  // Reused every frame.
  std::vector<std::uint16_t> samples_;
  std::vector<std::uint64_t> row_bits_;
  std::vector<Run> runs_;
  std::vector<Label> labels_;
  std::vector<double> profile_;  // merged-blob splitting
  // Pixels to skip (mask or outside every region), same layout as the mask;
  // empty when nothing is skipped. row_skip_: 0 none, 1 some, 2 the whole row.
  std::vector<std::uint64_t> ignore_bits_;
  std::vector<std::uint8_t> row_skip_;
  int words_per_row_ = 0;
};

}  // namespace mocap::capture
