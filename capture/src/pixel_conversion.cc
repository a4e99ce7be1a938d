#include "mocap/capture/internal/pixel_conversion.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>

namespace mocap::capture {
namespace {

std::size_t Needed(int rows, int stride, int row_bytes) {
  if (rows <= 0) return 0;
  return static_cast<std::size_t>(rows - 1) * static_cast<std::size_t>(stride) +
         static_cast<std::size_t>(row_bytes);
}

template <typename Plane>
Status CheckPlane(const Plane& plane, int bytes_per_pixel, const char* what) {
  if (plane.width_px <= 0 || plane.height_px <= 0) {
    return InvalidArgumentError(std::string(what) + ": size " + std::to_string(plane.width_px) +
                                "x" + std::to_string(plane.height_px) + " not positive");
  }
  const long long row_bytes = static_cast<long long>(plane.width_px) * bytes_per_pixel;
  if (plane.stride_bytes < row_bytes) {
    return InvalidArgumentError(std::string(what) + ": stride " +
                                std::to_string(plane.stride_bytes) + " below row size " +
                                std::to_string(row_bytes));
  }
  const std::size_t needed =
      Needed(plane.height_px, plane.stride_bytes, static_cast<int>(row_bytes));
  if (plane.bytes.size() < needed) {
    return InvalidArgumentError(std::string(what) + ": " + std::to_string(plane.bytes.size()) +
                                " bytes, " + std::to_string(needed) + " needed");
  }
  return Status::Ok();
}

Status CheckSameSize(const ConstPlane& a, const MutablePlane& b) {
  if (a.width_px != b.width_px || a.height_px != b.height_px) {
    return InvalidArgumentError("pixel conversion: source " + std::to_string(a.width_px) + "x" +
                                std::to_string(a.height_px) + " and target " +
                                std::to_string(b.width_px) + "x" + std::to_string(b.height_px) +
                                " differ");
  }
  return Status::Ok();
}

// Mirror about the edge pixel: -1 -> 1, n -> n - 2 (parity kept).
int Mirror(int i, int n) {
  if (i < 0) return -i;
  if (i >= n) return 2 * n - 2 - i;
  return i;
}

}  // namespace

BayerColor BayerColorAt(BayerPattern pattern, int x, int y) {
  // Index into the 2x2 cell: 0 top-left, 1 top-right, 2 bottom-left, 3 bottom-right.
  const int cell = ((y & 1) << 1) | (x & 1);
  static constexpr BayerColor R = BayerColor::kRed, G = BayerColor::kGreen, B = BayerColor::kBlue;
  static constexpr BayerColor kCells[4][4] = {
      {G, R, B, G},  // GRBG
      {R, G, G, B},  // RGGB
      {B, G, G, R},  // BGGR
      {G, B, R, G},  // GBRG
  };
  return kCells[static_cast<int>(pattern)][cell];
}

Status YuyvToGrey(const ConstPlane& yuyv, const MutablePlane& grey) {
  MOCAP_RETURN_IF_ERROR(CheckPlane(yuyv, 2, "YUYV source"));
  MOCAP_RETURN_IF_ERROR(CheckPlane(grey, 1, "grey target"));
  MOCAP_RETURN_IF_ERROR(CheckSameSize(yuyv, grey));
  for (int y = 0; y < grey.height_px; ++y) {
    const std::uint8_t* in = yuyv.bytes.data() + static_cast<std::size_t>(y) * yuyv.stride_bytes;
    std::uint8_t* out = grey.bytes.data() + static_cast<std::size_t>(y) * grey.stride_bytes;
    for (int x = 0; x < grey.width_px; ++x) out[x] = in[2 * x];
  }
  return Status::Ok();
}

Status BayerToGrey(const ConstPlane& bayer, BayerPattern pattern, const MutablePlane& grey,
                   const BayerGains& gains) {
  MOCAP_RETURN_IF_ERROR(CheckPlane(bayer, 1, "Bayer source"));
  MOCAP_RETURN_IF_ERROR(CheckPlane(grey, 1, "grey target"));
  MOCAP_RETURN_IF_ERROR(CheckSameSize(bayer, grey));
  const int w = bayer.width_px, h = bayer.height_px;
  if (w < 2 || h < 2 || w % 2 != 0 || h % 2 != 0) {
    return InvalidArgumentError("Bayer source: size " + std::to_string(w) + "x" +
                                std::to_string(h) + " must be even and at least 2x2");
  }
  for (const double g : {gains.red, gains.green, gains.blue}) {
    if (!(g >= 0.0 && g <= 4.0)) {
      return InvalidArgumentError("Bayer gains must be 0 to 4, got " + std::to_string(g));
    }
  }
  // Gains in 8.8 fixed point per cell position.
  auto q8 = [](double g) { return static_cast<int>(std::lround(g * 256.0)); };
  int cell_gain[4];
  for (int cell = 0; cell < 4; ++cell) {
    switch (BayerColorAt(pattern, cell & 1, cell >> 1)) {
      case BayerColor::kRed:
        cell_gain[cell] = q8(gains.red);
        break;
      case BayerColor::kGreen:
        cell_gain[cell] = q8(gains.green);
        break;
      case BayerColor::kBlue:
        cell_gain[cell] = q8(gains.blue);
        break;
    }
  }
  const bool unity =
      cell_gain[0] == 256 && cell_gain[1] == 256 && cell_gain[2] == 256 && cell_gain[3] == 256;
  static constexpr int kWeight[3] = {1, 2, 1};
  for (int y = 0; y < h; ++y) {
    const std::uint8_t* rows[3];
    int row_parity[3];
    for (int k = 0; k < 3; ++k) {
      const int yy = Mirror(y + k - 1, h);
      rows[k] = bayer.bytes.data() + static_cast<std::size_t>(yy) * bayer.stride_bytes;
      row_parity[k] = yy & 1;
    }
    std::uint8_t* out = grey.bytes.data() + static_cast<std::size_t>(y) * grey.stride_bytes;
    for (int x = 0; x < w; ++x) {
      const int xs[3] = {Mirror(x - 1, w), x, Mirror(x + 1, w)};
      int sum = 0;
      for (int ky = 0; ky < 3; ++ky) {
        for (int kx = 0; kx < 3; ++kx) {
          const int v = rows[ky][xs[kx]];
          const int weight = kWeight[ky] * kWeight[kx];
          sum += unity ? weight * v : weight * v * cell_gain[(row_parity[ky] << 1) | (xs[kx] & 1)];
        }
      }
      const int denom = unity ? 16 : 16 * 256;
      out[x] = static_cast<std::uint8_t>(std::min(255, (sum + denom / 2) / denom));
    }
  }
  return Status::Ok();
}

Status CopyPlane(const ConstPlane& source, const MutablePlane& target, int bytes_per_pixel) {
  if (bytes_per_pixel < 1 || bytes_per_pixel > 2) {
    return InvalidArgumentError("CopyPlane: bytes per pixel must be 1 or 2");
  }
  MOCAP_RETURN_IF_ERROR(CheckPlane(source, bytes_per_pixel, "copy source"));
  MOCAP_RETURN_IF_ERROR(CheckPlane(target, bytes_per_pixel, "copy target"));
  MOCAP_RETURN_IF_ERROR(CheckSameSize(source, target));
  const std::size_t row_bytes = static_cast<std::size_t>(source.width_px) * bytes_per_pixel;
  for (int y = 0; y < source.height_px; ++y) {
    std::memcpy(target.bytes.data() + static_cast<std::size_t>(y) * target.stride_bytes,
                source.bytes.data() + static_cast<std::size_t>(y) * source.stride_bytes, row_bytes);
  }
  return Status::Ok();
}

Status Y16ToGrey(const ConstPlane& source, int shift, const MutablePlane& grey) {
  if (shift < 0 || shift > 8) return InvalidArgumentError("Y16ToGrey: shift must be 0 to 8");
  MOCAP_RETURN_IF_ERROR(CheckPlane(source, 2, "Y16 source"));
  MOCAP_RETURN_IF_ERROR(CheckPlane(grey, 1, "grey target"));
  MOCAP_RETURN_IF_ERROR(CheckSameSize(source, grey));
  for (int y = 0; y < grey.height_px; ++y) {
    const std::uint8_t* in =
        source.bytes.data() + static_cast<std::size_t>(y) * source.stride_bytes;
    std::uint8_t* out = grey.bytes.data() + static_cast<std::size_t>(y) * grey.stride_bytes;
    for (int x = 0; x < grey.width_px; ++x) {
      const unsigned v =
          static_cast<unsigned>(in[2 * x]) | (static_cast<unsigned>(in[2 * x + 1]) << 8);
      out[x] = static_cast<std::uint8_t>(std::min(255u, v >> shift));
    }
  }
  return Status::Ok();
}

}  // namespace mocap::capture
