#include "mocap/calib/intrinsic_report.h"

#include <fmt/format.h>

#include <algorithm>
#include <nlohmann/json.hpp>

namespace mocap::calib {
namespace {

nlohmann::json DistortionJson(const Distortion& d, bool rational) {
  nlohmann::json json = {{"k1", d.k1}, {"k2", d.k2}, {"p1", d.p1}, {"p2", d.p2}, {"k3", d.k3}};
  if (rational) {
    json["k4"] = d.k4;
    json["k5"] = d.k5;
    json["k6"] = d.k6;
  }
  return json;
}

std::string ViewStatus(const ViewReport& view) {
  if (!view.pattern_found) return "not used: " + view.reason;
  if (view.rejected) return "rejected: " + view.reason;
  return view.reason.empty() ? "used" : "used (" + view.reason + ")";
}

}  // namespace

std::string IntrinsicResult::BriefReport() const {
  const auto rejected = std::count_if(views.begin(), views.end(),
                                      [](const ViewReport& view) { return view.rejected; });
  const PinholeIntrinsics& k = model.intrinsics();
  return fmt::format(
      "{} of {} views ({} rejected), RMS {:.3f} px ({}); {}x{} px, fx {:.1f} fy {:.1f} px",
      views_used, views.size(), rejected, rms_px, TerminationName(termination), model.width_px(),
      model.height_px(), k.fx_px, k.fy_px);
}

Rig IntrinsicRig(const IntrinsicResult& result, const CameraId& id, std::string_view pattern,
                 double square_mm, std::size_t image_count) {
  Rig rig;
  rig.cameras.push_back({id, result.model, RigidTransform::Identity()});
  rig.provenance["source"] = "mocap calibrate intrinsics";
  rig.provenance["pattern"] = std::string(pattern);
  rig.provenance["square_mm"] = fmt::format("{:g}", square_mm);
  rig.provenance["images"] = std::to_string(image_count);
  rig.provenance["created"] = ProvenanceTimestamp();
  rig.quality["rms_reprojection_px"] = result.rms_px;
  rig.quality["views_used"] = result.views_used;
  return rig;
}

std::string IntrinsicSummaryText(const IntrinsicResult& result, const CameraId& id, bool rational) {
  std::size_t width = 5;
  for (const auto& view : result.views) width = std::max(width, view.image.string().size());
  std::string text =
      fmt::format("{:<{}}  {:>7}  {:>7}  {}\n", "image", width, "corners", "rms px", "status");
  for (const auto& view : result.views) {
    const bool used = view.pattern_found && !view.rejected;
    text +=
        fmt::format("{:<{}}  {:>7}  {:>7}  {}\n", view.image.string(), width, view.corners,
                    used ? fmt::format("{:.3f}", view.rms_px) : std::string("-"), ViewStatus(view));
  }
  const auto& k = result.model.intrinsics();
  const auto& d = result.model.distortion();
  text += fmt::format("camera {}: {}x{} px, fx {:.3f} fy {:.3f} cx {:.3f} cy {:.3f} px\n", id.str(),
                      result.model.width_px(), result.model.height_px(), k.fx_px, k.fy_px, k.cx_px,
                      k.cy_px);
  text += fmt::format("distortion: k1 {:.6g} k2 {:.6g} p1 {:.6g} p2 {:.6g} k3 {:.6g}", d.k1, d.k2,
                      d.p1, d.p2, d.k3);
  if (rational) text += fmt::format(" k4 {:.6g} k5 {:.6g} k6 {:.6g}", d.k4, d.k5, d.k6);
  text += "\n";
  text += fmt::format("RMS reprojection error {:.4f} px over {} of {} views", result.rms_px,
                      result.views_used, result.views.size());
  return text;
}

nlohmann::json IntrinsicResultJson(const IntrinsicResult& result, const CameraId& id,
                                   bool rational) {
  const auto& k = result.model.intrinsics();
  nlohmann::json views = nlohmann::json::array();
  for (const auto& view : result.views) {
    views.push_back({{"image", view.image.string()},
                     {"pattern_found", view.pattern_found},
                     {"corners", view.corners},
                     {"rms_px", view.rms_px},
                     {"used", view.pattern_found && !view.rejected},
                     {"rejected", view.rejected},
                     {"reason", view.reason}});
  }
  return {
      {"camera_id", id.str()},
      {"rms_px", result.rms_px},
      {"views_used", result.views_used},
      {"width_px", result.model.width_px()},
      {"height_px", result.model.height_px()},
      {"fx", k.fx_px},
      {"fy", k.fy_px},
      {"cx", k.cx_px},
      {"cy", k.cy_px},
      {"distortion", DistortionJson(result.model.distortion(), rational)},
      {"views", views},
  };
}

}  // namespace mocap::calib
