// The floor calibration's summaries: FloorResult::BriefReport, the text
// `mocap calibrate floor` prints and its JSON.
#include <fmt/format.h>

#include <nlohmann/json.hpp>

#include "mocap/calib/floor.h"

namespace mocap::calib {

FloorOptions FloorOptionsForRig(const Rig& rig) {
  FloorOptions options;
  const auto scale = rig.provenance.find("scale");
  options.solve_scale = scale != rig.provenance.end() && scale->second == "unknown";
  return options;
}

std::string FloorResult::BriefReport() const {
  return fmt::format("L-frame: {} markers, {} frames, fit RMS {:.3f} mm, scale {:.6f} ({})",
                     markers_in_world_m.size(), frames_used, 1000.0 * fit_rms_m, scale,
                     TerminationName(termination));
}

std::string FloorSummaryText(const FloorResult& result, const LFrameGeometry& lframe,
                             const FloorOptions& options) {
  std::string text = fmt::format("L-frame '{}' found in {} frames: fit RMS {:.3f} mm", lframe.name,
                                 result.frames_used, 1000.0 * result.fit_rms_m);
  if (options.solve_scale) text += fmt::format(", scale {:.6f} (rig had no scale)", result.scale);
  text += "\n";
  for (std::size_t i = 0; i < result.markers_in_world_m.size(); ++i) {
    const Eigen::Vector3d& x = result.markers_in_world_m[i];
    text += fmt::format("  marker {}: ({:8.2f}, {:8.2f}, {:8.2f}) mm, {:.3f} mm from the model\n",
                        i, 1000.0 * x.x(), 1000.0 * x.y(), 1000.0 * x.z(),
                        1000.0 * result.marker_error_m[i]);
  }
  return text;
}

nlohmann::json FloorResultJson(const FloorResult& result) {
  nlohmann::json json;
  json["frames_used"] = result.frames_used;
  json["fit_rms_mm"] = 1000.0 * result.fit_rms_m;
  json["scale"] = result.scale;
  json["marker_error_mm"] = nlohmann::json::array();
  for (double e : result.marker_error_m) json["marker_error_mm"].push_back(1000.0 * e);
  return json;
}

}  // namespace mocap::calib
