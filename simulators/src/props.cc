#include "mocap/simulators/props.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
#include <string>

namespace mocap::simulators {
namespace {

// Uniform in [0, 1) from the generator's raw output, so the path is the same
// with every standard library (std::uniform_real_distribution is not).
double Uniform01(std::mt19937& rng) { return static_cast<double>(rng()) / 4294967296.0; }

bool Finite(const Eigen::Vector3d& v) { return v.allFinite(); }

Eigen::Vector3d CatmullRom(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1,
                           const Eigen::Vector3d& p2, const Eigen::Vector3d& p3, double u) {
  const double u2 = u * u;
  const double u3 = u2 * u;
  return 0.5 * ((2.0 * p1) + (-p0 + p2) * u + (2.0 * p0 - 5.0 * p1 + 4.0 * p2 - p3) * u2 +
                (-p0 + 3.0 * p1 - 3.0 * p2 + p3) * u3);
}

// Cell centres of a 3x3x3 grid over the sweep region in serpentine order
// (neighbouring cells follow each other), each jittered inside its cell.
std::vector<Eigen::Vector3d> SweepPass(const WandOptions& options, std::mt19937& rng, bool reverse) {
  const Eigen::Vector3d cell = options.sweep_size_m / 3.0;
  const Eigen::Vector3d low(-0.5 * options.sweep_size_m.x(), -0.5 * options.sweep_size_m.y(),
                            options.sweep_floor_m);
  std::vector<Eigen::Vector3d> points;
  for (int iz = 0; iz < 3; ++iz) {
    for (int iy0 = 0; iy0 < 3; ++iy0) {
      const int iy = (iz % 2 == 0) ? iy0 : 2 - iy0;
      for (int ix0 = 0; ix0 < 3; ++ix0) {
        const int ix = ((iy0 + iz) % 2 == 0) ? ix0 : 2 - ix0;
        Eigen::Vector3d jitter;
        for (int k = 0; k < 3; ++k) jitter[k] = (Uniform01(rng) - 0.5) * 0.6 * cell[k];
        points.push_back(low + (Eigen::Vector3d(ix, iy, iz) + Eigen::Vector3d::Constant(0.5))
                                       .cwiseProduct(cell) +
                         jitter);
      }
    }
  }
  if (reverse) std::reverse(points.begin(), points.end());
  return points;
}

}  // namespace

Status ValidateWandOptions(const WandOptions& options) {
  if (options.marker_positions_m.size() < 2) {
    return InvalidArgumentError("wand: marker_positions_m needs at least 2 markers");
  }
  for (std::size_t i = 0; i < options.marker_positions_m.size(); ++i) {
    if (!std::isfinite(options.marker_positions_m[i])) {
      return InvalidArgumentError("wand: marker_positions_m[" + std::to_string(i) + "] is not finite");
    }
    if (i > 0 && !(options.marker_positions_m[i] - options.marker_positions_m[i - 1] >
                   options.marker_diameter_m)) {
      return InvalidArgumentError(
          "wand: marker_positions_m must increase by more than a marker diameter (at index " +
          std::to_string(i) + ")");
    }
  }
  if (!(options.marker_diameter_m > 0.0 && options.marker_diameter_m < 0.2)) {
    return InvalidArgumentError("wand: marker_diameter_m must be in (0, 0.2) m");
  }
  if (!(options.duration_s > 0.0 && options.duration_s <= 3600.0)) {
    return InvalidArgumentError("wand: duration_s must be in (0, 3600] s");
  }
  if (!(Finite(options.sweep_size_m) && options.sweep_size_m.minCoeff() > 0.0)) {
    return InvalidArgumentError("wand: sweep_size_m must be positive");
  }
  if (!(std::isfinite(options.sweep_floor_m) && options.sweep_floor_m >= 0.0)) {
    return InvalidArgumentError("wand: sweep_floor_m must be >= 0 m");
  }
  if (!(options.speed_m_per_s > 0.0 && options.speed_m_per_s <= 10.0)) {
    return InvalidArgumentError("wand: speed_m_per_s must be in (0, 10] m/s");
  }
  if (!(options.sample_rate_hz >= 1.0 && options.sample_rate_hz <= 10000.0)) {
    return InvalidArgumentError("wand: sample_rate_hz must be in [1, 10000] Hz");
  }
  return Status::Ok();
}

Result<SceneTrack> MakeWandTrack(const WandOptions& options) {
  MOCAP_RETURN_IF_ERROR(ValidateWandOptions(options));
  std::mt19937 rng(options.seed);
  // Waypoints: serpentine passes back and forth until the path is long
  // enough for the duration at the requested speed.
  const double path_needed_m = options.duration_s * options.speed_m_per_s;
  std::vector<Eigen::Vector3d> waypoints;
  double length_m = 0.0;
  for (int pass = 0; length_m < path_needed_m || waypoints.size() < 4; ++pass) {
    for (const Eigen::Vector3d& p : SweepPass(options, rng, pass % 2 == 1)) {
      if (!waypoints.empty()) length_m += (p - waypoints.back()).norm();
      waypoints.push_back(p);
    }
  }
  // Cumulative arc length (chords) at each waypoint: time = length / speed.
  std::vector<double> at_m(waypoints.size(), 0.0);
  for (std::size_t i = 1; i < waypoints.size(); ++i) {
    at_m[i] = at_m[i - 1] + (waypoints[i] - waypoints[i - 1]).norm();
  }

  // Orientation: the wand turns continuously about the vertical and nods up
  // and down, at rates that do not divide each other, so it points along
  // many directions; the phases are seeded.
  const double yaw_phase = 2.0 * std::numbers::pi * Uniform01(rng);
  const double pitch_phase = 2.0 * std::numbers::pi * Uniform01(rng);
  const double yaw_rate_rad_s = 0.9;
  const double pitch_rate_rad_s = 0.37;
  const double pitch_amplitude_rad = 1.1;

  const auto& positions = options.marker_positions_m;
  const double mid_m = 0.5 * (positions.front() + positions.back());

  SceneTrack track;
  track.kind = "wand";
  for (std::size_t i = 0; i < positions.size(); ++i) {
    track.marker_names.push_back("wand-" + std::to_string(i));
    track.marker_diameter_m.push_back(options.marker_diameter_m);
  }
  track.sample_rate_hz = options.sample_rate_hz;
  track.num_samples = static_cast<int>(std::ceil(options.duration_s * options.sample_rate_hz)) + 1;
  track.num_capsules = 0;
  track.marker_in_world_m.reserve(static_cast<std::size_t>(track.num_samples) * positions.size());
  std::size_t segment = 0;
  for (int s = 0; s < track.num_samples; ++s) {
    const double time_s = s / options.sample_rate_hz;
    const double along_m = time_s * options.speed_m_per_s;
    while (segment + 2 < waypoints.size() && at_m[segment + 1] < along_m) ++segment;
    const double span_m = at_m[segment + 1] - at_m[segment];
    const double u = std::clamp(span_m > 0.0 ? (along_m - at_m[segment]) / span_m : 0.0, 0.0, 1.0);
    const Eigen::Vector3d& p1 = waypoints[segment];
    const Eigen::Vector3d& p2 = waypoints[segment + 1];
    const Eigen::Vector3d& p0 = segment > 0 ? waypoints[segment - 1] : p1;
    const Eigen::Vector3d& p3 = segment + 2 < waypoints.size() ? waypoints[segment + 2] : p2;
    const Eigen::Vector3d centre = CatmullRom(p0, p1, p2, p3, u);
    const double yaw = yaw_phase + yaw_rate_rad_s * time_s;
    const double pitch = pitch_amplitude_rad * std::sin(pitch_phase + pitch_rate_rad_s * time_s);
    const Eigen::Vector3d direction(std::cos(pitch) * std::cos(yaw),
                                    std::cos(pitch) * std::sin(yaw), std::sin(pitch));
    for (double position_m : positions) {
      track.marker_in_world_m.push_back(centre + (position_m - mid_m) * direction);
    }
  }
  MOCAP_RETURN_IF_ERROR(ValidateSceneTrack(track));
  return track;
}

Result<SceneTrack> MakeSingleMarkerTrack(const WandOptions& options) {
  auto wand = MakeWandTrack(options);
  if (!wand.ok()) return wand.status();
  const SceneTrack& full = wand.value();
  SceneTrack track;
  track.kind = "marker";
  track.marker_names = {"marker-0"};
  track.marker_diameter_m = {full.marker_diameter_m.front()};
  track.sample_rate_hz = full.sample_rate_hz;
  track.num_samples = full.num_samples;
  track.marker_in_world_m.reserve(static_cast<std::size_t>(full.num_samples));
  for (int s = 0; s < full.num_samples; ++s) track.marker_in_world_m.push_back(full.MarkerAt(s, 0));
  return track;
}

Status ValidateLFrameOptions(const LFrameOptions& options) {
  const auto& markers = options.markers_in_lframe_m;
  if (markers.size() < 3) {
    return InvalidArgumentError("L-frame: markers_in_lframe_m needs at least 3 markers");
  }
  for (std::size_t i = 0; i < markers.size(); ++i) {
    if (!Finite(markers[i])) {
      return InvalidArgumentError("L-frame: markers_in_lframe_m[" + std::to_string(i) +
                                  "] is not finite");
    }
    for (std::size_t j = 0; j < i; ++j) {
      if ((markers[i] - markers[j]).norm() <= options.marker_diameter_m) {
        return InvalidArgumentError("L-frame: markers " + std::to_string(j) + " and " +
                                    std::to_string(i) + " overlap");
      }
    }
  }
  if (!(options.marker_diameter_m > 0.0 && options.marker_diameter_m < 0.2)) {
    return InvalidArgumentError("L-frame: marker_diameter_m must be in (0, 0.2) m");
  }
  if (!(options.frame_thickness_m >= 0.0 && options.frame_thickness_m < 0.5)) {
    return InvalidArgumentError("L-frame: frame_thickness_m must be in [0, 0.5) m");
  }
  if (!(options.duration_s > 0.0 && options.duration_s <= 3600.0)) {
    return InvalidArgumentError("L-frame: duration_s must be in (0, 3600] s");
  }
  if (!options.world_from_lframe.translation_m().allFinite()) {
    return InvalidArgumentError("L-frame: world_from_lframe is not finite");
  }
  return Status::Ok();
}

Result<SceneTrack> MakeLFrameTrack(const LFrameOptions& options) {
  MOCAP_RETURN_IF_ERROR(ValidateLFrameOptions(options));
  SceneTrack track;
  track.kind = "lframe";
  const double lift_m = options.frame_thickness_m + 0.5 * options.marker_diameter_m;
  std::vector<Eigen::Vector3d> in_world;
  for (std::size_t i = 0; i < options.markers_in_lframe_m.size(); ++i) {
    track.marker_names.push_back("lframe-" + std::to_string(i));
    track.marker_diameter_m.push_back(options.marker_diameter_m);
    in_world.push_back(options.world_from_lframe *
                       (options.markers_in_lframe_m[i] + Eigen::Vector3d(0.0, 0.0, lift_m)));
  }
  // Static: two samples (start and end) interpolate to the same place.
  track.sample_rate_hz = 1.0 / options.duration_s;
  track.num_samples = 2;
  for (int s = 0; s < track.num_samples; ++s) {
    track.marker_in_world_m.insert(track.marker_in_world_m.end(), in_world.begin(), in_world.end());
  }
  MOCAP_RETURN_IF_ERROR(ValidateSceneTrack(track));
  return track;
}

}  // namespace mocap::simulators
