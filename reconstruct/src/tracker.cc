#include "mocap/reconstruct/tracker.h"

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <string>
#include <utility>

#include "mocap/reconstruct/internal/correspondence_scratch.h"

namespace mocap::reconstruct {
namespace {

// Samples a track's motion model is fitted to: a quadratic over the last six
// (50 ms at 120 Hz) averages the triangulation noise of the velocity used for
// free-running compensation while following the accelerations of a jumping
// jack (the model error of a quadratic over the window stays well under a
// millimetre there).
constexpr int kHistory = 6;

// A track goes on from a single ray only with a full window behind it: the
// point's depth along the ray is the prediction's, and a quadratic through
// three points extrapolates its noise centimetres within a few frames.
constexpr int kMinSamplesForSingleRay = 4;

// Two tracks whose points come closer than this share of the prediction
// gate are one marker seen twice (two markers' centres are at least a
// diameter apart, and the gate is under half their spacing).
constexpr double kDuplicateShareOfGate = 0.5;

// Position, velocity and acceleration of a track at `time_s`.
struct MotionFit {
  double time_s = 0.0;
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d velocity_m_per_s = Eigen::Vector3d::Zero();
  Eigen::Vector3d acceleration_m_per_s2 = Eigen::Vector3d::Zero();

  Eigen::Vector3d PositionAt(double t) const {
    const double dt = t - time_s;
    return position_m + dt * velocity_m_per_s + (0.5 * dt * dt) * acceleration_m_per_s2;
  }
  Eigen::Vector3d VelocityAt(double t) const {
    return velocity_m_per_s + (t - time_s) * acceleration_m_per_s2;
  }
};

struct Track {
  std::int64_t id = -1;  // given when first output
  // Ring buffer of the newest samples; `newest` indexes the latest.
  std::array<Eigen::Vector3d, kHistory> positions_m;
  std::array<double, kHistory> times_s{};
  int samples = 0;  // ever, so min(samples, kHistory) are held
  int newest = -1;
  int single_ray_frames = 0;  // consecutive, up to now
  MotionFit fit;

  // This frame.
  Eigen::Vector3d predicted_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d predicted_velocity_m_per_s = Eigen::Vector3d::Zero();
  std::array<int, kMaxCameras> ray_of_camera{};
  int assigned_rays = 0;
  int reserved_ray = -1;  // its single ray, kept from free correspondence
  bool has_point = false;
  bool single_ray = false;
  bool from_prediction = false;  // the point's rays were gated at the prediction
  bool ended = false;
  bool is_new = false;     // its first point is output this frame
  bool confirmed = false;  // output at all (see TrackerOptions::confirm_two_ray_tracks)
  TriangulatedPoint point;

  void Add(const Eigen::Vector3d& position_m, double time_s) {
    newest = (newest + 1) % kHistory;
    positions_m[static_cast<std::size_t>(newest)] = position_m;
    times_s[static_cast<std::size_t>(newest)] = time_s;
    ++samples;
    Refit();
  }

  // Least-squares constant-acceleration fit over the held samples (constant
  // velocity with two, none with one), at the newest sample's time. Falls
  // back to a lower order when the times do not support the higher one.
  void Refit() {
    const int held = std::min(samples, kHistory);
    const double t0 = times_s[static_cast<std::size_t>(newest)];
    fit = {};
    fit.time_s = t0;
    fit.position_m = positions_m[static_cast<std::size_t>(newest)];
    if (held < 2) return;
    // Times as fractions of the window (u in [-1, 0]): the normal matrix is
    // then unitless and its conditioning test means the same at any rate.
    const double span =
        std::abs(times_s[static_cast<std::size_t>((newest - held + 1 + kHistory) % kHistory)] - t0);
    if (!(span > 0.0) || !std::isfinite(span)) return;
    std::array<double, kHistory> u{};
    std::array<Eigen::Vector3d, kHistory> p;
    for (int i = 0; i < held; ++i) {
      const auto s = static_cast<std::size_t>((newest - i + kHistory) % kHistory);
      u[static_cast<std::size_t>(i)] = (times_s[s] - t0) / span;
      p[static_cast<std::size_t>(i)] = positions_m[s];
    }
    Eigen::Matrix3d coefficients;  // rows: position, velocity, acceleration (scaled)
    if (held >= 3 && FitPolynomial<3>(u, p, held, coefficients)) {
      fit.acceleration_m_per_s2 = coefficients.row(2).transpose() / (span * span);
    } else if (!FitPolynomial<2>(u, p, held, coefficients)) {
      return;
    }
    fit.position_m = coefficients.row(0).transpose();
    fit.velocity_m_per_s = coefficients.row(1).transpose() / span;
  }

  // Rows 0..K-1 of `coefficients`: c0 + c1 u + c2 u^2 / 2 fitted to the
  // points, per axis. False when the times leave the fit undetermined.
  template <int K>
  static bool FitPolynomial(const std::array<double, kHistory>& u,
                            const std::array<Eigen::Vector3d, kHistory>& p, int n,
                            Eigen::Matrix3d& coefficients) {
    Eigen::Matrix<double, K, K> normal = Eigen::Matrix<double, K, K>::Zero();
    Eigen::Matrix<double, K, 3> rhs = Eigen::Matrix<double, K, 3>::Zero();
    for (int i = 0; i < n; ++i) {
      const double ui = u[static_cast<std::size_t>(i)];
      Eigen::Matrix<double, K, 1> basis;
      basis(0) = 1.0;
      basis(1) = ui;
      if constexpr (K == 3) basis(2) = 0.5 * ui * ui;
      normal.noalias() += basis * basis.transpose();
      rhs.noalias() += basis * p[static_cast<std::size_t>(i)].transpose();
    }
    const Eigen::LDLT<Eigen::Matrix<double, K, K>> ldlt(normal);
    if (ldlt.info() != Eigen::Success || !(ldlt.vectorD().minCoeff() > 1e-9)) return false;
    const Eigen::Matrix<double, K, 3> solution = ldlt.solve(rhs);
    if (!solution.allFinite()) return false;
    coefficients.topRows<K>() = solution;
    return true;
  }
};

struct RayTrackPair {
  double distance2_m2 = 0.0;
  int track = 0;
  int ray = 0;
};

}  // namespace

Status ValidateTrackerOptions(const TrackerOptions& options) {
  MOCAP_RETURN_IF_ERROR(ValidateTriangulationOptions(options.triangulation)
                            .WithContext("tracker options: triangulation"));
  if (!std::isfinite(options.prediction_gate_m) || !(options.prediction_gate_m > 0.0)) {
    return InvalidArgumentError("tracker options: prediction_gate_m must be finite and > 0, got " +
                                std::to_string(options.prediction_gate_m));
  }
  if (options.max_single_ray_frames < 0) {
    return InvalidArgumentError("tracker options: max_single_ray_frames must be >= 0, got " +
                                std::to_string(options.max_single_ray_frames));
  }
  if (!std::isfinite(options.max_speed_m_per_s) || !(options.max_speed_m_per_s > 0.0)) {
    return InvalidArgumentError("tracker options: max_speed_m_per_s must be finite and > 0, got " +
                                std::to_string(options.max_speed_m_per_s));
  }
  return Status::Ok();
}

struct MarkerTracker::Impl {
  Impl(RigRays rig_rays_in, const TrackerOptions& options_in)
      : rig_rays(std::move(rig_rays_in)), options(options_in) {}

  void Process(const calib::BlobFrame& frame, double time_s, std::vector<TrackedPoint>& out);

  void Predict(double time_s);
  void AssignRays();
  // The steps of AssignRays.
  void SortRaysByCamera();
  std::array<bool, kMaxCameras> CamerasOfOneOrigin() const;
  void GatherPairs(const std::array<bool, kMaxCameras>& uniform);
  void TakeNearestPairs();
  void TriangulateTracks();
  void MergeDuplicates();
  void ContinueFromCorrespondence(double time_s);
  void ContinueFromSingleRays();
  void Emit(double time_s, std::vector<TrackedPoint>& out);

  // Triangulates `chosen` for track `t` (with its velocity when compensating).
  std::optional<TriangulatedPoint> Triangulate(const Track& t, std::span<const int> chosen) const;
  // The point's position seen from ray `r`'s camera instant for track `t`.
  Eigen::Vector3d SeenBy(const Track& t, const RayObservation& r) const {
    return options.compensate_time_offsets
               ? Eigen::Vector3d(t.predicted_m + t.predicted_velocity_m_per_s * r.time_offset_s)
               : t.predicted_m;
  }
  // Adds the rays of `extra` (same marker) to track `t`'s point, one per
  // camera, and triangulates again; `t`'s rays stay used, `extra`'s are
  // used where they joined.
  void Absorb(Track& t, const TriangulatedPoint& extra);
  // Whether `t` may go on from a single ray this frame.
  bool SingleRayEligible(const Track& t) const {
    return t.confirmed && t.samples >= kMinSamplesForSingleRay &&
           t.single_ray_frames < options.max_single_ray_frames;
  }
  void Take(const TriangulatedPoint& p) {
    for (int i = 0; i < p.ray_count; ++i)
      used[static_cast<std::size_t>(p.rays[static_cast<std::size_t>(i)])] = 1;
  }
  void Release(const TriangulatedPoint& p) {
    for (int i = 0; i < p.ray_count; ++i)
      used[static_cast<std::size_t>(p.rays[static_cast<std::size_t>(i)])] = 0;
  }

  RigRays rig_rays;
  TrackerOptions options;
  TrackerStats stats;
  std::int64_t next_id = 0;
  std::vector<Track> tracks;

  // Per frame, reused.
  std::vector<RayObservation> rays;
  std::vector<std::uint8_t> used;
  std::vector<int> ray_track;         // per ray: the track it was assigned to, or -1
  std::vector<int> by_camera;         // ray indices grouped by camera
  std::vector<double> direction_xyz;  // their directions, x y z per ray
  std::vector<double> image_x;        // their image x (X/Z in the camera)
  std::vector<double> ray_image_x;    // the same by ray index
  std::array<int, kMaxCameras + 1> camera_begin{};
  std::vector<RayTrackPair> pairs;
  std::vector<TriangulatedPoint> found;
  std::vector<std::uint8_t> found_taken;
  CorrespondenceScratch scratch;
};

std::optional<TriangulatedPoint> MarkerTracker::Impl::Triangulate(
    const Track& t, std::span<const int> chosen) const {
  const Eigen::Vector3d* velocity =
      options.compensate_time_offsets && t.samples >= 2 ? &t.predicted_velocity_m_per_s : nullptr;
  return TriangulateRays(rig_rays, rays, chosen, options.triangulation, velocity);
}

void MarkerTracker::Impl::Absorb(Track& t, const TriangulatedPoint& extra) {
  std::array<int, kMaxCameras> chosen;
  int count = 0;
  std::uint32_t mask = 0;
  const std::array<const TriangulatedPoint*, 2> sources{&t.point, &extra};
  for (const TriangulatedPoint* p : sources) {
    for (int i = 0; i < p->ray_count; ++i) {
      const int r = p->rays[static_cast<std::size_t>(i)];
      const std::uint32_t bit = std::uint32_t{1}
                                << static_cast<unsigned>(rays[static_cast<std::size_t>(r)].camera);
      if ((mask & bit) != 0) continue;
      mask |= bit;
      chosen[static_cast<std::size_t>(count++)] = r;
    }
  }
  std::optional<TriangulatedPoint> merged =
      Triangulate(t, std::span<const int>(chosen.data(), static_cast<std::size_t>(count)));
  if (merged && merged->ray_count >= t.point.ray_count) {
    Release(t.point);
    t.point = *merged;
    Take(t.point);
  }
}

void MarkerTracker::Impl::Predict(double time_s) {
  const int num_cameras = rig_rays.num_cameras();
  for (Track& t : tracks) {
    // Going on from single rays, the track's depth along them is its own
    // prediction: constant velocity keeps that from running away.
    MotionFit fit = t.fit;
    if (t.single_ray_frames > 0) fit.acceleration_m_per_s2.setZero();
    t.predicted_m = fit.PositionAt(time_s);
    t.predicted_velocity_m_per_s = fit.VelocityAt(time_s);
    std::fill(t.ray_of_camera.begin(), t.ray_of_camera.begin() + num_cameras, -1);
    t.assigned_rays = 0;
    t.has_point = false;
    t.single_ray = false;
    t.from_prediction = false;
    t.ended = false;
    t.is_new = false;
  }
}

// Each camera's nearest ray within the gate of each track's prediction;
// pairs are taken nearest first, so a ray two tracks want goes to the nearer
// and the other track may still take its next-nearest ray of that camera.
void MarkerTracker::Impl::AssignRays() {
  SortRaysByCamera();
  GatherPairs(CamerasOfOneOrigin());
  TakeNearestPairs();
}

void MarkerTracker::Impl::SortRaysByCamera() {
  // Rays by camera (counting sort), their directions in flat arrays: per
  // camera and track the point as the camera sees it is worked out once,
  // and the inner loop is three multiply-adds and a compare per ray.
  const int num_cameras = rig_rays.num_cameras();
  camera_begin.fill(0);
  for (const RayObservation& r : rays) ++camera_begin[static_cast<std::size_t>(r.camera) + 1];
  for (int c = 0; c < num_cameras; ++c) {
    camera_begin[static_cast<std::size_t>(c) + 1] += camera_begin[static_cast<std::size_t>(c)];
  }
  by_camera.resize(rays.size());
  direction_xyz.resize(3 * rays.size());
  ray_image_x.resize(rays.size());
  {
    std::array<int, kMaxCameras> fill{};
    for (int r = 0; r < static_cast<int>(rays.size()); ++r) {
      const auto c = static_cast<std::size_t>(rays[static_cast<std::size_t>(r)].camera);
      by_camera[static_cast<std::size_t>(camera_begin[c] + fill[c]++)] = r;
    }
  }
  // Within a camera, rays in order of their image x (normalised, X/Z in the
  // camera): a track looks only at those within its gate's reach of its
  // own image x.
  image_x.resize(rays.size());
  for (int c = 0; c < num_cameras; ++c) {
    const Eigen::Matrix3d& cam_from_world = rig_rays.pose(c).cam_from_world_rotation;
    const auto begin = by_camera.begin() + camera_begin[static_cast<std::size_t>(c)];
    const auto end = by_camera.begin() + camera_begin[static_cast<std::size_t>(c) + 1];
    for (auto it = begin; it != end; ++it) {
      const Eigen::Vector3d in_cam =
          cam_from_world * rays[static_cast<std::size_t>(*it)].ray.direction;
      ray_image_x[static_cast<std::size_t>(*it)] = in_cam.x() / in_cam.z();
    }
    std::sort(begin, end, [&](int a, int b) {
      return ray_image_x[static_cast<std::size_t>(a)] < ray_image_x[static_cast<std::size_t>(b)];
    });
  }
  for (std::size_t k = 0; k < by_camera.size(); ++k) {
    const auto r = static_cast<std::size_t>(by_camera[k]);
    const Eigen::Vector3d& d = rays[r].ray.direction;
    direction_xyz[3 * k] = d.x();
    direction_xyz[3 * k + 1] = d.y();
    direction_xyz[3 * k + 2] = d.z();
    image_x[k] = ray_image_x[r];
  }
}

std::array<bool, kMaxCameras> MarkerTracker::Impl::CamerasOfOneOrigin() const {
  const int num_cameras = rig_rays.num_cameras();
  // A camera's rays share its origin and time offset (one view per camera);
  // should they not, each ray is taken on its own.
  std::array<bool, kMaxCameras> uniform{};
  for (int c = 0; c < num_cameras; ++c) {
    const int begin = camera_begin[static_cast<std::size_t>(c)];
    const int end = camera_begin[static_cast<std::size_t>(c) + 1];
    bool same = true;
    for (int k = begin + 1; k < end && same; ++k) {
      const RayObservation& a =
          rays[static_cast<std::size_t>(by_camera[static_cast<std::size_t>(begin)])];
      const RayObservation& b =
          rays[static_cast<std::size_t>(by_camera[static_cast<std::size_t>(k)])];
      same = a.time_offset_s == b.time_offset_s && a.ray.origin_m == b.ray.origin_m;
    }
    uniform[static_cast<std::size_t>(c)] = same;
  }
  return uniform;
}

// Every (ray, track) pair within the gate, the ray in front of the camera.
void MarkerTracker::Impl::GatherPairs(const std::array<bool, kMaxCameras>& uniform) {
  const int num_cameras = rig_rays.num_cameras();
  const double gate2 = options.prediction_gate_m * options.prediction_gate_m;
  pairs.clear();
  for (int t = 0; t < static_cast<int>(tracks.size()); ++t) {
    const Track& track = tracks[static_cast<std::size_t>(t)];
    for (int c = 0; c < num_cameras; ++c) {
      int begin = camera_begin[static_cast<std::size_t>(c)];
      int end = camera_begin[static_cast<std::size_t>(c) + 1];
      if (begin == end) continue;
      const RayObservation& first =
          rays[static_cast<std::size_t>(by_camera[static_cast<std::size_t>(begin)])];
      Eigen::Vector3d v = SeenBy(track, first) - first.ray.origin_m;
      if (uniform[static_cast<std::size_t>(c)]) {
        // A ray within distance g of a point at depth z, image x x_p, has an
        // image x within g sqrt(1 + x_p^2) / (z - 2 g) of x_p (the gradient
        // of X/Z bounded over the segment between them).
        const Eigen::Vector3d in_cam = rig_rays.pose(c).cam_from_world_rotation * v;
        const double gate = options.prediction_gate_m;
        if (in_cam.z() > 2.0 * gate) {
          const double x = in_cam.x() / in_cam.z();
          const double reach = gate * std::sqrt(1.0 + x * x) / (in_cam.z() - 2.0 * gate);
          const auto first_x = image_x.begin() + begin;
          const auto last_x = image_x.begin() + end;
          begin = static_cast<int>(std::lower_bound(first_x, last_x, x - reach) - image_x.begin());
          end = static_cast<int>(
              std::upper_bound(first_x + (begin - camera_begin[static_cast<std::size_t>(c)]),
                               last_x, x + reach) -
              image_x.begin());
        } else if (in_cam.z() < -gate) {
          continue;  // behind the camera: no ray of it passes near
        }
      }
      for (int k = begin; k < end; ++k) {
        if (!uniform[static_cast<std::size_t>(c)]) {
          const RayObservation& ray =
              rays[static_cast<std::size_t>(by_camera[static_cast<std::size_t>(k)])];
          v = SeenBy(track, ray) - ray.ray.origin_m;
        }
        const double* d = &direction_xyz[3 * static_cast<std::size_t>(k)];
        const double along = d[0] * v.x() + d[1] * v.y() + d[2] * v.z();
        // |v|^2 - along^2 cancels to ~1e-15 m^2 at a few metres, far
        // below any gate^2; cheaper than the cross product on this loop.
        const double d2 = v.squaredNorm() - along * along;
        if (d2 <= gate2 && along > 0.0)
          pairs.push_back({d2, t, by_camera[static_cast<std::size_t>(k)]});
      }
    }
  }
}

// Nearest pairs first: a ray goes to one track, a track takes one ray a camera.
void MarkerTracker::Impl::TakeNearestPairs() {
  std::sort(pairs.begin(), pairs.end(), [](const RayTrackPair& a, const RayTrackPair& b) {
    return a.distance2_m2 < b.distance2_m2;
  });
  ray_track.assign(rays.size(), -1);
  for (const RayTrackPair& p : pairs) {
    if (ray_track[static_cast<std::size_t>(p.ray)] >= 0) continue;
    Track& track = tracks[static_cast<std::size_t>(p.track)];
    const int camera = rays[static_cast<std::size_t>(p.ray)].camera;
    if (track.ray_of_camera[static_cast<std::size_t>(camera)] >= 0) continue;
    track.ray_of_camera[static_cast<std::size_t>(camera)] = p.ray;
    ++track.assigned_rays;
    ray_track[static_cast<std::size_t>(p.ray)] = p.track;
  }
}

void MarkerTracker::Impl::TriangulateTracks() {
  const int num_cameras = rig_rays.num_cameras();
  const int min_rays = options.triangulation.min_rays;
  // A point far from its prediction along the rays comes from rays that are
  // nearly parallel there; it is not this track's marker.
  const double max_jump2 = 4.0 * options.prediction_gate_m * options.prediction_gate_m;
  for (Track& t : tracks) {
    t.reserved_ray = -1;
    if (t.assigned_rays < min_rays) {
      // The one ray near a track that may go on from a single ray is kept
      // from free correspondence: paired there with a ray left over from
      // another marker it makes a ghost (the frame set lacking the camera
      // that saw both markers, say), and the track would lose its ray.
      if (t.assigned_rays == 1 && SingleRayEligible(t)) {
        for (int c = 0; c < num_cameras; ++c) {
          const int r = t.ray_of_camera[static_cast<std::size_t>(c)];
          if (r >= 0) {
            t.reserved_ray = r;
            used[static_cast<std::size_t>(r)] = 1;
          }
        }
      }
      continue;
    }
    std::array<int, kMaxCameras> chosen;
    int count = 0;
    for (int c = 0; c < num_cameras; ++c) {
      if (t.ray_of_camera[static_cast<std::size_t>(c)] >= 0) {
        chosen[static_cast<std::size_t>(count++)] = t.ray_of_camera[static_cast<std::size_t>(c)];
      }
    }
    std::optional<TriangulatedPoint> p =
        Triangulate(t, std::span<const int>(chosen.data(), static_cast<std::size_t>(count)));
    if (!p || (p->position_in_world_m - t.predicted_m).squaredNorm() > max_jump2) continue;
    t.point = *p;
    t.has_point = true;
    t.from_prediction = true;
    Take(t.point);
  }
  // Two rays near a prediction may be a crossing of two other markers' rays
  // (whose own tracks were lost): each then also meets a free ray of its own
  // marker in some other camera. A tentative track is dropped when either
  // of its rays has such a partner, a confirmed one when both have: free
  // correspondence then sees the whole chain and pairs the rays the way
  // that explains them all.
  for (Track& t : tracks) {
    if (!t.has_point || t.point.ray_count != 2) continue;
    int ambiguous = 0;
    for (int i = 0; i < 2; ++i) {
      const RayObservation& mine =
          rays[static_cast<std::size_t>(t.point.rays[static_cast<std::size_t>(i)])];
      for (std::size_t k = 0; k < rays.size(); ++k) {
        if (used[k] == 0 && RaysMeet(mine, rays[k], options.triangulation)) {
          ++ambiguous;
          break;
        }
      }
    }
    if (ambiguous == 2 || (ambiguous == 1 && !t.confirmed)) {
      Release(t.point);
      t.has_point = false;
      t.from_prediction = false;
    }
  }
}

// Two live tracks on one marker (a track restarted while the old one went
// on from a single ray, say) split its rays between them: the older keeps
// the marker with the rays of both, the younger ends.
void MarkerTracker::Impl::MergeDuplicates() {
  const double radius = kDuplicateShareOfGate * options.prediction_gate_m;
  const double radius2 = radius * radius;
  for (std::size_t a = 0; a < tracks.size(); ++a) {
    Track& older = tracks[a];
    if (!older.has_point) continue;
    for (std::size_t b = a + 1; b < tracks.size(); ++b) {
      Track& younger = tracks[b];
      if (!younger.has_point ||
          (younger.point.position_in_world_m - older.point.position_in_world_m).squaredNorm() >
              radius2) {
        continue;
      }
      Release(younger.point);
      Absorb(older, younger.point);
      younger.has_point = false;
      younger.ended = true;
    }
  }
}

// Markers of free correspondence continue tracks that found nothing near
// their prediction (nearest pairs first), or start tracks.
void MarkerTracker::Impl::ContinueFromCorrespondence(double time_s) {
  found.clear();
  FindMarkers(rig_rays, rays, used, options.triangulation, found, scratch);
  if (found.empty()) return;
  found_taken.assign(found.size(), 0);
  // Rays of a tracked marker that missed the prediction gate: they join it.
  const double radius = kDuplicateShareOfGate * options.prediction_gate_m;
  for (std::size_t f = 0; f < found.size(); ++f) {
    for (Track& track : tracks) {
      if (!track.has_point ||
          (track.point.position_in_world_m - found[f].position_in_world_m).squaredNorm() >
              radius * radius) {
        continue;
      }
      found_taken[f] = 1;
      Release(found[f]);
      Absorb(track, found[f]);
      break;
    }
  }
  // `ray` of a pair indexes `found` here.
  pairs.clear();
  for (int t = 0; t < static_cast<int>(tracks.size()); ++t) {
    const Track& track = tracks[static_cast<std::size_t>(t)];
    if (track.has_point || track.ended) continue;
    // A track with one point has no velocity: allow for the fastest marker.
    double gate = options.prediction_gate_m;
    if (track.samples < 2) {
      gate = std::max(gate, options.max_speed_m_per_s * std::abs(time_s - track.fit.time_s));
    }
    for (int f = 0; f < static_cast<int>(found.size()); ++f) {
      const double d2 = (found[static_cast<std::size_t>(f)].position_in_world_m - track.predicted_m)
                            .squaredNorm();
      if (d2 <= gate * gate) pairs.push_back({d2, t, f});
    }
  }
  std::sort(pairs.begin(), pairs.end(), [](const RayTrackPair& a, const RayTrackPair& b) {
    return a.distance2_m2 < b.distance2_m2;
  });
  for (const RayTrackPair& p : pairs) {
    Track& track = tracks[static_cast<std::size_t>(p.track)];
    if (track.has_point || found_taken[static_cast<std::size_t>(p.ray)] != 0) continue;
    found_taken[static_cast<std::size_t>(p.ray)] = 1;
    const TriangulatedPoint& marker = found[static_cast<std::size_t>(p.ray)];
    track.point = marker;
    // Free correspondence knows no velocity; with the track's, rays of
    // free-running cameras meet better.
    if (options.compensate_time_offsets && track.samples >= 2) {
      std::optional<TriangulatedPoint> again = Triangulate(
          track,
          std::span<const int>(marker.rays.data(), static_cast<std::size_t>(marker.ray_count)));
      if (again && again->ray_count == marker.ray_count) track.point = *again;
    }
    track.has_point = true;
  }
  for (std::size_t f = 0; f < found.size(); ++f) {
    if (found_taken[f] != 0) continue;
    Track& t = tracks.emplace_back();
    t.point = found[f];
    t.has_point = true;
    t.confirmed = !options.confirm_two_ray_tracks || t.point.ray_count > 2;
  }
}

// Tracks still without a point go on from the free ray passing nearest
// their prediction, for a few frames.
void MarkerTracker::Impl::ContinueFromSingleRays() {
  if (options.max_single_ray_frames == 0) return;
  const double radius = kDuplicateShareOfGate * options.prediction_gate_m;
  for (Track& t : tracks) {
    if (t.reserved_ray >= 0) used[static_cast<std::size_t>(t.reserved_ray)] = 0;
    if (t.has_point || t.ended || !SingleRayEligible(t)) continue;
    int best = -1;
    double best2 = options.prediction_gate_m * options.prediction_gate_m;
    Eigen::Vector3d best_point = Eigen::Vector3d::Zero();
    for (int r = 0; r < static_cast<int>(rays.size()); ++r) {
      if (used[static_cast<std::size_t>(r)] != 0) continue;
      const RayObservation& ray = rays[static_cast<std::size_t>(r)];
      // The ray moved back to the set's instant, as triangulation does.
      const Eigen::Vector3d shift = SeenBy(t, ray) - t.predicted_m;
      const Eigen::Vector3d origin = ray.ray.origin_m - shift;
      const Eigen::Vector3d v = t.predicted_m - origin;
      const double along = v.dot(ray.ray.direction);
      if (!(along > 0.0)) continue;
      const Eigen::Vector3d nearest = origin + along * ray.ray.direction;
      const double d2 = (t.predicted_m - nearest).squaredNorm();
      if (d2 <= best2) {
        best2 = d2;
        best = r;
        best_point = nearest;
      }
    }
    if (best < 0) continue;
    // Another track's marker there: this one is that marker seen again.
    bool taken = false;
    for (const Track& other : tracks) {
      if (&other != &t && other.has_point &&
          (other.point.position_in_world_m - best_point).squaredNorm() < radius * radius) {
        taken = true;
        break;
      }
    }
    if (taken) continue;
    TriangulatedPoint p;
    p.position_in_world_m = best_point;
    p.ray_count = 1;
    p.rays[0] = best;
    p.camera_mask = std::uint32_t{1}
                    << static_cast<unsigned>(rays[static_cast<std::size_t>(best)].camera);
    t.point = p;
    t.has_point = true;
    t.single_ray = true;
    used[static_cast<std::size_t>(best)] = 1;
  }
}

void MarkerTracker::Impl::Emit(double time_s, std::vector<TrackedPoint>& out) {
  for (Track& t : tracks) {
    if (!t.has_point) {
      t.ended = true;
      if (t.confirmed) ++stats.tracks_ended;
      continue;
    }
    // A tentative track is confirmed by a point found at its prediction
    // from its velocity (its third point): two chance crossings in a row
    // may lie within the reach of a fast marker, three seldom keep pace.
    if (!t.confirmed && t.samples >= 2 && t.from_prediction) t.confirmed = true;
    t.single_ray_frames = t.single_ray ? t.single_ray_frames + 1 : 0;
    t.Add(t.point.position_in_world_m, time_s);
    if (!t.confirmed) continue;
    t.is_new = t.id < 0;
    if (t.is_new) {
      t.id = next_id++;
      ++stats.tracks_started;
    }
    TrackedPoint& p = out.emplace_back();
    p.track_id = t.id;
    p.position_in_world_m = t.point.position_in_world_m;
    p.velocity_m_per_s = t.fit.velocity_m_per_s;
    p.residual_m = t.single_ray ? 0.0 : t.point.residual_m;
    p.ray_count = t.point.ray_count;
    p.camera_mask = t.point.camera_mask;
    p.source = t.single_ray ? SampleSource::kSingleRay : SampleSource::kMeasured;
    p.new_track = t.is_new;
    if (t.single_ray) ++stats.single_ray_points;
  }
  tracks.erase(std::remove_if(tracks.begin(), tracks.end(), [](const Track& t) { return t.ended; }),
               tracks.end());
}

void MarkerTracker::Impl::Process(const calib::BlobFrame& frame, double time_s,
                                  std::vector<TrackedPoint>& out) {
  out.clear();
  ++stats.frames;
  stats.blobs_not_undistorted += rig_rays.Cast(frame, rays);
  stats.rays += static_cast<std::int64_t>(rays.size());
  used.assign(rays.size(), 0);
  if (!std::isfinite(time_s)) {
    // No instant to predict at: every track is lost, nothing is started.
    for (Track& t : tracks) t.has_point = false;
    Emit(time_s, out);
    stats.rays_unused += static_cast<std::int64_t>(rays.size());
    return;
  }
  Predict(time_s);
  AssignRays();
  TriangulateTracks();
  MergeDuplicates();
  ContinueFromCorrespondence(time_s);
  ContinueFromSingleRays();
  Emit(time_s, out);
  stats.points += static_cast<std::int64_t>(out.size());
  stats.rays_unused += std::count(used.begin(), used.end(), std::uint8_t{0});
}

Result<MarkerTracker> MarkerTracker::Create(const calib::Rig& rig, const TrackerOptions& options) {
  MOCAP_RETURN_IF_ERROR(ValidateTrackerOptions(options));
  MOCAP_ASSIGN_OR_RETURN(RigRays rig_rays, RigRays::Create(rig));
  return MarkerTracker(std::make_unique<Impl>(std::move(rig_rays), options));
}

MarkerTracker::MarkerTracker(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
MarkerTracker::MarkerTracker(MarkerTracker&&) noexcept = default;
MarkerTracker& MarkerTracker::operator=(MarkerTracker&&) noexcept = default;
MarkerTracker::~MarkerTracker() = default;

void MarkerTracker::Process(const calib::BlobFrame& frame, double time_s,
                            std::vector<TrackedPoint>& out) {
  impl_->Process(frame, time_s, out);
}

const TrackerStats& MarkerTracker::stats() const { return impl_->stats; }
const RigRays& MarkerTracker::rig_rays() const { return impl_->rig_rays; }

}  // namespace mocap::reconstruct
