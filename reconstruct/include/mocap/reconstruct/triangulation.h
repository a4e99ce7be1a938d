// Rays from detections, triangulation of one marker from its rays, and
// multi-view correspondence for many markers at once.
//
// Correspondence (FindMarkers) works on ray distances in 3-D, in stages:
//  - edges: pairs of free rays of two cameras passing within the gate of
//    each other, at a useful angle, in front of both cameras;
//  - candidates: each edge gathers every other camera's ray nearest its
//    crossing within the gate; kept with three rays or more and refined on
//    their pixels;
//  - the frame's noise (median pixel error of candidate rays) sets an
//    outlier bound: a ray beyond it is dropped (an occluder's ray through a
//    hidden marker), and a ray clearly out of line leaves a candidate when
//    another candidate having it passes nearer;
//  - candidates are taken best first: those reprojecting within what the
//    noise allows, then more rays, then lower residual; composites (every
//    ray shared with another candidate: a crossing of markers) last. A ray
//    joins at most one marker; a candidate that lost rays competes again
//    with the rest;
//  - a ray gathered by an accepted marker but left free joins the marker
//    it passes nearest;
//  - with min_rays 2, two-ray markers among what is left: ghosts (chance
//    crossings of rays of different markers) are suppressed by taking a
//    pair only when neither ray has another free partner (or as the two
//    ends of a chain of three pairs) and neither was gathered by a marker.
//    Two lone rays that cross (their markers' other views missing, as with
//    a camera dropped from the set) still look like a two-ray marker.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include "mocap/calib/geometry.h"
#include "mocap/calib/observations.h"
#include "mocap/calib/rig.h"
#include "mocap/core/status.h"

namespace mocap::reconstruct {

inline constexpr int kMaxCameras = 32;  // rays of one marker: one per camera

// One detected blob as a world ray.
struct RayObservation {
  int camera = 0;  // index into the rig
  int blob = 0;    // index into that camera's blob list of the frame set
  Eigen::Vector2d pixel_px = Eigen::Vector2d::Zero();  // as detected (distorted)
  calib::WorldRay ray;
  // The camera's exposure minus the frame set's instant, seconds (the skew of
  // free-running cameras; 0 with hardware sync).
  double time_offset_s = 0.0;
};

// The rig prepared for casting rays: camera centres and world_from_cam.
class RigRays {
 public:
  // Fails for an invalid rig or one with more than kMaxCameras cameras.
  static Result<RigRays> Create(const calib::Rig& rig);

  const calib::Rig& rig() const { return rig_; }
  int num_cameras() const { return static_cast<int>(rig_.cameras.size()); }

  // Replaces `out` with one ray per blob of `frame` (camera indices into the
  // rig; views with a camera outside the rig are skipped). Blobs that do not
  // undistort (outside the lens model) are skipped; returns how many were.
  // Does not allocate once `out` has grown to the frame's size.
  int Cast(const calib::BlobFrame& frame, std::vector<RayObservation>& out) const;

  // Per camera, what casting and refinement use on every ray: the pose as
  // matrices (a quaternion would be turned into one per use) and the centre.
  struct CameraPose {
    Eigen::Matrix3d cam_from_world_rotation = Eigen::Matrix3d::Identity();
    Eigen::Vector3d cam_from_world_translation_m = Eigen::Vector3d::Zero();
    Eigen::Matrix3d world_from_cam_rotation = Eigen::Matrix3d::Identity();
    Eigen::Vector3d centre_in_world_m = Eigen::Vector3d::Zero();
  };
  // `camera` in [0, num_cameras()).
  const CameraPose& pose(int camera) const { return poses_[static_cast<std::size_t>(camera)]; }

 private:
  calib::Rig rig_;
  std::vector<CameraPose> poses_;
};

struct TriangulationOptions {
  // A ray belongs to a marker when it passes within this distance, metres
  // (the residual gate; vendors default to 6-10 mm).
  double ray_gate_m = 0.008;
  int min_rays = 2;  // rays needed for a marker, >= 2
  // Gauss-Newton steps on the reprojection error after the linear estimate.
  int refine_iterations = 3;
  // Two rays closer to parallel than this do not start a candidate, degrees.
  double min_ray_angle_deg = 1.0;
  // Two-ray candidates are ghosts unless each of their rays has no other
  // free partner within the gate (see above). false accepts every two-ray
  // candidate left once rays are taken by better ones, lowest residual first.
  bool suppress_ghosts = true;
};
// InvalidArgument naming the field.
Status ValidateTriangulationOptions(const TriangulationOptions& options);

struct TriangulatedPoint {
  Eigen::Vector3d position_in_world_m = Eigen::Vector3d::Zero();
  double residual_m = 0.0;           // RMS distance of its rays from the point
  double reprojection_rms_px = 0.0;  // RMS pixel error of its rays
  int ray_count = 0;
  std::uint32_t camera_mask = 0;        // bit i: camera i contributed
  std::array<int, kMaxCameras> rays{};  // [0, ray_count): indices into the ray list
};

// Triangulates the rays `chosen` (indices into `rays`, at most one per
// camera): linear least squares, then Gauss-Newton on pixel error. Rays
// outside the gate are dropped worst first while at least min_rays remain.
// With `velocity_m_per_s`, each ray is moved back by velocity x its
// time_offset_s, so rays of free-running cameras meet at the set's instant.
// nullopt when fewer than min_rays rays agree.
std::optional<TriangulatedPoint> TriangulateRays(const RigRays& rig,
                                                 std::span<const RayObservation> rays,
                                                 std::span<const int> chosen,
                                                 const TriangulationOptions& options,
                                                 const Eigen::Vector3d* velocity_m_per_s = nullptr);

// The pair test of correspondence: rays of two different cameras that pass
// within ray_gate_m of each other, at least min_ray_angle_deg apart, with
// the closest approach in front of both cameras.
bool RaysMeet(const RayObservation& a, const RayObservation& b,
              const TriangulationOptions& options);

// Finds markers among the rays not yet `used` (one flag per ray; rays taken
// are set), appending them to `out`. Scratch storage in `scratch` is reused
// between calls (its layout: internal/correspondence_scratch.h).
struct CorrespondenceScratch;
void FindMarkers(const RigRays& rig, std::span<const RayObservation> rays,
                 std::span<std::uint8_t> used, const TriangulationOptions& options,
                 std::vector<TriangulatedPoint>& out, CorrespondenceScratch& scratch);

}  // namespace mocap::reconstruct
