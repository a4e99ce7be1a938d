#include "station_messages.h"

#include <algorithm>
#include <cmath>

#include "mocap/core/file_io.h"
#include "mocap/reconstruct/marker_files.h"

namespace mocap::live {
namespace {

namespace fs = std::filesystem;

nlohmann::json Vector(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

}  // namespace

std::string DumpJson(const nlohmann::json& message) {
  return message.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

nlohmann::json RigJson(const calib::Rig& rig) {
  nlohmann::json cameras = nlohmann::json::array();
  for (const calib::RigCamera& camera : rig.cameras) {
    const calib::PinholeIntrinsics& k = camera.model.intrinsics();
    const Eigen::Quaterniond& q = camera.cam_from_world.rotation();
    const Eigen::Vector3d centre_in_world = camera.cam_from_world.Inverse().translation_m();
    cameras.push_back({{"id", camera.id.str()},
                       {"width_px", camera.model.width_px()},
                       {"height_px", camera.model.height_px()},
                       {"fx_px", k.fx_px},
                       {"fy_px", k.fy_px},
                       {"cx_px", k.cx_px},
                       {"cy_px", k.cy_px},
                       {"cam_from_world",
                        {{"rotation_wxyz", {q.w(), q.x(), q.y(), q.z()}},
                         {"translation_m", Vector(camera.cam_from_world.translation_m())}}},
                       {"position_in_world_m", Vector(centre_in_world)}});
  }
  return {{"up_axis", std::string(AxisName(rig.up_axis))}, {"cameras", cameras}};
}

void AddMarkerSetJson(const reconstruct::MarkerSet* set, nlohmann::json* hello) {
  nlohmann::json names = nlohmann::json::array(), segments = nlohmann::json::array(),
                 bones = nlohmann::json::array();
  if (set != nullptr) {
    for (const auto& marker : set->markers) names.push_back(marker.name);
    const auto& all = set->skeleton.segments();
    for (std::size_t i = 0; i < all.size(); ++i) {
      segments.push_back(all[i].name);
      if (all[i].parent.valid()) bones.push_back({all[i].parent.value(), static_cast<int>(i)});
    }
  }
  (*hello)["marker_names"] = names;
  (*hello)["segment_names"] = segments;
  (*hello)["bones"] = bones;
}

nlohmann::json TakesJson(const fs::path& sessions_dir) {
  std::vector<fs::path> dirs;
  std::error_code error;
  for (const auto& entry : fs::directory_iterator(sessions_dir, error)) {
    const std::string name = entry.path().filename().string();
    if (name.empty() || name[0] == '.') continue;
    if (fs::is_regular_file(entry.path() / "detections.bin", error)) dirs.push_back(entry.path());
  }
  std::sort(dirs.begin(), dirs.end());
  nlohmann::json takes = nlohmann::json::array();
  for (const fs::path& dir : dirs) {
    nlohmann::json take = {{"name", dir.filename().string()}};
    // console.json: what the console wrote when the take ended.
    const Result<std::string> summary = ReadInputFile(dir / "console.json", "take summary");
    if (summary.ok()) {
      const auto j = nlohmann::json::parse(*summary, nullptr, false);
      if (j.is_object()) {
        for (const char* key : {"sets", "seconds", "scene", "drops"}) {
          if (j.contains(key)) take[key] = j[key];
        }
      }
    }
    nlohmann::json files = nlohmann::json::array();
    for (const char* file : {"take.c3d", "take.trc", "take.htr", "rigidbodies.csv"}) {
      if (fs::is_regular_file(dir / file, error)) files.push_back(file);
    }
    take["reconstructed"] = fs::is_regular_file(dir / "take.c3d", error);
    take["files"] = files;
    takes.push_back(take);
  }
  return takes;
}

Result<std::string> PlaybackJson(const fs::path& take_dir, const std::string& take) {
  MOCAP_ASSIGN_OR_RETURN(const reconstruct::LoadedMarkers loaded,
                         reconstruct::ReadC3d(take_dir / "take.c3d"));
  const reconstruct::MarkerTrajectories& t = loaded.trajectories;
  nlohmann::json j = {{"take", take},
                      {"frame_rate_hz", t.frame_rate_hz},
                      {"marker_names", t.marker_names},
                      {"frames", nlohmann::json::array()}};
  nlohmann::json& frames = j["frames"];
  for (int f = 0; f < t.num_frames; ++f) {
    nlohmann::json row = nlohmann::json::array();
    for (int m = 0; m < t.num_markers(); ++m) {
      const Eigen::Vector3d& p = t.At(f, m);
      for (int k = 0; k < 3; ++k) {
        if (std::isfinite(p[k])) {
          row.push_back(std::round(p[k] * 1e4) / 1e4);
        } else {
          row.push_back(nullptr);
        }
      }
    }
    frames.push_back(std::move(row));
  }
  return DumpJson(j);
}

nlohmann::json LatencyHistogramJson(const std::vector<double>& latencies_us) {
  constexpr int kBins = 20;
  constexpr double kBinUs = 50.0;
  std::vector<std::int64_t> counts(kBins + 1, 0);  // the last: beyond 1000 us
  for (double us : latencies_us) {
    if (!std::isfinite(us) || us < 0) continue;
    ++counts[static_cast<std::size_t>(std::min<double>(kBins, std::floor(us / kBinUs)))];
  }
  nlohmann::json edges = nlohmann::json::array();
  for (int i = 0; i <= kBins; ++i) edges.push_back(i * kBinUs);
  return {{"edges", edges}, {"counts", counts}};
}

}  // namespace mocap::live
