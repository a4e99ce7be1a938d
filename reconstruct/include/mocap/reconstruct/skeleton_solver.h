// Skeleton solving: the marker set's skeleton posed in every frame to fit
// the labelled markers (inverse kinematics, as OpenSim and the vendors'
// solvers do): root position and orientation plus a rotation per joint,
// minimising the squared distances between the model's markers (segment
// frames times the marker offsets) and the measured ones, each frame started
// from the previous solution. Segments lengths are the marker set's (the
// subject's); joints with no marker below them keep the base pose. The
// result is a Motion on the set's skeleton (root = the pelvis), written as
// HTR and read by the analysis core like any other motion file.
//
// Model: parent_from_segment = T(base translation) * R(base rotation) *
// R(joint), so joints only rotate; the root (world_from_root) is free in six
// degrees of freedom. Segments with no marker on them or below them, and end
// sites, keep the base pose (and are present). Each frame is a
// Levenberg-Marquardt fit with analytic Jacobians (rotation increments in
// the exponential map: no gimbal lock) of
//   sum over used markers of  w * rho(|world_from_segment * offset - measured|^2)
//   + sum over rotations (joints and root) of
//       smoothness_m_per_rad^2 * |log(R_previous^-1 * R)|^2
// with rho a Cauchy loss of scale outlier_distance_m / 2 (least squares for
// errors well inside it; an outlier's pull fades with distance). Warm
// started from the previous frame; the first frame, and the first after a
// missing one, start from a global initialisation (root by Kabsch from its
// markers, then each joint turned about its centre onto its markers).
//
// What markers cannot tell (a joint with no marker of its own between two
// marked segments, e.g. the neck's turn about the neck-to-head axis, or a
// collar's rotation about its own bone when its one marker is missing) is
// settled by the smoothness term alone, which shares such a rotation's
// change evenly between the joints involved: the child's orientation in
// the world is right, the split between the two joint angles is a guess.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "mocap/core/motion.h"
#include "mocap/core/status.h"
#include "mocap/core/termination.h"
#include "mocap/reconstruct/marker_set.h"
#include "mocap/reconstruct/marker_trajectories.h"

namespace mocap::reconstruct {

struct SkeletonSolveOptions {
  // Per frame, [1, 10000]: the fit without outliers; each refit after
  // rejecting some may take as many again.
  int max_iterations = 30;
  // Markers further than this from the model after a first fit are left out
  // of that frame (a mislabelled or swapped marker), metres; a frame leaves
  // out at most a quarter of its markers, the furthest first. Half of it is
  // the scale of the Cauchy loss.
  double outlier_distance_m = 0.03;
  // Frames with fewer labelled markers than this share of the set (and
  // frames with fewer than 3) are marked missing: every segment
  // present = false. (0, 1].
  double min_marker_fraction = 0.5;
  // Weight of filled (not measured) samples relative to measured ones, [0,
  // 1]; 0 leaves them out. Single-ray samples count as measured.
  double filled_weight = 0.3;
  // Pull of each joint rotation towards the previous frame's, per radian, in
  // metres of marker error: keeps joints with few markers steady.
  double smoothness_m_per_rad = 0.002;
  // Frames solved in this many contiguous chunks in parallel, [1, 256];
  // each chunk starts from a global initialisation, so the first frames of
  // a chunk may differ slightly from a one-thread solve.
  int threads = 1;
};
Status ValidateSkeletonSolveOptions(const SkeletonSolveOptions& options);

struct SkeletonSolveSummary {
  int frames = 0;
  int frames_solved = 0;
  int frames_missing = 0;
  // Distance model marker to measured, over the markers used in solved
  // frames (not the rejected ones), metres.
  double marker_rms_m = 0.0;
  double marker_max_m = 0.0;
  std::int64_t markers_rejected = 0;  // left out as outliers
  // Solved frames whose fit stopped at max_iterations before converging
  // (their poses are used; a long list says the limit is too low).
  std::vector<int> frames_not_converged;
  Termination termination = Termination::kConverged;  // kIterationLimit when any frame hit it
  std::string BriefReport() const;                    // one line
};

// `trajectories` markers are matched to the set's by name (at least one
// must match: NotFound otherwise); trajectory markers the set lacks are
// ignored. The trajectories must be in the set's world frame (same up axis:
// InvalidArgument otherwise). The Motion has the trajectories' frame count
// and rate and the set's up axis; frame 0 is at trajectories.first_time_s.
Result<Motion> SolveSkeleton(const MarkerSet& set, const MarkerTrajectories& trajectories,
                             const SkeletonSolveOptions& options = {},
                             SkeletonSolveSummary* summary = nullptr);

struct JointAngleError {
  std::string segment;
  int frames = 0;        // frames compared
  double rms_deg = 0.0;  // angle of the relative rotation, solved vs true
  double max_deg = 0.0;
};

// Joint angle error of `solved` against `truth` (segments matched by name;
// end sites and segments without motion -- at their base rotation in every
// compared frame of both motions -- skipped): per segment, the angle of
// truth parent_from_segment^-1 * solved parent_from_segment (the root:
// world_from_root orientation). Frame f of `solved` is compared with the
// truth frame nearest time solved_first_time_s + f / rate (truth frame 0 at
// time truth_first_time_s); samples missing in either are skipped. The last
// entry, segment "all", pools them (frames: solved frames compared at all).
// Fails when no segment name matches (NotFound) or nothing overlaps in time
// (InvalidArgument).
Result<std::vector<JointAngleError>> CompareJointAngles(const Motion& solved,
                                                        double solved_first_time_s,
                                                        const Motion& truth,
                                                        double truth_first_time_s);

}  // namespace mocap::reconstruct
