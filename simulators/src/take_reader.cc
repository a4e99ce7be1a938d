#include "mocap/simulators/take_reader.h"

#include <cmath>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <unordered_map>

#include "mocap/core/csv.h"
#include "mocap/core/file_io.h"

namespace mocap::simulators {

namespace fs = std::filesystem;

Result<TakeTiming> ReadTakeTiming(const fs::path& take) {
  TakeTiming out;
  const fs::path path = take / "take.json";
  if (!fs::exists(path)) return out;
  MOCAP_ASSIGN_OR_RETURN(const std::string text, ReadInputFile(path));
  const auto json = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (json.is_discarded() || !json.is_object())
    return ParseError(path.string(), 0, "not a JSON object");
  const auto timing = json.find("timing");
  if (timing == json.end() || !timing->is_object()) return out;
  if (const auto rate = timing->find("frame_rate_hz"); rate != timing->end() && rate->is_number()) {
    out.frame_rate_hz = rate->get<double>();
  }
  if (const auto exposure = timing->find("exposure_us");
      exposure != timing->end() && exposure->is_number()) {
    out.exposure_s = exposure->get<double>() * 1e-6;
  }
  if (const auto sync = timing->find("sync"); sync != timing->end() && *sync == "free") {
    out.sync = capture::SyncMode::kFreeRunning;
  }
  if (!std::isfinite(out.frame_rate_hz) || out.frame_rate_hz <= 0.0) {
    return ParseError(path.string(), 0, "timing.frame_rate_hz must be a positive number");
  }
  return out;
}

Result<TruthMarkers> ReadTruthMarkers(const fs::path& take) {
  const fs::path path = take / "markers.csv";
  if (!fs::exists(path)) return NotFoundError(path.string() + ": absent (not a simulated take?)");
  MOCAP_ASSIGN_OR_RETURN(CsvReader csv, CsvReader::Open(path));
  int column[6];
  const char* names[6] = {"frame", "time_s", "marker", "x_m", "y_m", "z_m"};
  for (int i = 0; i < 6; ++i) {
    MOCAP_ASSIGN_OR_RETURN(column[i], csv.Column(names[i]));
  }
  TruthMarkers truth;
  std::unordered_map<std::string, int> marker_index;
  std::map<std::int64_t, std::vector<std::pair<int, Eigen::Vector3d>>> rows;
  std::map<std::int64_t, double> times;
  constexpr long long kMaxFrames = 10'000'000;
  while (csv.Next()) {
    MOCAP_ASSIGN_OR_RETURN(const long long frame, csv.Int(column[0]));
    if (frame < 0 || frame > kMaxFrames)
      return csv.Error("frame must be 0 to " + std::to_string(kMaxFrames));
    MOCAP_ASSIGN_OR_RETURN(const double time_s, csv.Double(column[1]));
    MOCAP_ASSIGN_OR_RETURN(const std::string_view marker, csv.Field(column[2]));
    Eigen::Vector3d p;
    for (int i = 0; i < 3; ++i) {
      MOCAP_ASSIGN_OR_RETURN(p[i], csv.Double(column[3 + i]));
    }
    auto [it, added] =
        marker_index.emplace(std::string(marker), static_cast<int>(truth.names.size()));
    if (added) truth.names.emplace_back(marker);
    rows[frame].emplace_back(it->second, p);
    times[frame] = time_s;
  }
  if (rows.empty()) return NotFoundError(path.string() + ": no truth rows");
  if (rows.begin()->first != 0) return ParseError(path.string(), 0, "frames must run from 0");
  const auto frames = static_cast<std::size_t>(rows.rbegin()->first + 1);
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  truth.frame_times_s.assign(frames, kNaN);
  truth.positions_m.assign(frames * truth.names.size(), Eigen::Vector3d::Constant(kNaN));
  for (const auto& [frame, markers] : rows) {
    truth.frame_times_s[static_cast<std::size_t>(frame)] = times[frame];
    for (const auto& [m, p] : markers) {
      truth.positions_m[static_cast<std::size_t>(frame) * truth.names.size() +
                        static_cast<std::size_t>(m)] = p;
    }
  }
  // Frames without a row (every marker hidden from the writer: none exist
  // today) take their time from the rate of the others.
  const double t0 = truth.frame_times_s.front();
  const double rate = frames > 1 ? (frames - 1) / (truth.frame_times_s.back() - t0) : 1.0;
  for (std::size_t f = 0; f < frames; ++f) {
    if (!std::isfinite(truth.frame_times_s[f]))
      truth.frame_times_s[f] = t0 + static_cast<double>(f) / rate;
  }
  return truth;
}

Status VisitTruthImagePoints(const fs::path& take, const TruthPointVisitor& visit) {
  const fs::path path = take / "truth_2d.csv";
  if (!fs::exists(path)) return NotFoundError(path.string() + ": absent (not a simulated take?)");
  MOCAP_ASSIGN_OR_RETURN(CsvReader csv, CsvReader::Open(path));
  int column[8];
  const char* names[8] = {"camera", "sequence", "mid_exposure_host_s", "marker",
                          "x_px",   "y_px",     "radius_px",           "depth_m"};
  for (int i = 0; i < 8; ++i) {
    MOCAP_ASSIGN_OR_RETURN(column[i], csv.Column(names[i]));
  }
  TruthImagePoint point;
  while (csv.Next()) {
    MOCAP_ASSIGN_OR_RETURN(const std::string_view camera, csv.Field(column[0]));
    if (camera != point.camera.str()) point.camera = CameraId(std::string(camera));
    MOCAP_ASSIGN_OR_RETURN(const long long sequence, csv.Int(column[1]));
    point.sequence = sequence;
    MOCAP_ASSIGN_OR_RETURN(point.mid_exposure_host_s, csv.Double(column[2]));
    MOCAP_ASSIGN_OR_RETURN(const std::string_view marker, csv.Field(column[3]));
    point.marker.assign(marker);
    MOCAP_ASSIGN_OR_RETURN(point.centre_px.x(), csv.Double(column[4]));
    MOCAP_ASSIGN_OR_RETURN(point.centre_px.y(), csv.Double(column[5]));
    MOCAP_ASSIGN_OR_RETURN(point.radius_px, csv.Double(column[6]));
    MOCAP_ASSIGN_OR_RETURN(point.depth_m, csv.Double(column[7]));
    visit(point);
  }
  return Status::Ok();
}

Result<std::vector<TruthImagePoint>> ReadTruthImagePoints(const fs::path& take) {
  std::vector<TruthImagePoint> points;
  MOCAP_RETURN_IF_ERROR(
      VisitTruthImagePoints(take, [&](const TruthImagePoint& point) { points.push_back(point); }));
  return points;
}

Result<std::vector<std::uint8_t>> CountViews(const TruthMarkers& truth, const fs::path& take) {
  std::vector<std::uint8_t> views(truth.positions_m.size(), 0);
  std::unordered_map<std::string, std::size_t> marker_index;
  for (std::size_t m = 0; m < truth.names.size(); ++m) marker_index.emplace(truth.names[m], m);
  const double t0 = truth.num_frames() > 0 ? truth.frame_times_s.front() : 0.0;
  const double rate =
      truth.num_frames() > 1 ? (truth.num_frames() - 1) / (truth.frame_times_s.back() - t0) : 1.0;
  MOCAP_RETURN_IF_ERROR(VisitTruthImagePoints(take, [&](const TruthImagePoint& point) {
    const auto it = marker_index.find(point.marker);
    if (it == marker_index.end()) return;
    const auto frame = std::llround((point.mid_exposure_host_s - t0) * rate);
    if (frame < 0 || frame >= truth.num_frames()) return;
    std::uint8_t& count = views[static_cast<std::size_t>(frame) * truth.names.size() + it->second];
    if (count < 255) ++count;
  }));
  return views;
}

}  // namespace mocap::simulators
