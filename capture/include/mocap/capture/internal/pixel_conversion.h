// Conversions from what cameras send to the 8-bit grey IR image the marker
// detector works on. Stride-aware, no allocation: the caller owns both
// planes. Each checks sizes and returns InvalidArgument on a mismatch.
#pragma once

#include <cstdint>
#include <span>

#include "mocap/core/status.h"

namespace mocap::capture {

// A plane of pixels: `height_px` rows of `stride_bytes`, the last row may be
// cut to its pixels.
struct ConstPlane {
  std::span<const std::uint8_t> bytes;
  int width_px = 0;
  int height_px = 0;
  int stride_bytes = 0;
};
struct MutablePlane {
  std::span<std::uint8_t> bytes;
  int width_px = 0;
  int height_px = 0;
  int stride_bytes = 0;
};

// YUYV (Y0 U Y1 V per pixel pair) to grey: the luma bytes.
Status YuyvToGrey(const ConstPlane& yuyv, const MutablePlane& grey);

// The colour of the top-left 2x2 cell, read row by row.
enum class BayerPattern { kGrbg, kRggb, kBggr, kGbrg };
enum class BayerColor { kRed, kGreen, kBlue };
BayerColor BayerColorAt(BayerPattern pattern, int x, int y);

// Per-channel gains (0..4) to balance the red, green and blue pixels' unequal
// near-IR response behind an IR-pass filter; 1 leaves them as they are.
struct BayerGains {
  double red = 1.0;
  double green = 1.0;
  double blue = 1.0;
};

// 8-bit Bayer mosaic to grey: a 3x3 binomial filter (1 2 1 / 2 4 2 / 1 2 1,
// sum 16) over the gain-corrected mosaic. At every site of every pattern
// those weights fall on red, green and blue as 1/4, 1/2, 1/4, so the result
// is the luminance (R + 2G + B) / 4 centred on the pixel itself. Averaging
// 2x2 cells instead would shift the image by half a pixel (or halve its
// resolution), a bias in every centroid. Borders mirror about the edge pixel,
// which keeps the colour of each mirrored site. Width and height must be
// even and at least 2. Rounds to nearest, saturates at 255.
Status BayerToGrey(const ConstPlane& bayer, BayerPattern pattern, const MutablePlane& grey,
                   const BayerGains& gains = {});

// Copies rows of `row_bytes` between strides (GREY, Y10, Y16 passthrough).
Status CopyPlane(const ConstPlane& source, const MutablePlane& target, int bytes_per_pixel);

// 16-bit little-endian containers (Y10, Y16) to 8 bits: value >> shift
// (2 for Y10, 8 for Y16), saturating.
Status Y16ToGrey(const ConstPlane& source, int shift, const MutablePlane& grey);

}  // namespace mocap::capture
