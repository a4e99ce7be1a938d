#include "mocap/reconstruct/rigid_body_take.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "mocap/core/file_io.h"
#include "mocap/reconstruct/gap_filling.h"
#include "rigid_body_internal.h"
#include "take_checks.h"

namespace mocap::reconstruct {
namespace {

constexpr double kSeenWithinM = 0.005;  // a point this close to a true marker saw it
constexpr double kWrongPoseM = 0.010;
constexpr double kRadToDeg = 180.0 / M_PI;
constexpr double kAxisM = 0.1;
constexpr std::int64_t kMaxPoseRows = 10'000'000;  // rows x bodies: about 2 GB of poses

std::vector<std::string> BodyMarkerNames(const RigidBodySet& bodies) {
  std::vector<std::string> names;
  for (const RigidBodyDefinition& body : bodies.bodies) {
    for (std::size_t k = 0; k < body.markers_in_body_m.size(); ++k) {
      names.push_back(fmt::format("{}-{}", body.name, k));
    }
  }
  return names;
}

void AppendPose(std::string& out, const RigidTransform& t) {
  const Eigen::Vector3d& p = t.translation_m();
  const Eigen::Quaterniond& q = t.rotation();
  fmt::format_to(std::back_inserter(out), "{:.6f},{:.6f},{:.6f},{:.7f},{:.7f},{:.7f},{:.7f}", p.x(),
                 p.y(), p.z(), q.w(), q.x(), q.y(), q.z());
}

}  // namespace

std::string RigidBodyTake::Report() const {
  std::string out;
  const std::size_t n = bodies.bodies.size();
  for (std::size_t b = 0; b < n; ++b) {
    std::int64_t tracked = 0, two = 0, predicted = 0;
    for (int f = 0; f < num_frames; ++f) {
      const RigidBodyState s = poses[static_cast<std::size_t>(f) * n + b].state;
      tracked += s == RigidBodyState::kTracked;
      two += s == RigidBodyState::kTwoMarkers;
      predicted += s == RigidBodyState::kPredicted;
    }
    out +=
        fmt::format("  {}: tracked {:.1f}% of {} frames, two markers {}, predicted {}, lost {}\n",
                    bodies.bodies[b].name, num_frames > 0 ? 100.0 * tracked / num_frames : 0.0,
                    num_frames, two, predicted, num_frames - tracked - two - predicted);
  }
  out += fmt::format("  identifications {}, losses {}, refused fits {}", stats.identifications,
                     stats.losses, stats.refused_fits);
  return out;
}

Result<RigidBodyTake> TrackRigidBodiesInTake(const calib::Rig& rig, RigidBodySet bodies,
                                             std::span<const calib::BlobFrame> frames,
                                             std::span<const double> times_s, double frame_rate_hz,
                                             const RigidBodyTakeOptions& options,
                                             const RigidBodyObserver& observer) {
  MOCAP_RETURN_IF_ERROR(internal::CheckTake(rig, frames, times_s, frame_rate_hz));
  // A row per frame of the range, a pose per body in each.
  const std::int64_t span = frames.back().frame - frames.front().frame + 1;
  if (span * static_cast<std::int64_t>(std::max<std::size_t>(1, bodies.bodies.size())) >
      kMaxPoseRows) {
    return InvalidArgumentError(
        fmt::format("rigid bodies: frame sets {} to {} with {} bodies: too long a range",
                    frames.front().frame, frames.back().frame, bodies.bodies.size()));
  }
  MOCAP_ASSIGN_OR_RETURN(MarkerTracker markers, MarkerTracker::Create(rig, options.tracker));
  MOCAP_ASSIGN_OR_RETURN(RigidBodyTracker tracker,
                         RigidBodyTracker::Create(bodies, options.bodies));
  RigidBodyTake take;
  take.bodies = std::move(bodies);
  take.frame_rate_hz = frame_rate_hz;
  const std::int64_t first = frames.front().frame;
  take.num_frames = static_cast<int>(frames.back().frame - first + 1);
  const std::size_t n = take.bodies.bodies.size();
  take.poses.assign(static_cast<std::size_t>(take.num_frames) * n, RigidBodyPose{});
  take.markers =
      MakeEmptyTrajectories(BodyMarkerNames(take.bodies), frame_rate_hz, take.num_frames);
  std::vector<int> first_column(n, 0);
  for (std::size_t b = 1; b < n; ++b) {
    first_column[b] =
        first_column[b - 1] + static_cast<int>(take.bodies.bodies[b - 1].markers_in_body_m.size());
  }
  std::vector<TrackedPoint> points;
  std::vector<RigidBodyPose> poses;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    const int row = static_cast<int>(frames[i].frame - first);
    markers.Process(frames[i], times_s[i], points);
    tracker.Process(points, {}, times_s[i], poses);
    for (std::size_t b = 0; b < n; ++b) {
      for (std::size_t k = 0; k < poses[b].point_of_marker.size(); ++k) {
        const int p = poses[b].point_of_marker[k];
        if (p >= 0) {
          take.markers.At(row, first_column[b] + static_cast<int>(k)) =
              points[static_cast<std::size_t>(p)].position_in_world_m;
        }
      }
      take.poses[static_cast<std::size_t>(row) * n + b] = poses[b];
    }
    if (observer) observer(row, times_s[i], points, poses);
  }
  take.stats = tracker.stats();
  if (options.lowpass_cutoff_hz > 0.0) {
    MOCAP_RETURN_IF_ERROR(SmoothRigidBodyPoses(take, options.lowpass_cutoff_hz));
  }
  return take;
}

// Each body's fitted frame as four points (its origin and 0.1 m along each
// axis) low-passed like markers, and the pose fitted back to them.
Status SmoothRigidBodyPoses(RigidBodyTake& take, double cutoff_hz) {
  const std::size_t n = take.bodies.bodies.size();
  const std::vector<Eigen::Vector3d> axes = {
      {0, 0, 0}, {kAxisM, 0, 0}, {0, kAxisM, 0}, {0, 0, kAxisM}};
  for (std::size_t b = 0; b < n; ++b) {
    MarkerTrajectories frame =
        MakeEmptyTrajectories({"o", "x", "y", "z"}, take.frame_rate_hz, take.num_frames);
    for (int f = 0; f < take.num_frames; ++f) {
      const RigidBodyPose& pose = take.poses[static_cast<std::size_t>(f) * n + b];
      if (pose.state != RigidBodyState::kTracked && pose.state != RigidBodyState::kTwoMarkers) {
        continue;
      }
      for (int k = 0; k < 4; ++k) frame.At(f, k) = pose.world_from_body_raw * axes[k];
    }
    MOCAP_RETURN_IF_ERROR(LowPassFilter(frame, cutoff_hz));
    std::vector<Eigen::Vector3d> smoothed(4);
    for (int f = 0; f < take.num_frames; ++f) {
      if (!frame.Present(f, 0)) continue;
      for (int k = 0; k < 4; ++k) smoothed[k] = frame.At(f, k);
      RigidTransform fit;
      internal::FitRms(axes, smoothed, &fit);
      take.poses[static_cast<std::size_t>(f) * n + b].world_from_body = fit;
    }
  }
  return Status::Ok();
}

std::string FormatRigidBodyPosesCsv(const RigidBodyTake& take) {
  std::string out =
      "frame,time_s,body,state,x_m,y_m,z_m,qw,qx,qy,qz,residual_mm,markers,"
      "raw_x_m,raw_y_m,raw_z_m,raw_qw,raw_qx,raw_qy,raw_qz\n";
  const std::size_t n = take.bodies.bodies.size();
  for (int f = 0; f < take.num_frames; ++f) {
    for (std::size_t b = 0; b < n; ++b) {
      const RigidBodyPose& pose = take.poses[static_cast<std::size_t>(f) * n + b];
      fmt::format_to(std::back_inserter(out), "{},{:.6f},{},{},", f + 1, take.markers.TimeS(f),
                     take.bodies.bodies[b].name, RigidBodyStateName(pose.state));
      if (pose.state == RigidBodyState::kLost) {
        out += ",,,,,,,,0,,,,,,,\n";
        continue;
      }
      AppendPose(out, pose.world_from_body);
      fmt::format_to(std::back_inserter(out), ",{:.4f},{},", pose.residual_m * 1e3,
                     pose.markers_used);
      if (pose.state == RigidBodyState::kPredicted) {
        out += ",,,,,,\n";
        continue;
      }
      AppendPose(out, pose.world_from_body_raw);
      out += '\n';
    }
  }
  return out;
}

Status WriteRigidBodyPosesCsv(const std::filesystem::path& path, const RigidBodyTake& take) {
  return WriteFileAtomically(path, FormatRigidBodyPosesCsv(take));
}

Result<MarkerTrajectories> AppendMarkers(const MarkerTrajectories& a, const MarkerTrajectories& b) {
  if (a.num_frames != b.num_frames || std::abs(a.frame_rate_hz - b.frame_rate_hz) > 1e-9) {
    return InvalidArgumentError("markers to append differ in frame count or rate");
  }
  std::vector<std::string> names = a.marker_names;
  for (const std::string& name : b.marker_names) {
    if (a.FindMarker(name) >= 0) {
      return InvalidArgumentError("marker '" + name + "' is both a rigid body's and the set's");
    }
    names.push_back(name);
  }
  MarkerTrajectories out = MakeEmptyTrajectories(names, a.frame_rate_hz, a.num_frames);
  out.first_frame_number = a.first_frame_number;
  out.first_time_s = a.first_time_s;
  out.up_axis = a.up_axis;
  for (int f = 0; f < a.num_frames; ++f) {
    for (int m = 0; m < a.num_markers(); ++m) out.At(f, m) = a.At(f, m);
    for (int m = 0; m < b.num_markers(); ++m) out.At(f, a.num_markers() + m) = b.At(f, m);
  }
  return out;
}

RigidBodyEvaluator::RigidBodyEvaluator(RigidBodySet bodies)
    : bodies_(std::move(bodies)), sums_(bodies_.bodies.size()) {}

std::vector<int> RigidBodyEvaluator::MarkersSeen(
    std::span<const TrackedPoint> points,
    std::span<const std::optional<RigidTransform>> truth) const {
  std::vector<int> seen(sums_.size(), 0);
  for (std::size_t b = 0; b < sums_.size() && b < truth.size(); ++b) {
    if (!truth[b]) continue;
    for (const Eigen::Vector3d& marker : bodies_.bodies[b].markers_in_body_m) {
      const Eigen::Vector3d at = (*truth[b]) * marker;
      for (const TrackedPoint& p : points) {
        if ((p.position_in_world_m - at).norm() < kSeenWithinM) {
          ++seen[b];
          break;
        }
      }
    }
  }
  return seen;
}

void RigidBodyEvaluator::Add(std::span<const int> markers_seen,
                             std::span<const RigidBodyPose> poses,
                             std::span<const std::optional<RigidTransform>> truth) {
  for (std::size_t b = 0; b < sums_.size() && b < poses.size() && b < truth.size(); ++b) {
    if (!truth[b]) continue;
    Sums& s = sums_[b];
    ++s.counts.frames;
    const RigidBodyPose& pose = poses[b];
    if (b < markers_seen.size() && markers_seen[b] >= 3) {
      ++s.counts.frames_seen;
      s.counts.frames_seen_tracked += pose.state == RigidBodyState::kTracked;
    }
    if (pose.state == RigidBodyState::kLost) continue;
    const double error = (pose.world_from_body.translation_m() - truth[b]->translation_m()).norm();
    if (error > kWrongPoseM) {
      ++s.counts.wrong_poses;
      for (std::size_t o = 0; o < truth.size(); ++o) {
        if (o != b && truth[o] &&
            (pose.world_from_body.translation_m() - truth[o]->translation_m()).norm() <
                kWrongPoseM) {
          ++s.counts.identity_swaps;
        }
      }
    }
    if (pose.state != RigidBodyState::kTracked) continue;
    s.position_sq += error * error;
    s.angle_sq += std::pow(RotationDistanceRad(pose.world_from_body, *truth[b]), 2);
    s.raw_position_sq +=
        (pose.world_from_body_raw.translation_m() - truth[b]->translation_m()).squaredNorm();
    s.raw_angle_sq += std::pow(RotationDistanceRad(pose.world_from_body_raw, *truth[b]), 2);
    ++s.n;
  }
}

RigidBodyAccuracy RigidBodyEvaluator::Finish(const Sums& s) {
  RigidBodyAccuracy a = s.counts;
  const double n = static_cast<double>(std::max<std::int64_t>(1, s.n));
  a.position_rms_m = std::sqrt(s.position_sq / n);
  a.orientation_rms_deg = std::sqrt(s.angle_sq / n) * kRadToDeg;
  a.raw_position_rms_m = std::sqrt(s.raw_position_sq / n);
  a.raw_orientation_rms_deg = std::sqrt(s.raw_angle_sq / n) * kRadToDeg;
  return a;
}

RigidBodyAccuracy RigidBodyEvaluator::Body(int body) const {
  return Finish(sums_.at(static_cast<std::size_t>(body)));
}

RigidBodyAccuracy RigidBodyEvaluator::Overall() const {
  Sums all;
  for (const Sums& s : sums_) {
    all.counts.frames += s.counts.frames;
    all.counts.frames_seen += s.counts.frames_seen;
    all.counts.frames_seen_tracked += s.counts.frames_seen_tracked;
    all.counts.identity_swaps += s.counts.identity_swaps;
    all.counts.wrong_poses += s.counts.wrong_poses;
    all.position_sq += s.position_sq;
    all.angle_sq += s.angle_sq;
    all.raw_position_sq += s.raw_position_sq;
    all.raw_angle_sq += s.raw_angle_sq;
    all.n += s.n;
  }
  return Finish(all);
}

std::string RigidBodyAccuracy::Report() const {
  return fmt::format(
      "position RMS {:.3f} mm (raw fit {:.3f} mm), orientation RMS {:.4f} deg (raw {:.4f} deg), "
      "tracked in {:.2f}% of {} frames with 3+ markers seen, identity swaps {}, poses off by "
      "> 10 mm {}",
      position_rms_m * 1e3, raw_position_rms_m * 1e3, orientation_rms_deg, raw_orientation_rms_deg,
      100.0 * TrackedShare(), frames_seen, identity_swaps, wrong_poses);
}

}  // namespace mocap::reconstruct
