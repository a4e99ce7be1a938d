// The camera rig: per camera its stable id, model and pose, plus where the
// calibration came from and how good it is. Stored as a versioned YAML file
// that states its units and conventions; the simulator, calibration and
// reconstruction all read and write this one format.
#pragma once

#include <filesystem>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "mocap/calib/camera_model.h"
#include "mocap/core/ids.h"
#include "mocap/core/rigid_transform.h"
#include "mocap/core/skeleton.h"
#include "mocap/core/status.h"

namespace mocap::calib {

inline constexpr int kRigFileVersion = 1;

struct RigCamera {
  CameraId id;  // stable id (bus path or serial; "sim-0" for the simulator)
  CameraModel model;
  RigidTransform cam_from_world;  // x_in_cam = cam_from_world * x_in_world
};

struct Rig {
  std::vector<RigCamera> cameras;
  Axis up_axis = Axis::kZ;  // world gravity axis (positive = up)
  // Free-form provenance ("source": "simulator", "created": ISO time, ...).
  std::map<std::string, std::string> provenance;
  // Quality figures by name with their unit in the name
  // ("rms_reprojection_px", "wand_length_std_mm", ...).
  std::map<std::string, double> quality;

  const RigCamera* Find(const CameraId& id) const;
};

// Fails on duplicate or empty ids and on invalid camera models.
Status ValidateRig(const Rig& rig);

Result<Rig> ReadRig(const std::filesystem::path& path);
// `file_name` is used in error messages only ("rig.yaml:12: ...").
Result<Rig> ParseRig(std::string_view text, std::string_view file_name);
Result<std::string> FormatRig(const Rig& rig);
// Writes to a temporary file and renames, so a failed write leaves any
// previous file intact.
Status WriteRig(const Rig& rig, const std::filesystem::path& path);

// Now as a provenance "created" value: UTC, ISO 8601 ("2026-01-31T12:00:00Z").
std::string ProvenanceTimestamp();

}  // namespace mocap::calib
