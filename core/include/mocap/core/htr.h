// HTR (Motion Analysis "Hierarchical Translation Rotation") reading and
// writing. Reading: a segment's local transform is
//   parent_from_segment = T(base_t + frame_t) * R(base) * R(frame)
// (the common reading, "frame translation before the base rotation").
// The writer only produces files that every reading agrees on: segments with
// a constant translation get zero frame translation, segments whose
// translation varies get an identity base rotation.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>

#include "mocap/core/euler.h"
#include "mocap/core/motion.h"
#include "mocap/core/motion_file.h"
#include "mocap/core/status.h"

namespace mocap {

// How a frame row composes with the base position (formats.md: readers
// disagree). Files written by WriteHtr read the same under both.
enum class HtrReading {
  // T(base_t + frame_t) * R(base) * R(frame): the common reading, default.
  kFrameTranslationBeforeBaseRotation,
  // T(base_t) * R(base) * T(frame_t) * R(frame).
  kFrameTranslationAfterBaseRotation,
};

struct HtrReadOptions {
  HtrReading reading = HtrReading::kFrameTranslationBeforeBaseRotation;
};

Result<LoadedMotion> ReadHtr(const std::filesystem::path& path,
                             const HtrReadOptions& options = {});
// `file_name` is used in error messages only.
Result<LoadedMotion> ParseHtr(std::string_view text, std::string_view file_name,
                              const HtrReadOptions& options = {});

struct HtrWriteOptions {
  EulerOrder euler_order = EulerOrder::kZYX;       // EulerRotationOrder
  LengthUnit length_unit = LengthUnit::kMillimetre;  // CalibrationUnits
  bool degrees = true;                             // RotationUnits
  int decimals = 8;  // digits after the point; 8 keeps round trips < 1e-9 m
};

// Fails if a segment name cannot be written (empty, whitespace, '#', '[' or
// ']', or the reserved parent name GLOBAL) or the frame rate is not positive.
Result<std::string> FormatHtr(const Motion& motion,
                              const HtrWriteOptions& options = {});
Status WriteHtr(const Motion& motion, const std::filesystem::path& path,
                const HtrWriteOptions& options = {});

}  // namespace mocap
