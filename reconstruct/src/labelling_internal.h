// What the labeller's parts share: the marker-set model (distance bounds
// over a skeleton), bit sets over labels and tracks, the method's constants,
// segment fitting and the first labelling's search.
#pragma once

#include <Eigen/Dense>
#include <bit>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

#include "mocap/core/rigid_transform.h"
#include "mocap/reconstruct/labelling.h"
#include "mocap/reconstruct/marker_set.h"

namespace mocap::reconstruct::labelling_internal {

// ---------------------------------------------------------------------------
// ---------------------------------------------------------------------------
// Bit sets over labels (steady state) and tracks (first labelling).

using Word = std::uint64_t;
inline int WordsFor(int bits) { return (bits + 63) / 64; }
inline void SetBit(Word* w, int i) { w[i >> 6] |= Word{1} << (i & 63); }
inline void ClearBit(Word* w, int i) { w[i >> 6] &= ~(Word{1} << (i & 63)); }
inline bool TestBit(const Word* w, int i) { return (w[i >> 6] >> (i & 63)) & 1; }
inline int PopCount(const Word* w, int words) {
  int n = 0;
  for (int i = 0; i < words; ++i) n += std::popcount(w[i]);
  return n;
}
// First set bit at or after `from`, -1 if none.
inline int NextBit(const Word* w, int words, int from) {
  int i = from >> 6;
  if (i >= words) return -1;
  Word word = w[i] & (~Word{0} << (from & 63));
  while (true) {
    if (word != 0) return i * 64 + std::countr_zero(word);
    if (++i >= words) return -1;
    word = w[i];
  }
}

inline std::size_t Idx(int i) { return static_cast<std::size_t>(i); }

// ---------------------------------------------------------------------------
// Constants of the method (not options: they follow from the cues).

// The first labelling checks its constraints in this many frames of the
// recent past, this many frames apart (a quarter second at 120 Hz): a moving
// start separates rigid pairs from chance ones, a static start still has the
// geometry of one frame.
constexpr int kWindowFrames = 6;
constexpr int kWindowStep = 6;
constexpr int kHistoryFrames = (kWindowFrames - 1) * kWindowStep + 1;
// A failed first labelling is tried again this many frames later (and,
// once labelled, a re-seed when most tracks have lost their labels).
constexpr int kRetryFrames = 6;
constexpr int kReseedFrames = 30;
// Search limit of one attempt, nodes (about 10 us each; a first labelling
// of the 39-marker set takes one or two thousand). A scene that needs more
// is too ambiguous to trust; the attempt fails and a later window is tried.
constexpr long kSearchNodeBudget = 20000;
// At most this many tracks take part in one attempt (the rest wait).
constexpr int kMaxSearchTracks = 128;
// A constraint narrower than this (upper minus lower bound) counts as
// evidence for a label; wider ones only rule labels out.
constexpr double kEvidenceRangeM = 0.5;
// Evidence levels of a constraint: none, narrow, exact (a rigid distance:
// two markers of one segment, or a marker and a joint of its own or the
// neighbouring segment).
constexpr char kNarrow = 1;
constexpr char kExact = 2;
// A candidate label needs this many narrow constraints met in a frame; and
// a label is only given with one of them exact, or with a marker of its
// segment given in the same joint solve (whose rigid distance is then
// checked): loose constraints alone would let a marker take the label of an
// occluded one nearby.
constexpr int kMinEvidence = 2;
// Model points whose scatter's middle eigenvalue (m^2) is below this are
// collinear: no pose from them.
constexpr double kMinSpreadM2 = 1e-6;
// Unlabelled tracks solved jointly in one frame, and the search's nodes.
constexpr int kMaxJointTracks = 24;
constexpr int kJointNodeBudget = 4000;

inline bool InRange(double d, double lo, double hi) { return d >= lo && d <= hi; }

// ---------------------------------------------------------------------------
// The model: distance bounds between points fixed in segments of a skeleton
// whose joints rotate but do not stretch (the segment translations are the
// base pose's; only roots translate).

struct Model {
  int n = 0;  // markers
  int num_segments = 0;
  int num_joints = 0;  // one per segment with a parent: its origin
  std::vector<int> marker_segment;
  std::vector<Eigen::Vector3d> marker_offset_m;
  std::vector<int> group_size;  // markers on each marker's segment
  // Marker pairs, n x n, tolerances included.
  std::vector<double> lo, hi;
  std::vector<char> evidence;  // 0, kNarrow or kExact
  std::vector<std::vector<int>> segment_markers;
  // Joints: the origin of joint_child, at joint_in_parent in joint_parent.
  std::vector<int> joint_child, joint_parent;
  std::vector<Eigen::Vector3d> joint_in_parent_m;
  std::vector<std::vector<int>> segment_joints;  // the joints of each segment
  // Joint x marker and joint x joint bounds, tolerances included.
  std::vector<double> jm_lo, jm_hi;
  std::vector<char> jm_evidence;  // 0, kNarrow or kExact
  std::vector<double> jj_lo, jj_hi;
  int max_fit_points = 0;  // markers plus joints of the largest segment
  double rigid_tolerance_m = 0.0;
  double prediction_tolerance_m = 0.0;  // a marker from its segment's fitted pose
  double joint_consistency_m = 0.0;     // one joint placed by two segments
  double duplicate_radius_m = 0.0;      // a second point this near a labelled one

  std::size_t Pair(int a, int b) const { return Idx(a) * Idx(n) + Idx(b); }
  std::size_t JointMarker(int j, int m) const { return Idx(j) * Idx(n) + Idx(m); }
  std::size_t JointJoint(int j, int k) const { return Idx(j) * Idx(num_joints) + Idx(k); }
  int Other(int j, int s) const {
    return joint_child[Idx(j)] == s ? joint_parent[Idx(j)] : joint_child[Idx(j)];
  }
  // Joint j in the frame of `s` (its child or parent segment).
  Eigen::Vector3d JointIn(int j, int s) const {
    return joint_child[Idx(j)] == s ? Eigen::Vector3d::Zero() : joint_in_parent_m[Idx(j)];
  }
  Eigen::Vector3d JointFrom(int j, int s, const RigidTransform& world_from_s) const {
    return world_from_s * JointIn(j, s);
  }
};

Model MakeModel(const MarkerSet& set, const LabellingOptions& options);

// world_from_model by least squares (Kabsch), without allocation. False for
// fewer than three points or (nearly) collinear model points.
bool FitRigid(const Eigen::Vector3d* model, const Eigen::Vector3d* world, int count,
              RigidTransform& world_from_model, double& max_residual_m);

enum class Fit { kTooFew, kBad, kPosed };
struct FitOutcome {
  Fit fit = Fit::kTooFew;
  bool used_joints = false;
};

// Fits segment s in each of `frames` frames to its markers that
// marker_pos(k, m) gives (a pointer, null where not available; the same
// markers in every frame) and to the joints its posed neighbours place:
// a segment with two markers is posed once a neighbour places one of its
// joints. kBad: the points do not fit the model (a wrong marker, or a mirror
// image of a rigid group).
template <typename MarkerPos, typename IsPosed, typename PoseOf>
FitOutcome FitSegment(const Model& model, int s, int frames, const MarkerPos& marker_pos,
                      const IsPosed& is_posed, const PoseOf& pose_of, RigidTransform* out,
                      Eigen::Vector3d* model_points, Eigen::Vector3d* world_points) {
  FitOutcome outcome;
  int count = 0;
  for (const int m : model.segment_markers[Idx(s)]) count += marker_pos(0, m) != nullptr;
  for (const int j : model.segment_joints[Idx(s)]) {
    if (is_posed(model.Other(j, s))) {
      ++count;
      outcome.used_joints = true;
    }
  }
  if (count < 3) return outcome;
  const double tolerance =
      outcome.used_joints ? model.joint_consistency_m : model.rigid_tolerance_m;
  for (int k = 0; k < frames; ++k) {
    int i = 0;
    for (const int m : model.segment_markers[Idx(s)]) {
      const Eigen::Vector3d* p = marker_pos(k, m);
      if (p == nullptr) continue;
      model_points[i] = model.marker_offset_m[Idx(m)];
      world_points[i++] = *p;
    }
    for (const int j : model.segment_joints[Idx(s)]) {
      const int o = model.Other(j, s);
      if (!is_posed(o)) continue;
      model_points[i] = model.JointIn(j, s);
      world_points[i++] = model.JointFrom(j, o, pose_of(o, k));
    }
    double residual = 0.0;
    if (!FitRigid(model_points, world_points, count, out[k], residual)) return outcome;
    if (residual > tolerance) {
      outcome.fit = Fit::kBad;
      return outcome;
    }
  }
  outcome.fit = Fit::kPosed;
  return outcome;
}

// ---------------------------------------------------------------------------
// The first labelling (labelling_search.cc).

// A label held by a track outside the window: not given by the search.
constexpr int kExcludedLabel = -3;

// Searches the tracks of a window of kWindowFrames frames. positions:
// frame-major, [k * num_tracks + t]. fixed: per label, a track it keeps
// (labels already given), kExcludedLabel, or -1. Sets label_track to the
// labels every optimal assignment agrees on (-1 elsewhere) and nodes to the
// nodes searched; false when the search ran out of budget or found no
// assignment labelling at least min_count tracks.
bool RunInitialSearch(const Model& model, int num_tracks, std::vector<Eigen::Vector3d> positions,
                      std::vector<int> fixed, int min_count, std::vector<int>& label_track,
                      long& nodes);

}  // namespace mocap::reconstruct::labelling_internal
