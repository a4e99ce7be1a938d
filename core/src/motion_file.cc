#include "mocap/core/motion_file.h"

#include "mocap/core/asf_amc.h"
#include "mocap/core/bvh.h"
#include "mocap/core/htr.h"
#include "mocap/core/text.h"

namespace mocap {

std::string_view MotionFormatName(MotionFormat format) {
  switch (format) {
    case MotionFormat::kHtr:
      return "HTR";
    case MotionFormat::kBvh:
      return "BVH";
    case MotionFormat::kAsfAmc:
      return "ASF/AMC";
  }
  return "?";
}

std::string_view LengthUnitName(LengthUnit unit) {
  switch (unit) {
    case LengthUnit::kMetre:
      return "m";
    case LengthUnit::kCentimetre:
      return "cm";
    case LengthUnit::kMillimetre:
      return "mm";
    case LengthUnit::kInch:
      return "in";
    case LengthUnit::kCmuAsf:
      return "cmu";
  }
  return "?";
}

double MetresPerUnit(LengthUnit unit) {
  switch (unit) {
    case LengthUnit::kMetre:
      return 1.0;
    case LengthUnit::kCentimetre:
      return 0.01;
    case LengthUnit::kMillimetre:
      return 0.001;
    case LengthUnit::kInch:
      return 0.0254;
    // CMU's ASF/AMC unit: inches scaled by ":units length 0.45" (0.056444 m).
    case LengthUnit::kCmuAsf:
      return 0.0254 / 0.45;
  }
  return 1.0;
}

std::optional<LengthUnit> ParseLengthUnit(std::string_view text) {
  const std::string t = text::ToLower(text);
  if (t == "m" || t == "meter" || t == "meters" || t == "metre" || t == "metres")
    return LengthUnit::kMetre;
  if (t == "cm" || t == "centimeters" || t == "centimetres") return LengthUnit::kCentimetre;
  if (t == "mm" || t == "millimeters" || t == "millimetres") return LengthUnit::kMillimetre;
  if (t == "in" || t == "inch" || t == "inches") return LengthUnit::kInch;
  if (t == "cmu") return LengthUnit::kCmuAsf;
  return std::nullopt;
}

Result<LoadedMotion> ReadMotionFile(const std::filesystem::path& path,
                                    const std::optional<std::filesystem::path>& skeleton_path) {
  const std::string ext = text::ToLower(path.extension().string());
  if (ext == ".htr") return ReadHtr(path);
  if (ext == ".bvh") return ReadBvh(path);
  if (ext == ".asf") return ReadAsf(path);
  if (ext == ".amc") {
    if (!skeleton_path) {
      return InvalidArgumentError(path.string() +
                                  ": an AMC motion needs its ASF skeleton (--skeleton FILE.asf)");
    }
    return ReadAsfAmc(*skeleton_path, path);
  }
  return UnsupportedError(path.string() + ": unknown motion file extension '" +
                          path.extension().string() + "' (expected .htr, .bvh, .asf or .amc)");
}

}  // namespace mocap
