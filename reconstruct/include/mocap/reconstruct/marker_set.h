// The performer's marker-set model: the skeleton the markers ride on (its
// base pose sized to the subject) and each marker's segment and position in
// that segment's frame. Markers on one segment form a rigid group: their
// distances are the labeller's strongest cue, and the skeleton solver fits
// the segments to them. Stored as a versioned YAML file in millimetres;
// `mocap simulate` writes the performer's as markerset.yaml:
//   format: mocap-markerset
//   version: 1
//   name: ...
//   units: mm
//   up_axis: Z
//   skeleton:
//     bone_axis: Z
//     segments:            # parents first
//       - {name: Hips, parent: GLOBAL, translation_mm: [x, y, z],
//          rotation_wxyz: [w, x, y, z], bone_length_mm: l, end_site: false}
//   markers:
//     - {name: LASI, segment: Hips, offset_in_segment_mm: [x, y, z], diameter_mm: 14}
// (translation and rotation: parent_from_segment in the base pose; end_site
// may be left out, false.)
#pragma once

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "mocap/core/skeleton.h"
#include "mocap/core/status.h"

namespace mocap::reconstruct {

inline constexpr int kMarkerSetFileVersion = 1;

struct MarkerModel {
  std::string name;                     // e.g. "LASI"
  SegmentIndex segment;                 // in MarkerSet::skeleton
  Eigen::Vector3d offset_in_segment_m;  // marker centre in that segment's frame
  double diameter_m = 0.014;
};

struct MarkerSet {
  std::string name;    // free-form, e.g. "mocap full body 39"
  Skeleton skeleton;   // base pose = the subject standing in the world frame
  Axis up_axis = Axis::kZ;
  std::vector<MarkerModel> markers;

  int num_markers() const { return static_cast<int>(markers.size()); }
  int FindMarker(std::string_view name) const;  // -1 if absent
  // Marker centres in the world frame in the base pose.
  std::vector<Eigen::Vector3d> BasePositionsM() const;
  // Markers riding on each segment (index = segment), marker indices.
  std::vector<std::vector<int>> MarkersBySegment() const;
  // Smallest distance between two markers in the base pose, metres
  // (infinity with fewer than two markers).
  double SmallestSpacingM() const;
};

// Unique non-empty names (printable UTF-8), valid segments, finite offsets
// and base poses, positive diameters, a skeleton and at least one marker.
Status ValidateMarkerSet(const MarkerSet& set);

Result<MarkerSet> ReadMarkerSet(const std::filesystem::path& path);
// `file_name` is used in messages only ("set.yaml:12: ...").
Result<MarkerSet> ParseMarkerSet(std::string_view text, std::string_view file_name);
Result<std::string> FormatMarkerSet(const MarkerSet& set);
// Temporary file + rename: a failed write leaves any previous file intact.
Status WriteMarkerSet(const MarkerSet& set, const std::filesystem::path& path);

}  // namespace mocap::reconstruct
