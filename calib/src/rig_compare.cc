#include "mocap/calib/rig_compare.h"

#include <fmt/format.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>

namespace mocap::calib {

std::string_view RigAlignmentName(RigAlignment alignment) {
  switch (alignment) {
    case RigAlignment::kNone:
      return "none";
    case RigAlignment::kRigid:
      return "rigid";
    case RigAlignment::kSimilarity:
      return "similarity";
  }
  return "?";
}

std::optional<RigAlignment> ParseRigAlignment(std::string_view name) {
  for (RigAlignment a : {RigAlignment::kNone, RigAlignment::kRigid, RigAlignment::kSimilarity}) {
    if (name == RigAlignmentName(a)) return a;
  }
  return std::nullopt;
}

Result<RigComparison> CompareRigs(const Rig& rig, const Rig& reference, RigAlignment alignment,
                                  std::string_view reference_name) {
  std::vector<Eigen::Vector3d> centres;
  std::vector<Eigen::Vector3d> reference_centres;
  std::vector<const RigCamera*> references;
  for (const auto& camera : rig.cameras) {
    const RigCamera* other = reference.Find(camera.id);
    if (other == nullptr) {
      return NotFoundError("camera " + camera.id.str() + " is not in " +
                           std::string(reference_name));
    }
    centres.push_back(camera.cam_from_world.Inverse().translation_m());
    reference_centres.push_back(other->cam_from_world.Inverse().translation_m());
    references.push_back(other);
  }
  RigComparison comparison;
  comparison.alignment = alignment;
  if (alignment != RigAlignment::kNone) {
    auto found = AlignPoints(centres, reference_centres, alignment == RigAlignment::kSimilarity);
    if (!found) {
      return InvalidArgumentError("cannot align: fewer than 3 cameras or all in a line");
    }
    comparison.reference_from_rig = *found;
  }
  const Similarity& align = comparison.reference_from_rig;
  for (std::size_t i = 0; i < centres.size(); ++i) {
    CameraDifference difference;
    difference.id = rig.cameras[i].id;
    difference.centre_error_mm = 1000.0 * (align.Apply(centres[i]) - reference_centres[i]).norm();
    const Eigen::Quaterniond solved =
        rig.cameras[i].cam_from_world.rotation() * align.rigid.rotation().conjugate();
    difference.angle_error_deg =
        Eigen::AngleAxisd(solved.conjugate() * references[i]->cam_from_world.rotation()).angle() *
        180.0 / M_PI;
    comparison.worst_centre_error_mm =
        std::max(comparison.worst_centre_error_mm, difference.centre_error_mm);
    comparison.worst_angle_error_deg =
        std::max(comparison.worst_angle_error_deg, difference.angle_error_deg);
    comparison.cameras.push_back(difference);
  }
  return comparison;
}

std::string RigComparisonText(const RigComparison& comparison) {
  std::string text = fmt::format("{:<16} {:>12} {:>12}\n", "camera", "centre mm", "angle deg");
  for (const CameraDifference& camera : comparison.cameras) {
    text += fmt::format("{:<16} {:>12.4f} {:>12.5f}\n", camera.id.str(), camera.centre_error_mm,
                        camera.angle_error_deg);
  }
  const bool scaled = comparison.alignment == RigAlignment::kSimilarity;
  text += fmt::format(
      "worst: {:.4f} mm, {:.5f} deg (alignment: {}{})\n", comparison.worst_centre_error_mm,
      comparison.worst_angle_error_deg, RigAlignmentName(comparison.alignment),
      scaled ? fmt::format(", scale {:.6f}", comparison.reference_from_rig.scale) : "");
  return text;
}

nlohmann::json RigComparisonJson(const RigComparison& comparison) {
  nlohmann::json json;
  json["alignment"] = std::string(RigAlignmentName(comparison.alignment));
  json["scale"] = comparison.reference_from_rig.scale;
  json["cameras"] = nlohmann::json::array();
  for (const CameraDifference& camera : comparison.cameras) {
    json["cameras"].push_back({{"id", camera.id.str()},
                               {"centre_error_mm", camera.centre_error_mm},
                               {"angle_error_deg", camera.angle_error_deg}});
  }
  json["worst_centre_error_mm"] = comparison.worst_centre_error_mm;
  json["worst_angle_error_deg"] = comparison.worst_angle_error_deg;
  return json;
}

}  // namespace mocap::calib
