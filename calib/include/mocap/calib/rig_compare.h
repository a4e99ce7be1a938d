// A rig against a reference rig (the simulator's truth, or an earlier
// calibration): each camera's centre and orientation difference after the
// best alignment of the camera centres (`mocap calibrate compare`).
#pragma once

#include <nlohmann/json_fwd.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "mocap/calib/geometry.h"
#include "mocap/calib/rig.h"
#include "mocap/core/ids.h"
#include "mocap/core/status.h"

namespace mocap::calib {

// How the rig's world frame is mapped onto the reference's before comparing:
// not at all (the same world frame), the best rotation + translation of the
// camera centres, or that and a scale.
enum class RigAlignment { kNone, kRigid, kSimilarity };
std::string_view RigAlignmentName(RigAlignment alignment);  // "none", "rigid", "similarity"
// "none", "rigid" or "similarity"; nullopt otherwise.
std::optional<RigAlignment> ParseRigAlignment(std::string_view name);

struct CameraDifference {
  CameraId id;
  double centre_error_mm = 0.0;  // aligned centre to the reference centre
  double angle_error_deg = 0.0;  // rotation between the aligned and reference orientation
};

struct RigComparison {
  RigAlignment alignment = RigAlignment::kRigid;
  Similarity reference_from_rig;          // identity for kNone; scale 1 unless kSimilarity
  std::vector<CameraDifference> cameras;  // the rig's camera order
  double worst_centre_error_mm = 0.0;
  double worst_angle_error_deg = 0.0;
};

// Every camera of `rig` must be in `reference` (`reference_name`, e.g. its
// file, names it in the error); an alignment needs 3 cameras not in a line.
Result<RigComparison> CompareRigs(const Rig& rig, const Rig& reference, RigAlignment alignment,
                                  std::string_view reference_name);

// The per-camera table and the worst line, as `mocap calibrate compare`
// prints them.
std::string RigComparisonText(const RigComparison& comparison);
// {"alignment", "scale", "cameras": [{"id", "centre_error_mm",
// "angle_error_deg"}], "worst_centre_error_mm", "worst_angle_error_deg"}.
nlohmann::json RigComparisonJson(const RigComparison& comparison);

}  // namespace mocap::calib
