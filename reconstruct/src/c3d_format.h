// What the C3D reader and writer share: block and parameter-section layout,
// processor types, label rules and the parameters the writer derives
// ("The C3D File Format User Guide", https://www.c3d.org).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "mocap/core/status.h"
#include "mocap/reconstruct/marker_files.h"

namespace mocap::reconstruct::c3d {

constexpr std::size_t kBlockBytes = 512;
constexpr std::uint8_t kParameterKey = 0x50;
// Processor type byte of the parameter section (83 + 1..3).
constexpr int kIntelByte = 84;
constexpr int kDecByte = 85;
constexpr int kMipsByte = 86;
// The header's frame numbers are 16-bit; this value means "look elsewhere".
constexpr std::int64_t kHeaderFrameLimit = 65535;
// Labels per POINT:LABELS, LABELS2, ... parameter (a dimension is one byte).
constexpr int kLabelsPerParameter = 255;
// float holds every integer up to 2^24 exactly; POINT:FRAMES as a float is
// exact only up to there (TRIAL:ACTUAL_*_FIELD carries 32 bits).
constexpr std::int64_t kFloatExactLimit = std::int64_t{1} << 24;
// POINT:USED and ANALOG:USED are 16-bit words (read unsigned).
constexpr std::int64_t kMaxCount = 65535;

enum class Processor { kIntel, kDec, kMips };

std::string_view ProcessorName(Processor p);

float FloatFromBits(std::uint32_t bits);
std::uint32_t BitsFromFloat(float f);

// ASCII upper case.
std::string Upper(std::string_view text);
// Printable form of a name read from a damaged file.
std::string Printable(std::string_view text);
// Without the blanks (space, NUL, tab, CR, LF) readers strip from both ends.
std::string_view TrimLabel(std::string_view s);

// Parameters the writer derives from the trajectories and analog channels,
// so neither kept by the reader nor written from C3dWriteOptions::parameters.
bool IsDerivedParameter(std::string_view group, std::string_view name);

// OK when the writer can write `p` (type, dimensions, sizes).
Status CheckParameter(const C3dParameter& p);

// The units C3D files use, with the exact power of ten where there is one so
// that mm -> m divides by 1000 (correctly rounded) instead of multiplying by
// an inexact 0.001.
struct UnitScale {
  double units_per_metre = 0.0;  // > 0: a power of ten
  double metres_per_unit = 1.0;
  double ToMetres(double v) const {
    return units_per_metre > 0 ? v / units_per_metre : v * metres_per_unit;
  }
  double FromMetres(double v) const {
    return units_per_metre > 0 ? v * units_per_metre : v / metres_per_unit;
  }
};

UnitScale ScaleFor(LengthUnit unit);

}  // namespace mocap::reconstruct::c3d
