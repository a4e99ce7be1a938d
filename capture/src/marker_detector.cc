#include "mocap/capture/marker_detector.h"

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstring>
#include <string>
#include <utility>

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#include <immintrin.h>
#define MOCAP_DETECTOR_X86 1
#else
#define MOCAP_DETECTOR_X86 0
#endif

namespace mocap::capture {
namespace {

// Longest major-axis extent (px) of a blob that splitting looks at; longer
// blobs are not two markers.
constexpr int kMaxProfileBins = 512;
// Smallest blob (lit px) worth trying to split, and the smallest second
// maximum of the profile (fraction of the first) that counts as a marker
// rather than the tail.
constexpr std::int64_t kMinSplitAreaPx = 6;
constexpr double kMinSecondPeak = 0.2;
// Sigma clipping of the background sample.
constexpr int kClipIterations = 3;
constexpr double kClipSigmas = 3.0;

template <typename Pixel>
inline int LoadPixel(const std::uint8_t* row, int x) {
  Pixel value;
  std::memcpy(&value, row + static_cast<std::size_t>(x) * sizeof(Pixel), sizeof(Pixel));
  if constexpr (sizeof(Pixel) == 2 && std::endian::native == std::endian::big) {
    value = static_cast<Pixel>((value >> 8) | (value << 8));  // frames are little endian
  }
  return value;
}

inline int LoadPixel(const std::uint8_t* row, int x, int bytes) {
  return bytes == 1 ? LoadPixel<std::uint8_t>(row, x) : LoadPixel<std::uint16_t>(row, x);
}

// Bits of the last, partial word of a row (or all for a full word).
inline std::uint64_t ValidBits(int width_px, int word) {
  const int left = width_px - 64 * word;
  return left >= 64 ? ~std::uint64_t{0} : (std::uint64_t{1} << left) - 1;
}

// The row kernels: bit x of bits[] = pixel x > threshold; bits past the
// width are 0. Dark stretches cost one test per 64 pixels.
template <typename Pixel>
void ScanTailScalar(const std::uint8_t* row, int x_begin, int width_px, int threshold_dn,
                    std::uint64_t* bits, std::uint64_t& any) {
  for (int w = x_begin / 64; 64 * w < width_px; ++w) {
    std::uint64_t m = 0;
    const int x_end = std::min(width_px, 64 * w + 64);
    for (int x = 64 * w; x < x_end; ++x) {
      m |= std::uint64_t{LoadPixel<Pixel>(row, x) > threshold_dn} << (x - 64 * w);
    }
    bits[w] = m;
    any |= m;
  }
}

template <typename Pixel>
bool ScanRowScalar(const std::uint8_t* row, int width_px, int threshold_dn, std::uint64_t* bits) {
  std::uint64_t any = 0;
  ScanTailScalar<Pixel>(row, 0, width_px, threshold_dn, bits, any);
  return any != 0;
}

#if MOCAP_DETECTOR_X86
// Unsigned saturating subtraction leaves a non-zero lane exactly where the
// pixel exceeds the threshold (SSE2 has no unsigned compare).
inline std::uint64_t NotZero16(__m128i v) {
  return ~static_cast<std::uint64_t>(_mm_movemask_epi8(_mm_cmpeq_epi8(v, _mm_setzero_si128()))) &
         0xffff;
}

bool ScanRow8Sse2(const std::uint8_t* row, int width_px, int threshold_dn, std::uint64_t* bits) {
  const __m128i t = _mm_set1_epi8(static_cast<char>(threshold_dn));
  const int full_words = width_px / 64;
  std::uint64_t any = 0;
  for (int w = 0; w < full_words; ++w) {
    const auto* p = reinterpret_cast<const __m128i*>(row + 64 * w);
    const __m128i s0 = _mm_subs_epu8(_mm_loadu_si128(p), t);
    const __m128i s1 = _mm_subs_epu8(_mm_loadu_si128(p + 1), t);
    const __m128i s2 = _mm_subs_epu8(_mm_loadu_si128(p + 2), t);
    const __m128i s3 = _mm_subs_epu8(_mm_loadu_si128(p + 3), t);
    const __m128i o = _mm_or_si128(_mm_or_si128(s0, s1), _mm_or_si128(s2, s3));
    if (NotZero16(o) == 0) {
      bits[w] = 0;
      continue;
    }
    const std::uint64_t m =
        NotZero16(s0) | NotZero16(s1) << 16 | NotZero16(s2) << 32 | NotZero16(s3) << 48;
    bits[w] = m;
    any |= m;
  }
  ScanTailScalar<std::uint8_t>(row, 64 * full_words, width_px, threshold_dn, bits, any);
  return any != 0;
}

// 16 pixels (two vectors of 8) to 16 bits.
inline std::uint64_t NotZeroPixels16(__m128i a, __m128i b) {
  const __m128i zero = _mm_setzero_si128();
  const __m128i z = _mm_packs_epi16(_mm_cmpeq_epi16(a, zero), _mm_cmpeq_epi16(b, zero));
  return ~static_cast<std::uint64_t>(_mm_movemask_epi8(z)) & 0xffff;
}

bool ScanRow16Sse2(const std::uint8_t* row, int width_px, int threshold_dn, std::uint64_t* bits) {
  const __m128i t = _mm_set1_epi16(static_cast<short>(threshold_dn));
  const int full_words = width_px / 64;
  std::uint64_t any = 0;
  for (int w = 0; w < full_words; ++w) {
    const auto* p = reinterpret_cast<const __m128i*>(row + 128 * w);
    __m128i s[8];
    __m128i o = _mm_setzero_si128();
    for (int i = 0; i < 8; ++i) {
      s[i] = _mm_subs_epu16(_mm_loadu_si128(p + i), t);
      o = _mm_or_si128(o, s[i]);
    }
    if (NotZero16(o) == 0) {
      bits[w] = 0;
      continue;
    }
    const std::uint64_t m = NotZeroPixels16(s[0], s[1]) | NotZeroPixels16(s[2], s[3]) << 16 |
                            NotZeroPixels16(s[4], s[5]) << 32 | NotZeroPixels16(s[6], s[7]) << 48;
    bits[w] = m;
    any |= m;
  }
  ScanTailScalar<std::uint16_t>(row, 64 * full_words, width_px, threshold_dn, bits, any);
  return any != 0;
}

// AVX2 versions, chosen at run time where the CPU has it.
__attribute__((target("avx2"))) inline std::uint64_t NotZero32Avx2(__m256i v) {
  const __m256i z = _mm256_cmpeq_epi8(v, _mm256_setzero_si256());
  return ~static_cast<std::uint64_t>(static_cast<std::uint32_t>(_mm256_movemask_epi8(z))) &
         0xffffffffULL;
}

__attribute__((target("avx2"))) bool ScanRow8Avx2(const std::uint8_t* row, int width_px,
                                                  int threshold_dn, std::uint64_t* bits) {
  const __m256i t = _mm256_set1_epi8(static_cast<char>(threshold_dn));
  const int full_words = width_px / 64;
  std::uint64_t any = 0;
  for (int w = 0; w < full_words; ++w) {
    const auto* p = reinterpret_cast<const __m256i*>(row + 64 * w);
    const __m256i s0 = _mm256_subs_epu8(_mm256_loadu_si256(p), t);
    const __m256i s1 = _mm256_subs_epu8(_mm256_loadu_si256(p + 1), t);
    const __m256i o = _mm256_or_si256(s0, s1);
    if (_mm256_testz_si256(o, o)) {
      bits[w] = 0;
      continue;
    }
    const std::uint64_t m = NotZero32Avx2(s0) | NotZero32Avx2(s1) << 32;
    bits[w] = m;
    any |= m;
  }
  ScanTailScalar<std::uint8_t>(row, 64 * full_words, width_px, threshold_dn, bits, any);
  return any != 0;
}

// 32 pixels (two vectors of 16) to 32 bits; packs works per 128-bit lane,
// the permute restores pixel order.
__attribute__((target("avx2"))) inline std::uint64_t NotZeroPixels32Avx2(__m256i a, __m256i b) {
  const __m256i zero = _mm256_setzero_si256();
  const __m256i z = _mm256_permute4x64_epi64(
      _mm256_packs_epi16(_mm256_cmpeq_epi16(a, zero), _mm256_cmpeq_epi16(b, zero)), 0xd8);
  return ~static_cast<std::uint64_t>(static_cast<std::uint32_t>(_mm256_movemask_epi8(z))) &
         0xffffffffULL;
}

__attribute__((target("avx2"))) bool ScanRow16Avx2(const std::uint8_t* row, int width_px,
                                                   int threshold_dn, std::uint64_t* bits) {
  const __m256i t = _mm256_set1_epi16(static_cast<short>(threshold_dn));
  const int full_words = width_px / 64;
  std::uint64_t any = 0;
  for (int w = 0; w < full_words; ++w) {
    const auto* p = reinterpret_cast<const __m256i*>(row + 128 * w);
    const __m256i s0 = _mm256_subs_epu16(_mm256_loadu_si256(p), t);
    const __m256i s1 = _mm256_subs_epu16(_mm256_loadu_si256(p + 1), t);
    const __m256i s2 = _mm256_subs_epu16(_mm256_loadu_si256(p + 2), t);
    const __m256i s3 = _mm256_subs_epu16(_mm256_loadu_si256(p + 3), t);
    const __m256i o = _mm256_or_si256(_mm256_or_si256(s0, s1), _mm256_or_si256(s2, s3));
    if (_mm256_testz_si256(o, o)) {
      bits[w] = 0;
      continue;
    }
    const std::uint64_t m = NotZeroPixels32Avx2(s0, s1) | NotZeroPixels32Avx2(s2, s3) << 32;
    bits[w] = m;
    any |= m;
  }
  ScanTailScalar<std::uint16_t>(row, 64 * full_words, width_px, threshold_dn, bits, any);
  return any != 0;
}
#endif  // MOCAP_DETECTOR_X86

using RowScan = bool (*)(const std::uint8_t*, int, int, std::uint64_t*);

RowScan ChooseRowScan(int bytes_per_pixel) {
#if MOCAP_DETECTOR_X86
  if (__builtin_cpu_supports("avx2")) return bytes_per_pixel == 1 ? ScanRow8Avx2 : ScanRow16Avx2;
  return bytes_per_pixel == 1 ? ScanRow8Sse2 : ScanRow16Sse2;
#else
  return bytes_per_pixel == 1 ? ScanRowScalar<std::uint8_t> : ScanRowScalar<std::uint16_t>;
#endif
}

// Which pixels of a blob a measurement takes: all, or one side of the line
// x ux + y uy = t0 (sign +1: t >= t0, -1: t < t0) when a blob is split.
struct Side {
  double ux = 0.0;
  double uy = 0.0;
  double t0 = 0.0;
  int sign = 0;
  bool Contains(int x, int y) const {
    if (sign == 0) return true;
    const double t = x * ux + y * uy - t0;
    return sign > 0 ? t >= 0.0 : t < 0.0;
  }
};

// Weighted moments about an origin (ox, oy), so sums stay small.
struct Moments {
  double s = 0.0, sx = 0.0, sy = 0.0, sxx = 0.0, syy = 0.0, sxy = 0.0;
  std::int64_t n = 0;
  int peak = 0;
  int x0 = 0, y0 = 0, x1 = -1, y1 = -1;  // bounding box, inclusive
  void Add(int x, int y, int ox, int oy, double w) {
    const double dx = x - ox;
    const double dy = y - oy;
    s += w;
    sx += w * dx;
    sy += w * dy;
    sxx += w * dx * dx;
    syy += w * dy * dy;
    sxy += w * dx * dy;
    if (n == 0) {
      x0 = x1 = x;
      y0 = y1 = y;
    } else {
      x0 = std::min(x0, x);
      x1 = std::max(x1, x);
      y0 = std::min(y0, y);
      y1 = std::max(y1, y);
    }
    ++n;
  }
};

// Second-moment shape: covariance (plus the pixel's own 1/12 px^2, so
// one- and two-pixel blobs have a sensible shape), its eigenvalues and the
// major axis.
struct Shape {
  double mean_x = 0.0, mean_y = 0.0;  // relative to the origin
  double major = 0.0, minor = 0.0;    // eigenvalues, px^2
  double ux = 1.0, uy = 0.0;          // unit major axis
  double roundness() const { return major > 0.0 ? std::sqrt(std::max(0.0, minor) / major) : 1.0; }
};

Shape ShapeOf(const Moments& m) {
  Shape shape;
  shape.mean_x = m.sx / m.s;
  shape.mean_y = m.sy / m.s;
  const double a = m.sxx / m.s - shape.mean_x * shape.mean_x + 1.0 / 12.0;
  const double c = m.syy / m.s - shape.mean_y * shape.mean_y + 1.0 / 12.0;
  const double b = m.sxy / m.s - shape.mean_x * shape.mean_y;
  const double half_diff = 0.5 * (a - c);
  const double root = std::sqrt(half_diff * half_diff + b * b);
  shape.major = 0.5 * (a + c) + root;
  shape.minor = 0.5 * (a + c) - root;
  // Eigenvector of `major`: the better conditioned of the two forms.
  double vx = b;
  double vy = shape.major - a;
  if (std::abs(shape.major - c) > std::abs(vy)) {
    vx = shape.major - c;
    vy = b;
  }
  const double norm = std::hypot(vx, vy);
  if (norm > 0.0) {
    shape.ux = vx / norm;
    shape.uy = vy / norm;
  }
  return shape;
}

std::string FormatName(const FrameFormat& format) {
  return std::to_string(format.width_px) + "x" + std::to_string(format.height_px) + " " +
         std::string(PixelFormatName(format.pixel_format)) + " (stride " +
         std::to_string(format.stride_bytes) + " B)";
}

bool InRange(double value, double lo, double hi) { return value >= lo && value <= hi; }

Status FieldError(const std::string& field, const std::string& what, double value) {
  std::string number = std::to_string(value);
  return InvalidArgumentError("DetectorOptions." + field + " " + what + " (got " + number + ")");
}

// LEB128 varints and FNV-1a for the mask's byte string.
void PutVarint(std::string& out, std::uint64_t value) {
  while (value >= 0x80) {
    out.push_back(static_cast<char>((value & 0x7f) | 0x80));
    value >>= 7;
  }
  out.push_back(static_cast<char>(value));
}

void PutU32(std::string& out, std::uint32_t value) {
  for (int i = 0; i < 4; ++i) out.push_back(static_cast<char>((value >> (8 * i)) & 0xff));
}

std::uint32_t GetU32(std::string_view bytes, std::size_t at) {
  std::uint32_t value = 0;
  for (int i = 0; i < 4; ++i) {
    value |= static_cast<std::uint32_t>(static_cast<unsigned char>(bytes[at + i])) << (8 * i);
  }
  return value;
}

std::uint32_t Fnv1a(std::string_view bytes) {
  std::uint32_t hash = 2166136261u;
  for (char c : bytes) {
    hash ^= static_cast<unsigned char>(c);
    hash *= 16777619u;
  }
  return hash;
}

constexpr std::string_view kMaskMagic = "MSKv1";

// The lit threshold: fixed, or above the estimated background by the larger
// of the noise margin and the minimum contrast; within [0, max_dn].
int ThresholdDn(const DetectorOptions& options, const DetectionStats& stats, double gain,
                int max_dn) {
  const double threshold =
      options.threshold_mode == ThresholdMode::kFixed
          ? options.threshold_dn * gain
          : stats.background_dn +
                std::max(options.noise_sigmas * stats.noise_dn, options.min_contrast_dn * gain);
  return static_cast<int>(std::clamp(std::floor(threshold), 0.0, double(max_dn)));
}

}  // namespace

std::string_view ThresholdModeName(ThresholdMode mode) {
  return mode == ThresholdMode::kFixed ? "fixed" : "automatic";
}

Status ValidateDetectorOptions(const DetectorOptions& o) {
  if (o.threshold_mode != ThresholdMode::kFixed && o.threshold_mode != ThresholdMode::kAutomatic) {
    return InvalidArgumentError("DetectorOptions.threshold_mode is not a ThresholdMode");
  }
  if (!InRange(o.threshold_dn, 0.0, 255.0)) {
    return FieldError("threshold_dn", "must be in [0, 255] DN at 8-bit scale", o.threshold_dn);
  }
  if (!InRange(o.noise_sigmas, 0.0, 100.0)) {
    return FieldError("noise_sigmas", "must be in [0, 100]", o.noise_sigmas);
  }
  if (!InRange(o.min_contrast_dn, 0.0, 255.0)) {
    return FieldError("min_contrast_dn", "must be in [0, 255] DN at 8-bit scale",
                      o.min_contrast_dn);
  }
  if (o.background_sample_rows < 1 || o.background_sample_rows > 4096) {
    return FieldError("background_sample_rows", "must be in [1, 4096]", o.background_sample_rows);
  }
  if (o.background_sample_step_px < 1 || o.background_sample_step_px > 1024) {
    return FieldError("background_sample_step_px", "must be in [1, 1024]",
                      o.background_sample_step_px);
  }
  if (!InRange(o.min_area_px, 0.0, 1e9)) {
    return FieldError("min_area_px", "must be in [0, 1e9]", o.min_area_px);
  }
  if (!InRange(o.max_area_px, std::max(1.0, o.min_area_px), 1e9)) {
    return FieldError("max_area_px", "must be at least 1 and min_area_px, at most 1e9",
                      o.max_area_px);
  }
  if (!InRange(o.min_roundness, 0.0, 1.0)) {
    return FieldError("min_roundness", "must be in [0, 1]", o.min_roundness);
  }
  if (o.centroid_margin_px < 0 || o.centroid_margin_px > 16) {
    return FieldError("centroid_margin_px", "must be in [0, 16]", o.centroid_margin_px);
  }
  if (!(o.split_max_roundness > 0.0 && o.split_max_roundness <= 1.0)) {
    return FieldError("split_max_roundness", "must be in (0, 1]", o.split_max_roundness);
  }
  if (!(o.split_min_dip > 0.0 && o.split_min_dip < 1.0)) {
    return FieldError("split_min_dip", "must be in (0, 1)", o.split_min_dip);
  }
  for (std::size_t i = 0; i < o.regions_of_interest.size(); ++i) {
    const PixelRect& r = o.regions_of_interest[i];
    if (r.x_px < 0 || r.y_px < 0 || r.width_px <= 0 || r.height_px <= 0) {
      return InvalidArgumentError("DetectorOptions.regions_of_interest[" + std::to_string(i) +
                                  "] needs x_px, y_px >= 0 and a positive size (got " +
                                  std::to_string(r.x_px) + "," + std::to_string(r.y_px) + " " +
                                  std::to_string(r.width_px) + "x" + std::to_string(r.height_px) +
                                  ")");
    }
  }
  if (o.max_runs < 1 || o.max_runs > (1 << 24)) {
    return FieldError("max_runs", "must be in [1, 2^24]", o.max_runs);
  }
  if (o.max_blobs < 1 || o.max_blobs > (1 << 20)) {
    return FieldError("max_blobs", "must be in [1, 2^20]", o.max_blobs);
  }
  return Status::Ok();
}

Status ValidateStaticMaskOptions(const StaticMaskOptions& options) {
  if (!(options.min_lit_fraction > 0.0 && options.min_lit_fraction <= 1.0)) {
    return InvalidArgumentError("StaticMaskOptions.min_lit_fraction must be in (0, 1] (got " +
                                std::to_string(options.min_lit_fraction) + ")");
  }
  if (options.dilation_px < 0 || options.dilation_px > 64) {
    return InvalidArgumentError("StaticMaskOptions.dilation_px must be in [0, 64] (got " +
                                std::to_string(options.dilation_px) + ")");
  }
  return Status::Ok();
}

// ---------------------------------------------------------------- StaticMask

Result<StaticMask> StaticMask::Create(int width_px, int height_px) {
  if (width_px <= 0 || height_px <= 0 || width_px > 65536 || height_px > 65536) {
    return InvalidArgumentError("static mask size " + std::to_string(width_px) + "x" +
                                std::to_string(height_px) + " is not in [1, 65536]");
  }
  StaticMask mask;
  mask.width_px_ = width_px;
  mask.height_px_ = height_px;
  mask.words_per_row_ = (width_px + 63) / 64;
  mask.bits_.assign(static_cast<std::size_t>(mask.words_per_row_) * height_px, 0);
  return mask;
}

bool StaticMask::IsMasked(int x_px, int y_px) const {
  if (x_px < 0 || y_px < 0 || x_px >= width_px_ || y_px >= height_px_) return false;
  const std::uint64_t word =
      bits_[static_cast<std::size_t>(y_px) * words_per_row_ + static_cast<std::size_t>(x_px / 64)];
  return (word >> (x_px % 64)) & 1;
}

void StaticMask::Set(int x_px, int y_px, bool masked) {
  if (x_px < 0 || y_px < 0 || x_px >= width_px_ || y_px >= height_px_) return;
  std::uint64_t& word =
      bits_[static_cast<std::size_t>(y_px) * words_per_row_ + static_cast<std::size_t>(x_px / 64)];
  const std::uint64_t bit = std::uint64_t{1} << (x_px % 64);
  word = masked ? (word | bit) : (word & ~bit);
}

std::int64_t StaticMask::masked_count() const {
  std::int64_t count = 0;
  for (std::uint64_t word : bits_) count += std::popcount(word);
  return count;
}

std::string StaticMask::Serialize() const {
  std::string out(kMaskMagic);
  PutU32(out, static_cast<std::uint32_t>(width_px_));
  PutU32(out, static_cast<std::uint32_t>(height_px_));
  bool current = false;  // runs alternate, starting with clear pixels
  std::uint64_t run = 0;
  for (int y = 0; y < height_px_; ++y) {
    for (int x = 0; x < width_px_; ++x) {
      if (IsMasked(x, y) != current) {
        PutVarint(out, run);
        current = !current;
        run = 0;
      }
      ++run;
    }
  }
  if (run > 0) PutVarint(out, run);
  PutU32(out, Fnv1a(out));
  return out;
}

Result<StaticMask> StaticMask::Deserialize(std::string_view bytes) {
  const auto error = [](const std::string& what) {
    return InvalidArgumentError("static mask bytes: " + what);
  };
  const std::size_t header = kMaskMagic.size() + 8;
  if (bytes.size() < header + 4 || bytes.substr(0, kMaskMagic.size()) != kMaskMagic) {
    return error("not a static mask (no \"MSKv1\" header)");
  }
  const std::size_t body_end = bytes.size() - 4;
  if (Fnv1a(bytes.substr(0, body_end)) != GetU32(bytes, body_end)) {
    return error("checksum mismatch (corrupt or truncated)");
  }
  const std::uint32_t width = GetU32(bytes, kMaskMagic.size());
  const std::uint32_t height = GetU32(bytes, kMaskMagic.size() + 4);
  if (width == 0 && height == 0) {
    if (body_end != header) return error("trailing bytes after an empty mask");
    return StaticMask();
  }
  auto created = Create(static_cast<int>(std::min<std::uint32_t>(width, 1u << 20)),
                        static_cast<int>(std::min<std::uint32_t>(height, 1u << 20)));
  if (!created.ok()) return error(created.status().message());
  StaticMask mask = std::move(created).value();
  const std::uint64_t total = std::uint64_t{width} * height;
  std::uint64_t position = 0;
  bool masked = false;
  std::size_t at = header;
  while (at < body_end) {
    std::uint64_t run = 0;
    int shift = 0;
    while (true) {
      if (at >= body_end || shift > 56)
        return error("bad run length at byte " + std::to_string(at));
      const auto byte = static_cast<unsigned char>(bytes[at++]);
      run |= static_cast<std::uint64_t>(byte & 0x7f) << shift;
      shift += 7;
      if (!(byte & 0x80)) break;
    }
    if (run > total - position) return error("runs cover more than width x height");
    if (masked) {
      for (std::uint64_t p = position; p < position + run; ++p) {
        mask.Set(static_cast<int>(p % width), static_cast<int>(p / width));
      }
    }
    position += run;
    masked = !masked;
  }
  if (position != total) {
    return error("runs cover " + std::to_string(position) + " of " + std::to_string(total) +
                 " pixels");
  }
  return mask;
}

// ------------------------------------------------------------ MarkerDetector

Result<MarkerDetector> MarkerDetector::Create(const FrameFormat& format,
                                              const DetectorOptions& options) {
  MOCAP_RETURN_IF_ERROR(ValidateFrameFormat(format).WithContext("MarkerDetector"));
  MOCAP_RETURN_IF_ERROR(ValidateDetectorOptions(options));
  for (std::size_t i = 0; i < options.regions_of_interest.size(); ++i) {
    const PixelRect& r = options.regions_of_interest[i];
    if (r.x_px + r.width_px > format.width_px || r.y_px + r.height_px > format.height_px) {
      return InvalidArgumentError("DetectorOptions.regions_of_interest[" + std::to_string(i) +
                                  "] reaches outside the " + FormatName(format) + " frame");
    }
  }
  MarkerDetector d;
  d.format_ = format;
  d.options_ = options;
  d.gain_ = std::ldexp(1.0, BitsPerPixel(format.pixel_format) - 8);
  d.scan_row_ = ChooseRowScan(BytesPerPixel(format.pixel_format));
  d.words_per_row_ = (format.width_px + 63) / 64;
  const int sample_rows = std::min(options.background_sample_rows, format.height_px);
  const int per_row =
      (format.width_px + options.background_sample_step_px - 1) / options.background_sample_step_px;
  d.samples_.reserve(static_cast<std::size_t>(sample_rows) * per_row);
  d.row_bits_.assign(static_cast<std::size_t>(d.words_per_row_), 0);
  d.runs_.reserve(static_cast<std::size_t>(options.max_runs));
  d.labels_.reserve(static_cast<std::size_t>(options.max_runs));
  d.profile_.assign(kMaxProfileBins + 2, 0.0);
  d.RebuildIgnoreMap();
  return d;
}

Status MarkerDetector::SetStaticMask(const StaticMask& mask) {
  if (!mask.empty() &&
      (mask.width_px() != format_.width_px || mask.height_px() != format_.height_px)) {
    return InvalidArgumentError("static mask of " + std::to_string(mask.width_px()) + "x" +
                                std::to_string(mask.height_px()) + " does not fit the " +
                                FormatName(format_) + " frame");
  }
  mask_ = mask;
  RebuildIgnoreMap();
  return Status::Ok();
}

void MarkerDetector::RebuildIgnoreMap() {
  const auto& regions = options_.regions_of_interest;
  if (mask_.empty() && regions.empty()) {
    ignore_bits_.clear();
    row_skip_.clear();
    return;
  }
  const auto words = static_cast<std::size_t>(words_per_row_);
  ignore_bits_.assign(words * format_.height_px, regions.empty() ? 0 : ~std::uint64_t{0});
  for (const PixelRect& r : regions) {
    for (int y = r.y_px; y < r.y_px + r.height_px; ++y) {
      for (int x = r.x_px; x < r.x_px + r.width_px; ++x) {
        ignore_bits_[y * words + x / 64] &= ~(std::uint64_t{1} << (x % 64));
      }
    }
  }
  if (!mask_.empty()) {
    for (std::size_t i = 0; i < ignore_bits_.size(); ++i) ignore_bits_[i] |= mask_.bits_[i];
  }
  row_skip_.assign(static_cast<std::size_t>(format_.height_px), 0);
  for (int y = 0; y < format_.height_px; ++y) {
    bool some = false;
    bool all = true;
    for (int w = 0; w < words_per_row_; ++w) {
      const std::uint64_t valid = ValidBits(format_.width_px, w);
      const std::uint64_t bits = ignore_bits_[y * words + w] & valid;
      some |= bits != 0;
      all &= bits == valid;
    }
    row_skip_[static_cast<std::size_t>(y)] = all ? 2 : (some ? 1 : 0);
  }
}

void MarkerDetector::EstimateBackground(std::span<const std::uint8_t> pixels) {
  const int bytes = BytesPerPixel(format_.pixel_format);
  const int rows = std::min(options_.background_sample_rows, format_.height_px);
  const int step = options_.background_sample_step_px;
  samples_.clear();
  for (int i = 0; i < rows; ++i) {
    const int y =
        static_cast<int>((2 * static_cast<std::int64_t>(i) + 1) * format_.height_px / (2 * rows));
    const std::uint8_t* row = pixels.data() + static_cast<std::size_t>(y) * format_.stride_bytes;
    for (int x = step / 2; x < format_.width_px; x += step) {
      samples_.push_back(static_cast<std::uint16_t>(LoadPixel(row, x, bytes)));
    }
  }
  // A robust start (median and the half-width holding 68% of the sample,
  // from a 256-bin histogram at 8-bit resolution), then sigma clipping at
  // full resolution: a blob or a bright area crossing the sampled rows (up
  // to about half the sample) does not move the estimate.
  const int shift = BitsPerPixel(format_.pixel_format) - 8;
  std::array<int, 256> histogram{};
  for (std::uint16_t v : samples_) ++histogram[std::min(255, v >> shift)];
  const auto n_samples = static_cast<int>(samples_.size());
  int median_bin = 0;
  for (int cumulative = 0; median_bin < 255; ++median_bin) {
    cumulative += histogram[median_bin];
    if (2 * cumulative >= n_samples) break;
  }
  int half_width = 0;
  for (int inside = histogram[median_bin]; 100 * inside < 68 * n_samples && half_width < 255;) {
    ++half_width;
    if (median_bin - half_width >= 0) inside += histogram[median_bin - half_width];
    if (median_bin + half_width <= 255) inside += histogram[median_bin + half_width];
  }
  const double bin_dn = std::ldexp(1.0, shift);
  double mean = (median_bin + (shift > 0 ? 0.5 : 0.0)) * bin_dn;
  double sd = (half_width + 0.5) * bin_dn;
  double limit = kClipSigmas * sd + 0.5;
  // At 8 bits the histogram holds the sample exactly: clip on its 256 bins.
  const auto clip_pass = [&](const auto& for_each_value) {
    std::int64_t n = 0;
    std::int64_t sum = 0;
    std::int64_t sum2 = 0;
    for_each_value([&](std::int64_t v, std::int64_t count) {
      if (std::abs(static_cast<double>(v) - mean) > limit) return;
      n += count;
      sum += v * count;
      sum2 += v * v * count;
    });
    if (n == 0) return false;
    mean = static_cast<double>(sum) / static_cast<double>(n);
    sd = std::sqrt(std::max(0.0, static_cast<double>(sum2) / static_cast<double>(n) - mean * mean));
    limit = kClipSigmas * sd + 0.5;
    return true;
  };
  for (int iteration = 0; iteration < kClipIterations; ++iteration) {
    const bool ok = shift == 0 ? clip_pass([&](const auto& add) {
      for (int v = 0; v < 256; ++v) {
        if (histogram[v] > 0) add(v, histogram[v]);
      }
    })
                               : clip_pass([&](const auto& add) {
                                   for (std::uint16_t v : samples_) add(v, 1);
                                 });
    if (!ok) break;
  }
  stats_.background_dn = mean;
  stats_.noise_dn = sd;
}

std::int32_t MarkerDetector::FindRoot(std::int32_t label) {
  while (labels_[label].parent != label) {
    labels_[label].parent = labels_[labels_[label].parent].parent;  // path halving
    label = labels_[label].parent;
  }
  return label;
}

void MarkerDetector::Union(std::int32_t a, std::int32_t b) {
  a = FindRoot(a);
  b = FindRoot(b);
  if (a == b) return;
  if (b < a) std::swap(a, b);  // the older label stays the root: blobs keep row-major order
  labels_[b].parent = a;
  runs_[labels_[a].tail].next = labels_[b].head;
  labels_[a].tail = labels_[b].tail;
}

bool MarkerDetector::FindRuns(std::span<const std::uint8_t> pixels) {
  // long-function: the per-row bit scan and run labelling are one hot loop,
  // add_run a lambda so it inlines there (benchmarks/marker_detection_benchmark).
  runs_.clear();
  labels_.clear();
  EstimateBackground(pixels);
  const int max_dn = MaxPixelValue(format_.pixel_format);
  stats_.threshold_dn = ThresholdDn(options_, stats_, gain_, max_dn);
  if (stats_.threshold_dn >= max_dn) return true;  // nothing can be lit

  const auto max_runs = static_cast<std::size_t>(options_.max_runs);
  const int width = format_.width_px;
  const auto words = static_cast<std::size_t>(words_per_row_);
  std::uint64_t* bits = row_bits_.data();
  std::int32_t prev_begin = 0;
  std::int32_t prev_end = 0;
  for (int y = 0; y < format_.height_px; ++y) {
    const std::uint8_t skip = row_skip_.empty() ? 0 : row_skip_[static_cast<std::size_t>(y)];
    const std::uint8_t* row = pixels.data() + static_cast<std::size_t>(y) * format_.stride_bytes;
    if (skip == 2 || !scan_row_(row, width, stats_.threshold_dn, bits)) {
      prev_begin = prev_end = static_cast<std::int32_t>(runs_.size());
      continue;
    }
    if (skip == 1) {
      const std::uint64_t* ignore = ignore_bits_.data() + y * words;
      for (std::size_t w = 0; w < words; ++w) bits[w] &= ~ignore[w];
    }
    const auto cur_begin = static_cast<std::int32_t>(runs_.size());
    std::int32_t p = prev_begin;  // first previous-row run that may touch the next run
    const auto add_run = [&](int x0, int x1) {
      if (runs_.size() == max_runs) return false;
      const auto r = static_cast<std::int32_t>(runs_.size());
      runs_.push_back({x0, x1, y, -1, -1});
      // 8-connected: the previous row's run [a0, a1) touches [x0, x1) when
      // a1 >= x0 and a0 <= x1.
      while (p < prev_end && runs_[p].x1 < x0) ++p;
      std::int32_t label = -1;
      for (std::int32_t q = p; q < prev_end && runs_[q].x0 <= x1; ++q) {
        if (label < 0) {
          label = runs_[q].label;
        } else {
          Union(label, runs_[q].label);
        }
      }
      if (label < 0) {
        label = static_cast<std::int32_t>(labels_.size());
        labels_.push_back({label, r, r});
      } else {
        label = FindRoot(label);
        runs_[labels_[label].tail].next = r;
        labels_[label].tail = r;
      }
      runs_[r].label = label;
      return true;
    };
    int open = -1;  // start of a run that reaches the end of the previous word
    for (std::size_t w = 0; w < words; ++w) {
      std::uint64_t m = bits[w];
      const int base = static_cast<int>(64 * w);
      if (open >= 0) {
        if (m & 1) {
          const std::uint64_t unlit = ~m;
          if (unlit == 0) continue;  // the whole word is lit: still open
          const int end = std::countr_zero(unlit);
          if (!add_run(open, base + end)) return false;
          m &= ~std::uint64_t{0} << end;
        } else {
          if (!add_run(open, base)) return false;
        }
        open = -1;
      }
      while (m != 0) {
        const int start = std::countr_zero(m);
        const std::uint64_t unlit = ~m & (~std::uint64_t{0} << start);
        if (unlit == 0) {
          open = base + start;
          break;
        }
        const int end = std::countr_zero(unlit);
        if (!add_run(base + start, base + end)) return false;
        m &= ~std::uint64_t{0} << end;
      }
    }
    if (open >= 0 && !add_run(open, width)) return false;
    prev_begin = cur_begin;
    prev_end = static_cast<std::int32_t>(runs_.size());
  }
  return true;
}

Status MarkerDetector::CheckPixels(std::span<const std::uint8_t> pixels) const {
  const std::size_t needed =
      static_cast<std::size_t>(format_.height_px - 1) * format_.stride_bytes +
      static_cast<std::size_t>(format_.width_px) * BytesPerPixel(format_.pixel_format);
  if (pixels.size() < needed) {
    return InvalidArgumentError("pixel buffer of " + std::to_string(pixels.size()) +
                                " bytes is shorter than the " + std::to_string(needed) +
                                " bytes of a " + FormatName(format_) + " frame");
  }
  return Status::Ok();
}

Status MarkerDetector::Detect(const Frame& frame, std::vector<Blob>& out) {
  if (!(frame.format == format_)) {
    out.clear();
    return InvalidArgumentError("camera " + std::to_string(frame.camera) + ": frame format " +
                                FormatName(frame.format) + " is not the detector's " +
                                FormatName(format_));
  }
  const Status status = Detect(frame.pixels, out);
  if (!status.ok()) return status.WithContext("camera " + std::to_string(frame.camera));
  return status;
}

Status MarkerDetector::Detect(std::span<const std::uint8_t> pixels, std::vector<Blob>& out) {
  out.clear();
  out.reserve(static_cast<std::size_t>(options_.max_blobs));  // a no-op after the first call
  stats_ = {};
  MOCAP_RETURN_IF_ERROR(CheckPixels(pixels));
  if (!FindRuns(pixels)) {
    return InvalidArgumentError("more than " + std::to_string(options_.max_runs) +
                                " runs of lit pixels (frame flooded with light, or threshold " +
                                std::to_string(stats_.threshold_dn) + " DN too low)");
  }
  stats_.runs = static_cast<int>(runs_.size());
  return BytesPerPixel(format_.pixel_format) == 1 ? MeasureBlobs<std::uint8_t>(pixels, out)
                                                  : MeasureBlobs<std::uint16_t>(pixels, out);
}

template <typename Pixel>
Status MarkerDetector::MeasureBlobs(std::span<const std::uint8_t> pixels, std::vector<Blob>& out) {
  // long-function: the per-pixel moment loops stay lambdas of one body so that
  // they inline into the blob loop (benchmarks/marker_detection_benchmark).
  const int width = format_.width_px;
  const int height = format_.height_px;
  const std::size_t stride = static_cast<std::size_t>(format_.stride_bytes);
  const double background = stats_.background_dn;
  const int threshold = stats_.threshold_dn;
  const int margin = options_.centroid_margin_px;
  const auto words = static_cast<std::size_t>(words_per_row_);
  const auto row_of = [&](int y) { return pixels.data() + static_cast<std::size_t>(y) * stride; };
  const auto ignored = [&](int x, int y) {
    return !ignore_bits_.empty() &&
           ((ignore_bits_[static_cast<std::size_t>(y) * words + static_cast<std::size_t>(x / 64)] >>
             (x % 64)) &
            1);
  };

  // Lit pixels of one blob (one side of it when split), weights value - background.
  const auto accumulate_lit = [&](std::int32_t head, int ox, int oy, const Side& side) {
    Moments m;
    for (std::int32_t r = head; r >= 0; r = runs_[r].next) {
      const Run& run = runs_[r];
      const std::uint8_t* row = row_of(run.y);
      for (int x = run.x0; x < run.x1; ++x) {
        if (!side.Contains(x, run.y)) continue;
        const int v = LoadPixel<Pixel>(row, x);
        m.peak = std::max(m.peak, v);
        m.Add(x, run.y, ox, oy, std::max(0.0, v - background));
      }
    }
    return m;
  };

  // Centroid over the lit pixels plus the unlit ones of the grown bounding
  // box (the blur tail); lit pixels there belong to this blob (already
  // counted) or to another one (not ours), so they are skipped.
  const auto finish = [&](const Moments& lit, int ox, int oy, const Side& side) -> Status {
    const Shape shape = ShapeOf(lit);
    const double roundness = shape.roundness();
    const auto area = static_cast<double>(lit.n);
    if (area < options_.min_area_px || area > options_.max_area_px) {
      ++stats_.rejected_area;
      return Status::Ok();
    }
    if (roundness < options_.min_roundness) {
      ++stats_.rejected_roundness;
      return Status::Ok();
    }
    double s = lit.s;
    double sx = lit.sx;
    double sy = lit.sy;
    const int bx0 = std::max(0, lit.x0 - margin);
    const int bx1 = std::min(width - 1, lit.x1 + margin);
    const int by0 = std::max(0, lit.y0 - margin);
    const int by1 = std::min(height - 1, lit.y1 + margin);
    for (int y = by0; y <= by1 && margin > 0; ++y) {
      const std::uint8_t* row = row_of(y);
      for (int x = bx0; x <= bx1; ++x) {
        const int v = LoadPixel<Pixel>(row, x);
        if (v > threshold || v <= background || ignored(x, y) || !side.Contains(x, y)) continue;
        const double w = v - background;
        s += w;
        sx += w * (x - ox);
        sy += w * (y - oy);
      }
    }
    if (!(s > 0.0)) return Status::Ok();
    if (out.size() == static_cast<std::size_t>(options_.max_blobs)) {
      return InvalidArgumentError("more than " + std::to_string(options_.max_blobs) +
                                  " blobs in the frame (DetectorOptions.max_blobs)");
    }
    Blob& blob = out.emplace_back();
    blob.centroid_px = Eigen::Vector2d(ox + sx / s, oy + sy / s);
    blob.area_px = static_cast<float>(area);
    blob.roundness = static_cast<float>(roundness);
    blob.peak = static_cast<float>(lit.peak);
    blob.sum = static_cast<float>(s);
    return Status::Ok();
  };

  const double max_area = options_.max_area_px * (options_.split_merged_blobs ? 2.0 : 1.0);
  for (std::int32_t label = 0; label < static_cast<std::int32_t>(labels_.size()); ++label) {
    const Label& blob_label = labels_[label];
    if (blob_label.parent != label) continue;
    ++stats_.candidates;
    std::int64_t area = 0;
    for (std::int32_t r = blob_label.head; r >= 0; r = runs_[r].next) {
      area += runs_[r].x1 - runs_[r].x0;
    }
    if (static_cast<double>(area) < options_.min_area_px || static_cast<double>(area) > max_area) {
      ++stats_.rejected_area;
      continue;
    }
    const int ox = runs_[blob_label.head].x0;
    const int oy = runs_[blob_label.head].y;
    const Moments whole = accumulate_lit(blob_label.head, ox, oy, Side{});
    if (!(whole.s > 0.0)) continue;

    if (options_.split_merged_blobs && area >= kMinSplitAreaPx) {
      const Shape shape = ShapeOf(whole);
      if (shape.roundness() < options_.split_max_roundness) {
        // The profile of the lit intensity along the major axis (1-px bins,
        // linear splatting against aliasing). Two markers give two maxima
        // with a dip between; cut at the dip's minimum, across the axis.
        // |t| from the mean is at most the bounding box's diagonal.
        const double extent = std::hypot(whole.x1 - whole.x0 + 1, whole.y1 - whole.y0 + 1);
        const int bins = static_cast<int>(std::ceil(2.0 * extent)) + 3;
        if (bins <= kMaxProfileBins) {
          std::fill(profile_.begin(), profile_.begin() + bins + 1, 0.0);
          const double t_origin = -extent - 1.0;  // t of bin 0, relative to the mean
          for (std::int32_t r = blob_label.head; r >= 0; r = runs_[r].next) {
            const Run& run = runs_[r];
            const std::uint8_t* row = row_of(run.y);
            const double dy = run.y - oy - shape.mean_y;
            for (int x = run.x0; x < run.x1; ++x) {
              const double f = (x - ox - shape.mean_x) * shape.ux + dy * shape.uy - t_origin;
              const int k = std::clamp(static_cast<int>(f), 0, bins - 1);
              const double frac = std::clamp(f - k, 0.0, 1.0);
              const double w = std::max(0.0, LoadPixel<Pixel>(row, x) - background);
              profile_[k] += w * (1.0 - frac);
              profile_[k + 1] += w * frac;
            }
          }
          const int top = static_cast<int>(
              std::max_element(profile_.begin(), profile_.begin() + bins + 1) - profile_.begin());
          double best_dip = 0.0;
          int cut = -1;
          for (const int direction : {-1, 1}) {
            double low = profile_[top];
            int low_at = top;
            for (int j = top + direction; j >= 0 && j <= bins; j += direction) {
              if (profile_[j] < low) {
                low = profile_[j];
                low_at = j;
              }
              if (profile_[j] < kMinSecondPeak * profile_[top]) continue;
              const double dip = (profile_[j] - low) / profile_[j];
              if (dip > best_dip) {
                best_dip = dip;
                cut = low_at;
              }
            }
          }
          if (best_dip >= options_.split_min_dip) {
            Side side;
            side.ux = shape.ux;
            side.uy = shape.uy;
            side.t0 =
                (ox + shape.mean_x) * shape.ux + (oy + shape.mean_y) * shape.uy + t_origin + cut;
            ++stats_.splits;
            ++stats_.candidates;
            for (const int sign : {-1, 1}) {
              side.sign = sign;
              const Moments part = accumulate_lit(blob_label.head, ox, oy, side);
              if (part.n == 0 || !(part.s > 0.0)) continue;
              MOCAP_RETURN_IF_ERROR(finish(part, ox, oy, side));
            }
            continue;
          }
        }
      }
    }
    MOCAP_RETURN_IF_ERROR(finish(whole, ox, oy, Side{}));
  }
  return Status::Ok();
}

// --------------------------------------------------------- StaticMaskLearner

StaticMaskLearner::StaticMaskLearner(StaticMaskLearner&&) noexcept = default;
StaticMaskLearner& StaticMaskLearner::operator=(StaticMaskLearner&&) noexcept = default;
StaticMaskLearner::~StaticMaskLearner() = default;

Result<StaticMaskLearner> StaticMaskLearner::Create(const FrameFormat& format,
                                                    const DetectorOptions& detector_options,
                                                    const StaticMaskOptions& mask_options) {
  MOCAP_RETURN_IF_ERROR(ValidateStaticMaskOptions(mask_options));
  DetectorOptions options = detector_options;
  options.regions_of_interest.clear();
  MOCAP_ASSIGN_OR_RETURN(MarkerDetector detector, MarkerDetector::Create(format, options));
  StaticMaskLearner learner;
  learner.detector_ = std::make_unique<MarkerDetector>(std::move(detector));
  learner.mask_options_ = mask_options;
  learner.lit_counts_.assign(
      static_cast<std::size_t>(format.width_px) * static_cast<std::size_t>(format.height_px), 0);
  return learner;
}

Status StaticMaskLearner::Add(const Frame& frame) {
  if (!(frame.format == detector_->format())) {
    return InvalidArgumentError("camera " + std::to_string(frame.camera) + ": frame format " +
                                FormatName(frame.format) + " is not the mask learner's " +
                                FormatName(detector_->format()));
  }
  const Status status = Add(frame.pixels);
  if (!status.ok()) return status.WithContext("camera " + std::to_string(frame.camera));
  return status;
}

Status StaticMaskLearner::Add(std::span<const std::uint8_t> pixels) {
  MOCAP_RETURN_IF_ERROR(detector_->CheckPixels(pixels));
  if (!detector_->FindRuns(pixels)) {
    return InvalidArgumentError("more than " + std::to_string(detector_->options().max_runs) +
                                " runs of lit pixels while learning the static mask");
  }
  const auto width = static_cast<std::size_t>(detector_->format().width_px);
  for (const MarkerDetector::Run& run : detector_->runs_) {
    std::uint16_t* counts = lit_counts_.data() + static_cast<std::size_t>(run.y) * width;
    for (int x = run.x0; x < run.x1; ++x) {
      if (counts[x] < 0xffff) ++counts[x];
    }
  }
  ++frames_;
  return Status::Ok();
}

Result<StaticMask> StaticMaskLearner::Finish() const {
  if (frames_ == 0) {
    return FailedPreconditionError("static mask learner: no frames added yet");
  }
  const int width = detector_->format().width_px;
  const int height = detector_->format().height_px;
  const auto needed = static_cast<std::uint32_t>(
      std::max(1.0, std::ceil(mask_options_.min_lit_fraction * std::min(frames_, 0xffff) - 1e-9)));
  const int d = mask_options_.dilation_px;
  // Separable square dilation: along rows into `wide`, then along columns.
  std::vector<std::uint8_t> wide(static_cast<std::size_t>(width) * height, 0);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      if (lit_counts_[static_cast<std::size_t>(y) * width + x] < needed) continue;
      for (int xx = std::max(0, x - d); xx <= std::min(width - 1, x + d); ++xx) {
        wide[static_cast<std::size_t>(y) * width + xx] = 1;
      }
    }
  }
  MOCAP_ASSIGN_OR_RETURN(StaticMask mask, StaticMask::Create(width, height));
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      if (!wide[static_cast<std::size_t>(y) * width + x]) continue;
      for (int yy = std::max(0, y - d); yy <= std::min(height - 1, y + d); ++yy) mask.Set(x, yy);
    }
  }
  return mask;
}

}  // namespace mocap::capture
