#include "reconstruct_json.h"

namespace mocap::apps {

nlohmann::json SummaryJson(const reconstruct::ReconstructionSummary& s) {
  nlohmann::json j = {{"frames", s.frames},
                      {"points", s.points},
                      {"labelled_points", s.labelled_points},
                      {"unlabelled_points", s.unlabelled_points},
                      {"single_ray_points", s.single_ray_points},
                      {"relabelled_points", s.relabelled_points},
                      {"tracks", s.tracks},
                      {"labels_withdrawn", s.labelling.labels_withdrawn},
                      {"initial_labelling_frame", s.labelling.initial_labelling_frame},
                      {"filled_rigid", s.gap_fill.filled_rigid},
                      {"filled_spline", s.gap_fill.filled_spline},
                      {"gaps_left", s.gap_fill.gaps_left},
                      {"seconds", s.seconds}};
  if (s.skeleton) {
    j["skeleton"] = {{"frames_solved", s.skeleton->frames_solved},
                     {"frames_missing", s.skeleton->frames_missing},
                     {"marker_rms_mm", 1e3 * s.skeleton->marker_rms_m},
                     {"marker_max_mm", 1e3 * s.skeleton->marker_max_m},
                     {"markers_rejected", s.skeleton->markers_rejected}};
  }
  return j;
}

nlohmann::json EvaluationJson(const reconstruct::ReconstructionEvaluation& e) {
  nlohmann::json j = {{"frame_offset", e.frame_offset},
                      {"visible_samples", e.visible_samples},
                      {"reconstructed_samples", e.reconstructed_samples},
                      {"reconstructed_percent", e.reconstructed_percent()},
                      {"measured_samples", e.measured},
                      {"single_ray_samples", e.single_ray},
                      {"correctly_labelled", e.correctly_labelled},
                      {"labelled_correct_percent", e.labelled_correct_percent()},
                      {"ghosts", e.ghosts},
                      {"rms_error_mm", e.rms_error_mm},
                      {"p95_error_mm", e.p95_error_mm},
                      {"max_error_mm", e.max_error_mm},
                      {"single_ray_rms_mm", e.single_ray_rms_mm},
                      {"filled_samples", e.filled},
                      {"filled_rms_mm", e.filled_rms_mm}};
  nlohmann::json angles = nlohmann::json::array();
  for (const auto& a : e.joint_angles) {
    angles.push_back({{"segment", a.segment},
                      {"frames", a.frames},
                      {"rms_deg", a.rms_deg},
                      {"max_deg", a.max_deg}});
  }
  j["joint_angles"] = angles;
  return j;
}

}  // namespace mocap::apps
