#include "mocap/reconstruct/labelling.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <optional>
#include <unordered_map>
#include <utility>
#include <vector>

#include <Eigen/Dense>

namespace mocap::reconstruct {
namespace {

// ---------------------------------------------------------------------------
// Bit sets over labels (steady state) and tracks (first labelling).

using Word = std::uint64_t;
int WordsFor(int bits) { return (bits + 63) / 64; }
void SetBit(Word* w, int i) { w[i >> 6] |= Word{1} << (i & 63); }
void ClearBit(Word* w, int i) { w[i >> 6] &= ~(Word{1} << (i & 63)); }
bool TestBit(const Word* w, int i) { return (w[i >> 6] >> (i & 63)) & 1; }
int PopCount(const Word* w, int words) {
  int n = 0;
  for (int i = 0; i < words; ++i) n += std::popcount(w[i]);
  return n;
}
// First set bit at or after `from`, -1 if none.
int NextBit(const Word* w, int words, int from) {
  int i = from >> 6;
  if (i >= words) return -1;
  Word word = w[i] & (~Word{0} << (from & 63));
  while (true) {
    if (word != 0) return i * 64 + std::countr_zero(word);
    if (++i >= words) return -1;
    word = w[i];
  }
}

std::size_t Idx(int i) { return static_cast<std::size_t>(i); }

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

// ---------------------------------------------------------------------------
// The model: distance bounds between points fixed in segments of a skeleton
// whose joints rotate but do not stretch (the segment translations are the
// base pose's; only roots translate).

struct ChainPoint {
  int segment;
  Eigen::Vector3d offset_m;  // in the segment's frame
};

// Lengths of the links of the chain from `a` to `b` through the joint
// centres between them; nullopt when the two are on different trees.
std::optional<std::vector<double>> ChainLinks(const Skeleton& skeleton, ChainPoint a,
                                              ChainPoint b) {
  const auto depth = [&](int s) {
    int d = 0;
    while (skeleton.segment(SegmentIndex(s)).parent.valid()) {
      s = skeleton.segment(SegmentIndex(s)).parent.value();
      ++d;
    }
    return d;
  };
  std::vector<double> from_a, from_b;
  // Climbing from a segment to its parent: the link runs from the point to
  // the segment's origin (the joint), which sits at the base translation in
  // the parent's frame.
  const auto climb = [&](ChainPoint& p, std::vector<double>& links) {
    const Segment& s = skeleton.segment(SegmentIndex(p.segment));
    links.push_back(p.offset_m.norm());
    p.offset_m = s.parent_from_segment_base.translation_m();
    p.segment = s.parent.value();
  };
  int da = depth(a.segment), db = depth(b.segment);
  for (; da > db; --da) climb(a, from_a);
  for (; db > da; --db) climb(b, from_b);
  while (a.segment != b.segment) {
    if (!skeleton.segment(SegmentIndex(a.segment)).parent.valid()) return std::nullopt;
    climb(a, from_a);
    climb(b, from_b);
  }
  from_a.push_back((a.offset_m - b.offset_m).norm());
  from_a.insert(from_a.end(), from_b.rbegin(), from_b.rend());
  return from_a;
}

struct Bounds {
  double lo = 0.0;
  double hi = std::numeric_limits<double>::infinity();
  bool rigid = false;  // a single link: the two points are fixed in one segment
};

// A chain of fixed links with free joints spans every distance from the
// polygon inequality's minimum to the sum of its links.
Bounds ChainBounds(const Skeleton& skeleton, const ChainPoint& a, const ChainPoint& b) {
  const std::optional<std::vector<double>> links = ChainLinks(skeleton, a, b);
  Bounds bounds;
  if (!links) return bounds;
  double sum = 0.0, longest = 0.0;
  int nonzero = 0;
  for (const double l : *links) {
    sum += l;
    longest = std::max(longest, l);
    nonzero += l > 0.0;
  }
  bounds.hi = sum;
  bounds.lo = std::max(0.0, 2.0 * longest - sum);
  bounds.rigid = nonzero <= 1;
  return bounds;
}

bool InRange(double d, double lo, double hi) { return d >= lo && d <= hi; }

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

Model MakeModel(const MarkerSet& set, const LabellingOptions& options) {
  Model model;
  const Skeleton& skeleton = set.skeleton;
  model.n = set.num_markers();
  model.num_segments = skeleton.size();
  model.rigid_tolerance_m = options.rigid_tolerance_m;
  model.prediction_tolerance_m = 2.0 * options.rigid_tolerance_m;
  model.joint_consistency_m = 2.0 * options.joint_tolerance_m + options.rigid_tolerance_m;
  const double spacing = set.SmallestSpacingM();
  model.duplicate_radius_m = std::isfinite(spacing) ? std::min(0.4 * spacing, 0.010) : 0.010;
  model.segment_markers = set.MarkersBySegment();
  for (const MarkerModel& m : set.markers) {
    model.marker_segment.push_back(m.segment.value());
    model.marker_offset_m.push_back(m.offset_in_segment_m);
  }
  for (int m = 0; m < model.n; ++m) {
    model.group_size.push_back(
        static_cast<int>(model.segment_markers[Idx(model.marker_segment[Idx(m)])].size()));
  }
  const auto marker_point = [&](int m) {
    return ChainPoint{model.marker_segment[Idx(m)], model.marker_offset_m[Idx(m)]};
  };
  const std::size_t nn = Idx(model.n) * Idx(model.n);
  model.lo.assign(nn, 0.0);
  model.hi.assign(nn, std::numeric_limits<double>::infinity());
  model.evidence.assign(nn, 0);
  for (int a = 0; a < model.n; ++a) {
    for (int b = 0; b < model.n; ++b) {
      if (a == b) continue;
      const Bounds bounds = ChainBounds(skeleton, marker_point(a), marker_point(b));
      const double tol = bounds.rigid ? options.rigid_tolerance_m : options.joint_tolerance_m;
      model.lo[model.Pair(a, b)] = std::max(0.0, bounds.lo - tol);
      model.hi[model.Pair(a, b)] = bounds.hi + tol;
      model.evidence[model.Pair(a, b)] =
          bounds.rigid ? kExact : bounds.hi - bounds.lo < kEvidenceRangeM ? kNarrow : 0;
    }
  }
  model.segment_joints.resize(Idx(model.num_segments));
  for (int s = 0; s < model.num_segments; ++s) {
    const Segment& segment = skeleton.segment(SegmentIndex(s));
    if (!segment.parent.valid()) continue;
    const int j = model.num_joints++;
    model.joint_child.push_back(s);
    model.joint_parent.push_back(segment.parent.value());
    model.joint_in_parent_m.push_back(segment.parent_from_segment_base.translation_m());
    model.segment_joints[Idx(s)].push_back(j);
    model.segment_joints[Idx(segment.parent.value())].push_back(j);
  }
  for (int s = 0; s < model.num_segments; ++s) {
    model.max_fit_points = std::max(
        model.max_fit_points, static_cast<int>(model.segment_markers[Idx(s)].size() +
                                               model.segment_joints[Idx(s)].size()));
  }
  const std::size_t jm = Idx(model.num_joints) * Idx(model.n);
  model.jm_lo.assign(jm, 0.0);
  model.jm_hi.assign(jm, std::numeric_limits<double>::infinity());
  model.jm_evidence.assign(jm, 0);
  for (int j = 0; j < model.num_joints; ++j) {
    const ChainPoint joint{model.joint_child[Idx(j)], Eigen::Vector3d::Zero()};
    for (int m = 0; m < model.n; ++m) {
      const Bounds bounds = ChainBounds(skeleton, joint, marker_point(m));
      // Joint centres are extrapolated from marker clusters: joint tolerance.
      model.jm_lo[model.JointMarker(j, m)] = std::max(0.0, bounds.lo - options.joint_tolerance_m);
      model.jm_hi[model.JointMarker(j, m)] = bounds.hi + options.joint_tolerance_m;
      model.jm_evidence[model.JointMarker(j, m)] =
          bounds.rigid ? kExact : bounds.hi - bounds.lo < kEvidenceRangeM ? kNarrow : 0;
    }
  }
  const std::size_t jj = Idx(model.num_joints) * Idx(model.num_joints);
  model.jj_lo.assign(jj, 0.0);
  model.jj_hi.assign(jj, std::numeric_limits<double>::infinity());
  for (int j = 0; j < model.num_joints; ++j) {
    for (int k = 0; k < model.num_joints; ++k) {
      if (j == k) continue;
      const Bounds bounds =
          ChainBounds(skeleton, {model.joint_child[Idx(j)], Eigen::Vector3d::Zero()},
                      {model.joint_child[Idx(k)], Eigen::Vector3d::Zero()});
      model.jj_lo[model.JointJoint(j, k)] = std::max(0.0, bounds.lo - model.joint_consistency_m);
      model.jj_hi[model.JointJoint(j, k)] = bounds.hi + model.joint_consistency_m;
    }
  }
  return model;
}

// world_from_model by least squares (Kabsch), without allocation. False for
// fewer than three points or (nearly) collinear model points.
bool FitRigid(const Eigen::Vector3d* model, const Eigen::Vector3d* world, int count,
              RigidTransform& world_from_model, double& max_residual_m) {
  if (count < 3) return false;
  Eigen::Vector3d mean_model = Eigen::Vector3d::Zero(), mean_world = Eigen::Vector3d::Zero();
  for (int i = 0; i < count; ++i) {
    mean_model += model[i];
    mean_world += world[i];
  }
  mean_model /= count;
  mean_world /= count;
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero(), cross = Eigen::Matrix3d::Zero();
  for (int i = 0; i < count; ++i) {
    const Eigen::Vector3d dm = model[i] - mean_model;
    scatter += dm * dm.transpose();
    cross += (world[i] - mean_world) * dm.transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(scatter, Eigen::EigenvaluesOnly);
  if (!(eigen.eigenvalues()(1) > kMinSpreadM2)) return false;
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(cross, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0.0) d(2, 2) = -1.0;
  const Eigen::Matrix3d rotation = svd.matrixU() * d * svd.matrixV().transpose();
  world_from_model = RigidTransform(rotation, mean_world - rotation * mean_model);
  max_residual_m = 0.0;
  for (int i = 0; i < count; ++i) {
    max_residual_m = std::max(max_residual_m, (world_from_model * model[i] - world[i]).norm());
  }
  return true;
}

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
// The first labelling: a constraint search over the tracks of a window of
// frames. Labels are the variables, a track or "missing" their values;
// forward checking keeps each label's domain (tracks still possible) as a
// bit set, the label with the smallest domain goes next, and branch and bound
// looks for the assignments that label the most tracks. Segment poses
// (fitted once a segment has three points: markers, or joints its posed
// neighbours place) check a rigid group's chirality, place its joints, and
// narrow the domains of the markers near those joints and on the segment.

class InitialSearch {
 public:
  // A label held by a track outside the window: not given here.
  static constexpr int kExcludedLabel = -3;

  // positions: frame-major, [k * num_tracks + t]. fixed: per label, a track
  // it keeps (labels already given), kExcludedLabel, or -1.
  InitialSearch(const Model& model, int num_tracks, std::vector<Eigen::Vector3d> positions,
                std::vector<int> fixed)
      : m_(model),
        t_(num_tracks),
        w_(WordsFor(num_tracks)),
        pos_(std::move(positions)),
        fixed_(std::move(fixed)) {}

  // The labels every optimal assignment agrees on (-1 elsewhere); false when
  // the search ran out of budget or found no assignment labelling at least
  // min_count tracks.
  bool Run(int min_count, std::vector<int>& label_track, long& nodes) {
    const int n = m_.n;
    BuildCompatibility();
    domains_.assign(Idx(n + 1) * Idx(n) * Idx(w_), 0);
    for (int a = 0; a < n; ++a) {
      Word* d = Domain(0, a);
      const int f = fixed_[Idx(a)];
      if (f >= 0) {
        SetBit(d, f);
      } else if (f != kExcludedLabel) {
        for (int t = 0; t < t_; ++t) SetBit(d, t);
      }
    }
    for (int a = 0; a < n; ++a) {
      const int f = fixed_[Idx(a)];
      if (f < 0) continue;
      for (int b = 0; b < n; ++b) {
        if (b != a) ClearBit(Domain(0, b), f);
      }
    }
    posed_at_.assign(Idx(m_.num_segments), -1);
    poses_.assign(Idx(m_.num_segments) * kWindowFrames, RigidTransform());
    queue_.reserve(Idx(4 * m_.num_segments + 4));
    model_points_.resize(Idx(std::max(3, m_.max_fit_points)));
    world_points_.resize(model_points_.size());
    assigned_.assign(Idx(n), kUnassigned);
    values_.resize(Idx(n + 1) * Idx(t_));
    // Aim high first: every track labelled (a real body's tracks all have a
    // label), and lower the aim only when no assignment reaches it. A tight
    // aim lets the bound cut a branch as soon as it would leave a track or
    // a visible marker out, where a loose one would explore them all.
    for (int target = std::min(t_, n); target >= min_count; --target) {
      best_count_ = target;
      Search(0, 0);
      if (aborted_ || solutions_ > 0) break;
    }
    nodes = nodes_;
    if (aborted_ || solutions_ == 0) return false;
    label_track.assign(Idx(n), -1);
    for (int a = 0; a < n; ++a) label_track[Idx(a)] = std::max(-1, agreed_[Idx(a)]);
    return true;
  }

 private:
  static constexpr int kUnassigned = -2;
  static constexpr int kMissing = -1;

  Word* Domain(int depth, int label) {
    return domains_.data() + (Idx(depth) * Idx(m_.n) + Idx(label)) * Idx(w_);
  }
  Word* Compat(int a, int b, int t) {
    return compat_.data() + ((Idx(a) * Idx(m_.n) + Idx(b)) * Idx(t_) + Idx(t)) * Idx(w_);
  }
  const Eigen::Vector3d& Pos(int k, int t) const { return pos_[Idx(k) * Idx(t_) + Idx(t)]; }
  bool Posed(int s) const { return posed_at_[Idx(s)] >= 0; }
  const RigidTransform& Pose(int s, int k) const { return poses_[Idx(s) * kWindowFrames + Idx(k)]; }

  // compat[a][b][s] holds the tracks t that b may take while a takes s: the
  // distance of s and t stays within the a-b bounds in every frame.
  void BuildCompatibility() {
    const int n = m_.n;
    std::vector<double> dmin(Idx(t_) * Idx(t_)), dmax(dmin.size());
    for (int s = 0; s < t_; ++s) {
      for (int t = s + 1; t < t_; ++t) {
        double lo = std::numeric_limits<double>::infinity(), hi = 0.0;
        for (int k = 0; k < kWindowFrames; ++k) {
          const double d = (Pos(k, s) - Pos(k, t)).norm();
          lo = std::min(lo, d);
          hi = std::max(hi, d);
        }
        dmin[Idx(s) * Idx(t_) + Idx(t)] = dmin[Idx(t) * Idx(t_) + Idx(s)] = lo;
        dmax[Idx(s) * Idx(t_) + Idx(t)] = dmax[Idx(t) * Idx(t_) + Idx(s)] = hi;
      }
    }
    compat_.assign(Idx(n) * Idx(n) * Idx(t_) * Idx(w_), 0);
    for (int a = 0; a < n; ++a) {
      for (int b = a + 1; b < n; ++b) {
        const double lo = m_.lo[m_.Pair(a, b)], hi = m_.hi[m_.Pair(a, b)];
        for (int s = 0; s < t_; ++s) {
          Word* ab = Compat(a, b, s);
          for (int t = 0; t < t_; ++t) {
            const std::size_t k = Idx(s) * Idx(t_) + Idx(t);
            if (t != s && dmin[k] >= lo && dmax[k] <= hi) {
              SetBit(ab, t);
              SetBit(Compat(b, a, t), s);
            }
          }
        }
      }
    }
  }

  // World position of joint j in frame k from a posed segment other than
  // `except`, or nullopt.
  std::optional<Eigen::Vector3d> KnownJoint(int j, int k, int except) const {
    for (const int s : {m_.joint_child[Idx(j)], m_.joint_parent[Idx(j)]}) {
      if (s != except && Posed(s)) return m_.JointFrom(j, s, Pose(s, k));
    }
    return std::nullopt;
  }

  // After label a took its track at `depth` (domains already narrowed): poses
  // a's segment once it has three points, and its neighbours in turn. A bad
  // fit, or joints that disagree with the segments and markers placed so far,
  // fail the branch.
  bool PoseCheck(int depth, int a) {
    queue_.clear();
    queue_.push_back(m_.marker_segment[Idx(a)]);
    for (std::size_t head = 0; head < queue_.size(); ++head) {
      const int s = queue_[head];
      if (Posed(s)) continue;
      const FitOutcome outcome = FitSegment(
          m_, s, kWindowFrames,
          [&](int k, int m) -> const Eigen::Vector3d* {
            const int t = assigned_[Idx(m)];
            return t >= 0 ? &Pos(k, t) : nullptr;
          },
          [&](int o) { return Posed(o); }, [&](int o, int k) -> const RigidTransform& { return Pose(o, k); },
          poses_.data() + Idx(s) * kWindowFrames, model_points_.data(), world_points_.data());
      if (outcome.fit == Fit::kTooFew) continue;
      if (outcome.fit == Fit::kBad) return false;
      if (!CheckJoints(s)) return false;
      posed_at_[Idx(s)] = depth;
      NarrowDomains(depth, s);
      for (const int j : m_.segment_joints[Idx(s)]) {
        const int o = m_.Other(j, s);
        if (!Posed(o) && queue_.size() < queue_.capacity()) queue_.push_back(o);
      }
    }
    return true;
  }

  // The joints of newly fitted segment s against the joints of other posed
  // segments and the markers assigned on other segments.
  bool CheckJoints(int s) const {
    for (const int j : m_.segment_joints[Idx(s)]) {
      for (int k = 0; k < kWindowFrames; ++k) {
        const Eigen::Vector3d joint = m_.JointFrom(j, s, Pose(s, k));
        const int o = m_.Other(j, s);
        if (Posed(o) && (joint - m_.JointFrom(j, o, Pose(o, k))).norm() > m_.joint_consistency_m) {
          return false;
        }
        for (int q = 0; q < m_.num_joints; ++q) {
          if (q == j) continue;
          const std::optional<Eigen::Vector3d> other = KnownJoint(q, k, s);
          if (!other) continue;
          const double d = (joint - *other).norm();
          if (!InRange(d, m_.jj_lo[m_.JointJoint(j, q)], m_.jj_hi[m_.JointJoint(j, q)])) return false;
        }
        for (int b = 0; b < m_.n; ++b) {
          const int t = assigned_[Idx(b)];
          if (t < 0 || m_.marker_segment[Idx(b)] == s) continue;
          const double d = (Pos(k, t) - joint).norm();
          if (!InRange(d, m_.jm_lo[m_.JointMarker(j, b)], m_.jm_hi[m_.JointMarker(j, b)])) return false;
        }
      }
    }
    return true;
  }

  // Markers of the newly posed segment s must sit where its pose puts them;
  // others within reach of its joints.
  void NarrowDomains(int depth, int s) {
    const std::vector<int>& joints = m_.segment_joints[Idx(s)];
    for (int b = 0; b < m_.n; ++b) {
      if (assigned_[Idx(b)] != kUnassigned) continue;
      const bool own = m_.marker_segment[Idx(b)] == s;
      bool relevant = own;
      for (const int j : joints) relevant = relevant || m_.jm_evidence[m_.JointMarker(j, b)];
      if (!relevant) continue;
      Word* d = Domain(depth, b);
      for (int t = NextBit(d, w_, 0); t >= 0; t = NextBit(d, w_, t + 1)) {
        bool ok = true;
        for (int k = 0; k < kWindowFrames && ok; ++k) {
          const RigidTransform& pose = Pose(s, k);
          if (own) {
            ok = (pose * m_.marker_offset_m[Idx(b)] - Pos(k, t)).norm() <= m_.prediction_tolerance_m;
            continue;
          }
          for (const int j : joints) {
            const std::size_t jb = m_.JointMarker(j, b);
            if (!m_.jm_evidence[jb]) continue;
            const double dist = (Pos(k, t) - m_.JointFrom(j, s, pose)).norm();
            if (!InRange(dist, m_.jm_lo[jb], m_.jm_hi[jb])) {
              ok = false;
              break;
            }
          }
        }
        if (!ok) ClearBit(d, t);
      }
    }
  }

  void Unpose(int depth) {
    for (int& at : posed_at_) {
      if (at >= depth) at = -1;
    }
  }

  void Search(int depth, int assigned_count) {
    if (aborted_) return;
    if (++nodes_ > kSearchNodeBudget) {
      aborted_ = true;
      return;
    }
    const int n = m_.n;
    // Most constrained label first; ties to the larger rigid group.
    int best = -1, best_size = std::numeric_limits<int>::max();
    int nonempty = 0;
    union_.assign(Idx(w_), 0);
    for (int a = 0; a < n; ++a) {
      if (assigned_[Idx(a)] != kUnassigned) continue;
      const Word* d = Domain(depth, a);
      const int size = PopCount(d, w_);
      if (size > 0) ++nonempty;
      for (int w = 0; w < w_; ++w) union_[Idx(w)] |= d[w];
      if (size < best_size ||
          (size == best_size && m_.group_size[Idx(a)] > m_.group_size[Idx(best)])) {
        best = a;
        best_size = size;
      }
    }
    if (best < 0) {
      RecordSolution(assigned_count);
      return;
    }
    // Bound: every label still possible, but no more than the tracks left.
    const int bound = assigned_count + std::min(nonempty, PopCount(union_.data(), w_));
    if (bound < best_count_) return;

    const int a = best;
    // Values in order of the labels they leave without a track (fewest
    // first): a right track for one marker of a rigid group leaves the rest
    // of the group theirs, a wrong one empties their domains. Finding the
    // best assignment early lets the bound prune the rest.
    std::pair<int, int>* values = values_.data() + Idx(depth) * Idx(t_);
    int num_values = 0;
    for (int t = NextBit(Domain(depth, a), w_, 0); t >= 0; t = NextBit(Domain(depth, a), w_, t + 1)) {
      int emptied = 0;
      for (int b = 0; b < n; ++b) {
        if (assigned_[Idx(b)] != kUnassigned || b == a) continue;
        const Word* here = Domain(depth, b);
        const Word* c = Compat(a, b, t);
        bool any = false, had = false;
        for (int w = 0; w < w_; ++w) {
          Word next = here[w] & c[w];
          if ((t >> 6) == w) next &= ~(Word{1} << (t & 63));
          any = any || next != 0;
          had = had || here[w] != 0;
        }
        emptied += had && !any;
      }
      values[num_values++] = {emptied, t};
    }
    std::sort(values, values + num_values);
    for (int v = 0; v < num_values; ++v) {
      const int t = values[v].second;
      for (int b = 0; b < n; ++b) {
        Word* next = Domain(depth + 1, b);
        const Word* here = Domain(depth, b);
        if (assigned_[Idx(b)] != kUnassigned || b == a) {
          std::copy(here, here + w_, next);
          continue;
        }
        const Word* c = Compat(a, b, t);
        for (int w = 0; w < w_; ++w) next[w] = here[w] & c[w];
        ClearBit(next, t);
      }
      assigned_[Idx(a)] = t;
      if (PoseCheck(depth + 1, a)) Search(depth + 1, assigned_count + 1);
      Unpose(depth + 1);
      assigned_[Idx(a)] = kUnassigned;
      if (aborted_) return;
    }
    if (fixed_[Idx(a)] >= 0) return;  // a label already given is not dropped
    // "Missing": a's domain goes, the others stay.
    std::copy(Domain(depth, 0), Domain(depth, 0) + Idx(n) * Idx(w_), Domain(depth + 1, 0));
    assigned_[Idx(a)] = kMissing;
    Search(depth + 1, assigned_count);
    assigned_[Idx(a)] = kUnassigned;
  }

  // Keeps, per label, the track every optimal assignment so far gives it
  // (kMissing where they differ).
  void RecordSolution(int count) {
    if (count < best_count_) return;
    if (count > best_count_ || solutions_ == 0) {
      best_count_ = count;
      solutions_ = 1;
      agreed_ = assigned_;
      return;
    }
    ++solutions_;
    for (std::size_t a = 0; a < agreed_.size(); ++a) {
      if (agreed_[a] != assigned_[a]) agreed_[a] = kMissing;
    }
  }

  const Model& m_;
  const int t_;  // tracks
  const int w_;  // words per track set
  std::vector<Eigen::Vector3d> pos_;
  std::vector<int> fixed_;
  std::vector<Word> compat_;
  std::vector<Word> domains_;  // per depth, per label
  std::vector<Word> union_;
  std::vector<int> posed_at_;  // per segment: the depth it was posed at, -1
  std::vector<RigidTransform> poses_;  // per segment and window frame
  std::vector<int> queue_;
  std::vector<int> assigned_;
  std::vector<Eigen::Vector3d> model_points_, world_points_;
  std::vector<int> agreed_;
  std::vector<std::pair<int, int>> values_;  // per depth: (labels emptied, track)
  long solutions_ = 0;
  int best_count_ = 0;
  long nodes_ = 0;
  bool aborted_ = false;
};

}  // namespace

Status ValidateLabellingOptions(const LabellingOptions& options) {
  if (!(options.rigid_tolerance_m > 0.0) || !std::isfinite(options.rigid_tolerance_m)) {
    return InvalidArgumentError("LabellingOptions.rigid_tolerance_m must be positive");
  }
  if (!(options.joint_tolerance_m >= 0.0) || !std::isfinite(options.joint_tolerance_m)) {
    return InvalidArgumentError("LabellingOptions.joint_tolerance_m must be >= 0");
  }
  if (!(options.start_fraction > 0.0 && options.start_fraction <= 1.0)) {
    return InvalidArgumentError("LabellingOptions.start_fraction must be in (0, 1]");
  }
  if (options.confirm_frames < 1) {
    return InvalidArgumentError("LabellingOptions.confirm_frames must be at least 1");
  }
  if (options.unlabel_after_frames < 1) {
    return InvalidArgumentError("LabellingOptions.unlabel_after_frames must be at least 1");
  }
  return Status::Ok();
}

// ---------------------------------------------------------------------------

struct Labeller::Impl {
  struct Slot {
    std::int64_t track_id = 0;
    int label = -1;
    int point = -1;            // index in this frame's points
    int candidate_frames = 0;  // frames the candidate set has been narrowed over
    int proposal = -1;         // the label the joint solve gave it
    int proposal_frames = 0;   // consecutive frames it did
    int violation_streak = 0;  // consecutive frames blamed for a violation
    // In doubt since it was blamed: not output, not an anchor for others,
    // until the joint solve gives it its label again for confirm_frames
    // frames (or another label: it moves).
    bool probation = false;
    // The track's last two positions and their frames (seen < 2: fewer).
    int seen = 0;
    std::int64_t last_frame = 0, before_frame = 0;
    Eigen::Vector3d last_position_m = Eigen::Vector3d::Zero();
    Eigen::Vector3d before_position_m = Eigen::Vector3d::Zero();
    // Where the track's marker is expected this frame (constant velocity).
    Eigen::Vector3d Predict(std::int64_t frame) const {
      if (seen < 2 || last_frame == before_frame) return last_position_m;
      const double steps = static_cast<double>(frame - last_frame) /
                           static_cast<double>(last_frame - before_frame);
      return last_position_m + steps * (last_position_m - before_position_m);
    }
  };

  Model model;
  LabellingOptions options;
  LabellingStats stats;
  int label_words = 0;
  int max_slots = 0;
  int start_count = 0;
  bool initialised = false;
  std::int64_t last_attempt_frame = std::numeric_limits<std::int64_t>::min() / 2;

  std::vector<Slot> slots;  // active tracks, [0, num_slots), in the tracker's order
  int num_slots = 0;
  std::vector<Word> candidates;  // per slot, label_words words
  std::vector<Word> exact_support;  // per slot: candidates with an exact constraint this frame
  std::vector<int> point_slot;
  std::vector<int> label_slot;  // slot holding each label, or -1
  std::vector<int> labelled;    // labels held by points with a position this frame
  std::vector<char> label_present;  // per label: in `labelled`
  std::vector<int> violations;  // per label, this frame
  std::vector<char> blamed;     // per label: a violation that is its own
  std::vector<char> used_in_fit;  // per label: its segment's pose used it
  std::vector<std::pair<int, int>> violated_pairs;
  // Segment poses and joint positions this frame.
  std::vector<char> segment_posed, segment_bad;
  std::vector<RigidTransform> world_from_segment;
  std::vector<char> joint_known;
  std::vector<Eigen::Vector3d> joint_in_world;
  std::vector<Eigen::Vector3d> fit_model, fit_world;
  // Joint solve of the unlabelled tracks.
  std::vector<int> joint_tracks;    // slots
  std::vector<int> joint_value;     // per joint track: label or -1
  std::vector<int> joint_agreed;    // per joint track
  std::vector<char> label_taken;    // per label, during the solve
  int joint_best = 0;
  int joint_solutions = 0;
  int joint_nodes = 0;

  // Recent frames for the first labelling: ring of kHistoryFrames.
  std::vector<int> history_count;
  std::vector<std::int64_t> history_ids;     // kHistoryFrames x max_slots
  std::vector<Eigen::Vector3d> history_pos;  // same
  int history_head = -1;  // newest entry
  int history_size = 0;

  // Track id -> what TrackLabel says: the label + 1 (0: none), and flags.
  // Ids are dense from 0 in practice; others go to the map.
  static constexpr std::uint32_t kDoubted = 1u << 30;     // on probation or withdrawn
  // Carried two labels, or may have (a swap while unlabelled).
  static constexpr std::uint32_t kTwoLabels = 1u << 29;
  static constexpr std::uint32_t kLabelMask = kTwoLabels - 1;
  std::vector<std::uint32_t> track_label_dense;
  std::unordered_map<std::int64_t, std::uint32_t> track_label_sparse;
  static constexpr std::int64_t kDenseIds = std::int64_t{1} << 24;

  std::uint32_t& TrackEntry(std::int64_t id) {
    if (id >= 0 && id < kDenseIds) {
      const auto i = static_cast<std::size_t>(id);
      if (i >= track_label_dense.size()) {
        track_label_dense.resize(std::max(i + 1, 2 * track_label_dense.size()), 0);
      }
      return track_label_dense[i];
    }
    return track_label_sparse[id];
  }
  void NoteGiven(std::int64_t id, int label) {
    std::uint32_t& e = TrackEntry(id);
    const std::uint32_t before = e & kLabelMask;
    const auto now = static_cast<std::uint32_t>(label + 1);
    e = now | (e & kTwoLabels) | (before != 0 && before != now ? kTwoLabels : 0);
  }
  void NoteSplit(std::int64_t id) { TrackEntry(id) |= kTwoLabels; }
  void NoteDoubted(std::int64_t id, bool doubted) {
    std::uint32_t& e = TrackEntry(id);
    e = doubted ? (e | kDoubted) : (e & ~kDoubted);
  }
  int GetTrackLabel(std::int64_t id) const {
    std::uint32_t e = 0;
    if (id >= 0 && id < kDenseIds) {
      const auto i = static_cast<std::size_t>(id);
      if (i < track_label_dense.size()) e = track_label_dense[i];
    } else if (const auto it = track_label_sparse.find(id); it != track_label_sparse.end()) {
      e = it->second;
    }
    if ((e & (kDoubted | kTwoLabels)) != 0) return -1;
    return static_cast<int>(e & kLabelMask) - 1;
  }

  Word* Candidates(int slot) { return candidates.data() + Idx(slot) * Idx(label_words); }
  Word* Exact(int slot) { return exact_support.data() + Idx(slot) * Idx(label_words); }
  Slot& SlotAt(int s) { return slots[Idx(s)]; }
  const Slot& SlotAt(int s) const { return slots[Idx(s)]; }

  void Init(const MarkerSet& set, const LabellingOptions& opts) {
    options = opts;
    model = MakeModel(set, opts);
    const int n = model.n;
    label_words = WordsFor(n);
    max_slots = 4 * n + 64;
    start_count = std::max(1, static_cast<int>(std::ceil(opts.start_fraction * n - 1e-9)));
    slots.resize(Idx(max_slots));
    candidates.assign(Idx(max_slots) * Idx(label_words), 0);
    exact_support.assign(candidates.size(), 0);
    point_slot.reserve(Idx(max_slots));
    label_slot.assign(Idx(n), -1);
    labelled.reserve(Idx(n));
    label_present.assign(Idx(n), 0);
    violations.assign(Idx(n), 0);
    blamed.assign(Idx(n), 0);
    used_in_fit.assign(Idx(n), 0);
    violated_pairs.reserve(Idx(n) * Idx(n));
    segment_posed.assign(Idx(model.num_segments), 0);
    segment_bad.assign(Idx(model.num_segments), 0);
    world_from_segment.assign(Idx(model.num_segments), RigidTransform());
    joint_known.assign(Idx(model.num_joints), 0);
    joint_in_world.assign(Idx(model.num_joints), Eigen::Vector3d::Zero());
    fit_model.resize(Idx(std::max(3, model.max_fit_points)));
    fit_world.resize(fit_model.size());
    joint_tracks.reserve(kMaxJointTracks);
    joint_value.assign(kMaxJointTracks, -1);
    joint_agreed.assign(kMaxJointTracks, -1);
    label_taken.assign(Idx(n), 0);
    history_count.assign(kHistoryFrames, 0);
    history_ids.assign(Idx(kHistoryFrames) * Idx(max_slots), 0);
    history_pos.assign(history_ids.size(), Eigen::Vector3d::Zero());
    track_label_dense.assign(std::size_t{1} << 16, 0);
  }

  // Matches this frame's points to the active tracks; tracks not seen have
  // ended and give their labels up.
  void Associate(std::span<const TrackedPoint> points) {
    for (int s = 0; s < num_slots; ++s) SlotAt(s).point = -1;
    point_slot.assign(points.size(), -1);
    for (std::size_t p = 0; p < points.size(); ++p) {
      const std::int64_t id = points[p].track_id;
      int found = -1;
      // The tracker tends to keep its order: look at the same index first.
      if (p < Idx(num_slots) && slots[p].track_id == id) {
        found = static_cast<int>(p);
      } else {
        for (int s = 0; s < num_slots; ++s) {
          if (SlotAt(s).track_id == id) {
            found = s;
            break;
          }
        }
      }
      if (found >= 0 && SlotAt(found).point >= 0) continue;  // a track twice: keep the first
      if (found < 0) {
        if (num_slots >= max_slots) continue;  // more tracks than ever expected
        found = num_slots++;
        SlotAt(found) = Slot();
        SlotAt(found).track_id = id;
        std::fill(Candidates(found), Candidates(found) + label_words, 0);
      }
      SlotAt(found).point = static_cast<int>(p);
      point_slot[p] = found;
    }
    int out = 0;
    for (int s = 0; s < num_slots; ++s) {
      if (SlotAt(s).point < 0) continue;
      if (out != s) {
        SlotAt(out) = SlotAt(s);
        std::copy(Candidates(s), Candidates(s) + label_words, Candidates(out));
      }
      point_slot[Idx(SlotAt(out).point)] = out;
      ++out;
    }
    num_slots = out;
    std::fill(label_slot.begin(), label_slot.end(), -1);
    std::fill(label_present.begin(), label_present.end(), 0);
    labelled.clear();
    for (int s = 0; s < num_slots; ++s) {
      const int label = SlotAt(s).label;
      if (label < 0) continue;
      label_slot[Idx(label)] = s;
      // A point without a position keeps its track's label but takes no
      // part this frame.
      if (points[Idx(SlotAt(s).point)].position_in_world_m.allFinite()) {
        label_present[Idx(label)] = 1;
        labelled.push_back(label);
      }
    }
  }

  void Record(std::span<const TrackedPoint> points) {
    history_head = (history_head + 1) % kHistoryFrames;
    history_size = std::min(history_size + 1, kHistoryFrames);
    int& count = history_count[Idx(history_head)];
    count = 0;
    const std::size_t base = Idx(history_head) * Idx(max_slots);
    for (const TrackedPoint& p : points) {
      if (count >= max_slots) break;
      history_ids[base + Idx(count)] = p.track_id;
      history_pos[base + Idx(count)] = p.position_in_world_m;
      ++count;
    }
  }

  // Position of track `id` in the history entry `age` frames back, or null.
  const Eigen::Vector3d* HistoryPosition(int age, std::int64_t id, int hint) const {
    const int e = ((history_head - age) % kHistoryFrames + kHistoryFrames) % kHistoryFrames;
    const int count = history_count[Idx(e)];
    const std::size_t base = Idx(e) * Idx(max_slots);
    if (hint >= 0 && hint < count && history_ids[base + Idx(hint)] == id) {
      return &history_pos[base + Idx(hint)];
    }
    for (int i = 0; i < count; ++i) {
      if (history_ids[base + Idx(i)] == id) return &history_pos[base + Idx(i)];
    }
    return nullptr;
  }

  // The constraint search over the tracks seen throughout the window; labels
  // already held stay with their tracks.
  void TryInitialLabelling(std::int64_t frame) {
    last_attempt_frame = frame;
    if (history_size < kHistoryFrames) return;
    std::vector<int> track_slots;
    std::vector<Eigen::Vector3d> window;  // per track, kWindowFrames
    for (int s = 0; s < num_slots && static_cast<int>(track_slots.size()) < kMaxSearchTracks; ++s) {
      const Slot& slot = SlotAt(s);
      bool everywhere = true;
      for (int k = 0; k < kWindowFrames && everywhere; ++k) {
        const Eigen::Vector3d* p = HistoryPosition(k * kWindowStep, slot.track_id, slot.point);
        everywhere = p != nullptr && p->allFinite();
        if (everywhere) window.push_back(*p);
      }
      if (!everywhere) {
        window.resize(track_slots.size() * kWindowFrames);
        continue;
      }
      track_slots.push_back(s);
    }
    const int num_tracks = static_cast<int>(track_slots.size());
    if (num_tracks < start_count) return;
    std::vector<Eigen::Vector3d> positions(window.size());
    for (int t = 0; t < num_tracks; ++t) {
      for (int k = 0; k < kWindowFrames; ++k) {
        positions[Idx(k) * Idx(num_tracks) + Idx(t)] = window[Idx(t) * kWindowFrames + Idx(k)];
      }
    }
    std::vector<int> fixed(Idx(model.n), -1);
    for (int label = 0; label < model.n; ++label) {
      if (label_slot[Idx(label)] >= 0) fixed[Idx(label)] = InitialSearch::kExcludedLabel;
    }
    for (int t = 0; t < num_tracks; ++t) {
      const int label = SlotAt(track_slots[Idx(t)]).label;
      if (label >= 0) fixed[Idx(label)] = t;
    }
    InitialSearch search(model, num_tracks, std::move(positions), fixed);
    std::vector<int> label_track;
    long nodes = 0;
    const int min_count = std::max(3, (model.n + 1) / 2);
    if (!search.Run(min_count, label_track, nodes)) return;
    int agreed = 0;
    for (const int t : label_track) agreed += t >= 0;
    // Too few agreed labels leave too little for later labelling to build on.
    if (agreed < min_count) return;
    for (int label = 0; label < model.n; ++label) {
      const int t = label_track[Idx(label)];
      if (t >= 0 && fixed[Idx(label)] < 0) Give(track_slots[Idx(t)], label);
    }
    if (!initialised) {
      initialised = true;
      stats.initial_labelling_frame = frame;
    }
  }

  void Give(int s, int label) {
    Slot& slot = SlotAt(s);
    slot.label = label;
    slot.violation_streak = 0;
    slot.candidate_frames = 0;
    slot.proposal = -1;
    slot.proposal_frames = 0;
    slot.probation = false;
    label_slot[Idx(label)] = s;
    labelled.push_back(label);
    label_present[Idx(label)] = 1;
    NoteGiven(slot.track_id, label);
    NoteDoubted(slot.track_id, false);
    ++stats.labels_given;
  }

  void Doubt(Slot& slot) {
    if (slot.probation) return;
    slot.probation = true;
    slot.candidate_frames = 0;
    slot.proposal = -1;
    slot.proposal_frames = 0;
    NoteDoubted(slot.track_id, true);
  }

  // Keeps `labelled` to the labels still held.
  void Withdraw(int s) {
    Slot& slot = SlotAt(s);
    label_slot[Idx(slot.label)] = -1;
    label_present[Idx(slot.label)] = 0;
    labelled.erase(std::remove(labelled.begin(), labelled.end(), slot.label), labelled.end());
    slot.label = -1;
    slot.violation_streak = 0;
    slot.candidate_frames = 0;
    slot.proposal = -1;
    slot.proposal_frames = 0;
    slot.probation = false;
    NoteDoubted(slot.track_id, true);
    ++stats.labels_withdrawn;
  }

  const Eigen::Vector3d& LabelPosition(std::span<const TrackedPoint> points, int label) const {
    return points[Idx(SlotAt(label_slot[Idx(label)]).point)].position_in_world_m;
  }
  bool Clean(int label) const { return violations[Idx(label)] == 0; }
  // Held by a point not in doubt.
  bool Anchor(int label) const {
    return label_present[Idx(label)] && !SlotAt(label_slot[Idx(label)]).probation;
  }

  // Poses segments from clean labelled markers and, in turn, from the joints
  // posed neighbours place (a pass down the tree and back up until nothing
  // changes); then the joints themselves.
  void PoseSegments(std::span<const TrackedPoint> points) {
    std::fill(segment_posed.begin(), segment_posed.end(), 0);
    std::fill(segment_bad.begin(), segment_bad.end(), 0);
    std::fill(used_in_fit.begin(), used_in_fit.end(), 0);
    const auto marker_pos = [&](int, int m) -> const Eigen::Vector3d* {
      return Anchor(m) && Clean(m) ? &LabelPosition(points, m) : nullptr;
    };
    const auto is_posed = [&](int o) { return segment_posed[Idx(o)] != 0; };
    const auto pose_of = [&](int o, int) -> const RigidTransform& {
      return world_from_segment[Idx(o)];
    };
    for (bool progress = true; progress;) {
      progress = false;
      for (int pass = 0; pass < 2; ++pass) {
        for (int i = 0; i < model.num_segments; ++i) {
          const int s = pass == 0 ? i : model.num_segments - 1 - i;
          if (segment_posed[Idx(s)] || segment_bad[Idx(s)]) continue;
          const FitOutcome outcome =
              FitSegment(model, s, 1, marker_pos, is_posed, pose_of, &world_from_segment[Idx(s)],
                         fit_model.data(), fit_world.data());
          if (outcome.fit == Fit::kTooFew) continue;
          if (outcome.fit == Fit::kBad) {
            segment_bad[Idx(s)] = 1;
            if (!outcome.used_joints) {
              // Distances hold but no rotation fits: a mirror-image group.
              for (const int m : model.segment_markers[Idx(s)]) {
                if (marker_pos(0, m) != nullptr) blamed[Idx(m)] = 1;
              }
            }
            continue;
          }
          segment_posed[Idx(s)] = 1;
          progress = true;
          for (const int m : model.segment_markers[Idx(s)]) {
            used_in_fit[Idx(m)] = marker_pos(0, m) != nullptr;
          }
        }
      }
    }
    for (int j = 0; j < model.num_joints; ++j) {
      const int child = model.joint_child[Idx(j)];
      const int parent = model.joint_parent[Idx(j)];
      const bool c = segment_posed[Idx(child)] != 0;
      const bool p = segment_posed[Idx(parent)] != 0;
      joint_known[Idx(j)] = c || p;
      if (!c && !p) continue;
      const Eigen::Vector3d from_child =
          c ? model.JointFrom(j, child, world_from_segment[Idx(child)]) : Eigen::Vector3d::Zero();
      const Eigen::Vector3d from_parent =
          p ? model.JointFrom(j, parent, world_from_segment[Idx(parent)]) : Eigen::Vector3d::Zero();
      if (c && p) {
        // A child posed from this joint agrees with it by construction; two
        // independent poses that disagree leave the joint unknown.
        if ((from_child - from_parent).norm() > model.joint_consistency_m) {
          joint_known[Idx(j)] = 0;
          continue;
        }
        joint_in_world[Idx(j)] = 0.5 * (from_child + from_parent);
      } else {
        joint_in_world[Idx(j)] = c ? from_child : from_parent;
      }
    }
  }

  // A swap: a point is nearer where another one's track was expected than
  // that one is. The tracker may have exchanged the two markers, and right
  // at the swap they are too close for distances to tell: labelled ones are
  // in doubt until the joint solve confirms them, and an unlabelled one's
  // later label will not be handed back to its earlier points (they may be
  // the other marker).
  void CheckSwaps(std::int64_t frame, std::span<const TrackedPoint> points) {
    for (int b = 0; b < num_slots; ++b) {
      Slot& sb = SlotAt(b);
      const Eigen::Vector3d& pb = points[Idx(sb.point)].position_in_world_m;
      if (sb.seen == 0 || !pb.allFinite()) continue;
      const Eigen::Vector3d expected = sb.Predict(frame);
      const double miss = (pb - expected).norm();
      for (int a = 0; a < num_slots; ++a) {
        if (a == b || !((points[Idx(SlotAt(a).point)].position_in_world_m - expected).norm() < miss)) {
          continue;
        }
        for (Slot* slot : {&sb, &SlotAt(a)}) {
          if (slot->label >= 0) {
            Doubt(*slot);
          } else {
            NoteSplit(slot->track_id);
          }
        }
      }
    }
  }

  // Checks the labelled points against each other, the segment poses and
  // joints: a point that breaks constraints goes on probation (not output,
  // not an anchor), and one that keeps breaking them loses its label.
  void Validate(std::span<const TrackedPoint> points) {
    std::fill(violations.begin(), violations.end(), 0);
    std::fill(blamed.begin(), blamed.end(), 0);
    violated_pairs.clear();
    for (std::size_t i = 0; i < labelled.size(); ++i) {
      const int a = labelled[i];
      const Eigen::Vector3d& pa = LabelPosition(points, a);
      for (std::size_t j = i + 1; j < labelled.size(); ++j) {
        const int b = labelled[j];
        const std::size_t k = model.Pair(a, b);
        if (!InRange((pa - LabelPosition(points, b)).norm(), model.lo[k], model.hi[k])) {
          // A point in doubt breaking a distance is its own fault.
          const bool anchors = Anchor(a) && Anchor(b);
          if (anchors || !Anchor(a)) ++violations[Idx(a)];
          if (anchors || !Anchor(b)) ++violations[Idx(b)];
          if (anchors) {
            violated_pairs.emplace_back(a, b);
          } else {
            if (!Anchor(a)) blamed[Idx(a)] = 1;
            if (!Anchor(b)) blamed[Idx(b)] = 1;
          }
        }
      }
    }
    PoseSegments(points);
    // Markers against the joints (not those of the poses they made).
    for (int j = 0; j < model.num_joints; ++j) {
      if (!joint_known[Idx(j)]) continue;
      for (const int m : labelled) {
        const int s = model.marker_segment[Idx(m)];
        if (used_in_fit[Idx(m)] &&
            (s == model.joint_child[Idx(j)] || s == model.joint_parent[Idx(j)])) {
          continue;
        }
        const std::size_t k = model.JointMarker(j, m);
        if (!InRange((LabelPosition(points, m) - joint_in_world[Idx(j)]).norm(), model.jm_lo[k],
                     model.jm_hi[k])) {
          ++violations[Idx(m)];
          blamed[Idx(m)] = 1;
        }
      }
    }
    // A broken pair is blamed on the point with more violations (both when
    // even): a wrong point breaks its distances to many.
    for (const auto& [a, b] : violated_pairs) {
      const int va = violations[Idx(a)], vb = violations[Idx(b)];
      if (va >= vb) blamed[Idx(a)] = 1;
      if (vb >= va) blamed[Idx(b)] = 1;
    }
    for (const int label : labelled) {
      Slot& slot = SlotAt(label_slot[Idx(label)]);
      if (!blamed[Idx(label)]) {
        slot.violation_streak = 0;
        continue;
      }
      ++slot.violation_streak;
      Doubt(slot);
    }
    for (int label = 0; label < model.n; ++label) {
      const int s = label_slot[Idx(label)];
      if (s >= 0 && SlotAt(s).violation_streak >= options.unlabel_after_frames) Withdraw(s);
    }
  }

  // Whether a point at `p` may carry `label` given this frame's clean labels,
  // joints and poses (needs kMinEvidence narrow constraints met): 0 no, 1
  // yes, kExact yes with an exact constraint among them.
  int Fits(const Eigen::Vector3d& p, int label, std::span<const TrackedPoint> points) const {
    int evidence = 0;
    bool exact = false;
    for (const int b : labelled) {
      if (!Anchor(b)) continue;
      const std::size_t k = model.Pair(label, b);
      if (!InRange((p - LabelPosition(points, b)).norm(), model.lo[k], model.hi[k])) return 0;
      evidence += model.evidence[k] != 0;
      exact = exact || model.evidence[k] == kExact;
    }
    for (int j = 0; j < model.num_joints; ++j) {
      if (!joint_known[Idx(j)]) continue;
      const std::size_t k = model.JointMarker(j, label);
      if (!InRange((p - joint_in_world[Idx(j)]).norm(), model.jm_lo[k], model.jm_hi[k])) return 0;
      evidence += model.jm_evidence[k] != 0;
      exact = exact || model.jm_evidence[k] == kExact;
    }
    const int s = model.marker_segment[Idx(label)];
    if (segment_posed[Idx(s)]) {
      const Eigen::Vector3d predicted = world_from_segment[Idx(s)] * model.marker_offset_m[Idx(label)];
      if ((p - predicted).norm() > model.prediction_tolerance_m) return 0;
      evidence += 2;
      exact = true;
    }
    if (evidence < kMinEvidence) return 0;
    return exact ? kExact : 1;
  }

  // The unlabelled tracks' labels solved together: each takes a label from
  // its candidates or none, two of them must keep their pair's distance
  // bounds, and the assignments labelling the most tracks are kept; a track
  // gets the label all of them agree on.
  void JointSearch(int i, int count, std::span<const TrackedPoint> points) {
    if (++joint_nodes > kJointNodeBudget) return;
    const int num = static_cast<int>(joint_tracks.size());
    if (count + (num - i) < joint_best) return;
    if (i == num) {
      // Each label given needs an exact constraint: from the anchors, or a
      // marker of its segment given here too.
      for (int u = 0; u < num; ++u) {
        const int label = joint_value[Idx(u)];
        if (label < 0 || TestBit(Exact(joint_tracks[Idx(u)]), label)) continue;
        bool partner = false;
        for (int v = 0; v < num && !partner; ++v) {
          const int other = joint_value[Idx(v)];
          partner = v != u && other >= 0 &&
                    model.marker_segment[Idx(other)] == model.marker_segment[Idx(label)];
        }
        if (!partner) return;
      }
      if (count > joint_best || joint_solutions == 0) {
        joint_best = count;
        joint_solutions = 1;
        std::copy(joint_value.begin(), joint_value.begin() + num, joint_agreed.begin());
      } else {
        ++joint_solutions;
        for (int u = 0; u < num; ++u) {
          if (joint_agreed[Idx(u)] != joint_value[Idx(u)]) joint_agreed[Idx(u)] = -1;
        }
      }
      return;
    }
    const int s = joint_tracks[Idx(i)];
    const Word* cand = Candidates(s);
    const Eigen::Vector3d& p = points[Idx(SlotAt(s).point)].position_in_world_m;
    for (int label = NextBit(cand, label_words, 0); label >= 0;
         label = NextBit(cand, label_words, label + 1)) {
      if (label_taken[Idx(label)]) continue;
      bool ok = true;
      for (int u = 0; u < i && ok; ++u) {
        const int other = joint_value[Idx(u)];
        if (other < 0) continue;
        const std::size_t k = model.Pair(label, other);
        const double d =
            (p - points[Idx(SlotAt(joint_tracks[Idx(u)]).point)].position_in_world_m).norm();
        ok = InRange(d, model.lo[k], model.hi[k]);
      }
      if (!ok) continue;
      joint_value[Idx(i)] = label;
      label_taken[Idx(label)] = 1;
      JointSearch(i + 1, count + 1, points);
      label_taken[Idx(label)] = 0;
    }
    joint_value[Idx(i)] = -1;
    JointSearch(i + 1, count, points);
  }

  // Unlabelled tracks and tracks on probation: the labels open to them (free,
  // or held by a track on probation) that each fits, narrowed frame by
  // frame, then solved together. A track the solve gives the same label for
  // confirm_frames frames in a row gets it: an unlabelled track is labelled,
  // a track on probation keeps its label or moves to the new one.
  void LabelNewTracks(std::span<const TrackedPoint> points) {
    joint_tracks.clear();
    const auto open = [&](int label) {
      const int holder = label_slot[Idx(label)];
      return holder < 0 || SlotAt(holder).probation;
    };
    int anchors = 0;
    for (const int b : labelled) anchors += Anchor(b);
    for (int s = 0; s < num_slots; ++s) {
      Slot& slot = SlotAt(s);
      if (slot.label >= 0 && !slot.probation) continue;
      Word* cand = Candidates(s);
      const Eigen::Vector3d& p = points[Idx(slot.point)].position_in_world_m;
      // A second point on a labelled marker (a ghost) is not a marker.
      bool duplicate = !p.allFinite();
      for (const int b : labelled) {
        if (duplicate) break;
        duplicate = Anchor(b) && (p - LabelPosition(points, b)).norm() < model.duplicate_radius_m;
      }
      if (duplicate || anchors == model.n) {
        slot.candidate_frames = 0;
        slot.proposal_frames = 0;
        continue;
      }
      const bool fresh = slot.candidate_frames == 0;
      bool any = false;
      Word* exact = Exact(s);
      for (int label = 0; label < model.n; ++label) {
        const int fit = open(label) && (fresh || TestBit(cand, label)) ? Fits(p, label, points) : 0;
        if (fit > 0) {
          SetBit(cand, label);
          any = true;
        } else {
          ClearBit(cand, label);
        }
        if (fit == kExact) {
          SetBit(exact, label);
        } else {
          ClearBit(exact, label);
        }
      }
      if (!any) {
        slot.candidate_frames = 0;
        slot.proposal_frames = 0;
        continue;
      }
      ++slot.candidate_frames;
      if (static_cast<int>(joint_tracks.size()) < kMaxJointTracks) joint_tracks.push_back(s);
    }
    if (joint_tracks.empty()) return;
    // Fewest candidates first.
    std::sort(joint_tracks.begin(), joint_tracks.end(), [&](int a, int b) {
      return PopCount(Candidates(a), label_words) < PopCount(Candidates(b), label_words);
    });
    joint_best = 0;
    joint_solutions = 0;
    joint_nodes = 0;
    JointSearch(0, 0, points);
    const bool complete = joint_nodes <= kJointNodeBudget && joint_solutions > 0;
    // Decisions: confirmations and moves first (they free labels), then the
    // new labels.
    for (std::size_t u = 0; u < joint_tracks.size(); ++u) {
      Slot& slot = SlotAt(joint_tracks[u]);
      const int label = complete ? joint_agreed[u] : -1;
      if (label < 0) {
        slot.proposal = -1;
        slot.proposal_frames = 0;
        continue;
      }
      slot.proposal_frames = slot.proposal == label ? slot.proposal_frames + 1 : 1;
      slot.proposal = label;
      if (slot.proposal_frames < options.confirm_frames || !slot.probation) continue;
      if (label == slot.label) {
        slot.probation = false;
        slot.violation_streak = 0;
        NoteDoubted(slot.track_id, false);
      } else {
        Withdraw(joint_tracks[u]);
        slot.proposal = label;  // keeps its claim for the pass below
        slot.proposal_frames = options.confirm_frames;
      }
    }
    for (std::size_t u = 0; u < joint_tracks.size(); ++u) {
      const Slot& slot = SlotAt(joint_tracks[u]);
      if (slot.label >= 0 || slot.proposal < 0 || slot.proposal_frames < options.confirm_frames) {
        continue;
      }
      if (label_slot[Idx(slot.proposal)] < 0) Give(joint_tracks[u], slot.proposal);
    }
  }

  void Update(std::int64_t frame, std::span<const TrackedPoint> points, std::vector<int>& labels) {
    ++stats.frames;
    Associate(points);
    Record(points);
    const bool few_labelled = static_cast<int>(labelled.size()) * 2 < num_slots;
    if ((!initialised || few_labelled) && num_slots >= start_count &&
        frame - last_attempt_frame >= (initialised ? kReseedFrames : kRetryFrames)) {
      TryInitialLabelling(frame);
    }
    CheckSwaps(frame, points);
    if (initialised) {
      Validate(points);
      LabelNewTracks(points);
    }
    labels.assign(points.size(), -1);
    for (std::size_t p = 0; p < points.size(); ++p) {
      const int s = point_slot[p];
      if (s < 0) continue;
      Slot& slot = SlotAt(s);
      if (slot.label >= 0 && !slot.probation && label_present[Idx(slot.label)]) {
        labels[p] = slot.label;
      }
      if (!points[p].position_in_world_m.allFinite()) continue;
      slot.before_frame = slot.last_frame;
      slot.before_position_m = slot.last_position_m;
      slot.last_frame = frame;
      slot.last_position_m = points[p].position_in_world_m;
      slot.seen = std::min(slot.seen + 1, 2);
    }
    for (const int l : labels) stats.points_unlabelled += l < 0;
  }
};

Labeller::Labeller(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Labeller::Labeller(Labeller&&) noexcept = default;
Labeller& Labeller::operator=(Labeller&&) noexcept = default;
Labeller::~Labeller() = default;

Result<Labeller> Labeller::Create(const MarkerSet& set, const LabellingOptions& options) {
  MOCAP_RETURN_IF_ERROR(ValidateMarkerSet(set));
  MOCAP_RETURN_IF_ERROR(ValidateLabellingOptions(options));
  auto impl = std::make_unique<Impl>();
  impl->Init(set, options);
  return Labeller(std::move(impl));
}

void Labeller::Update(std::int64_t frame, std::span<const TrackedPoint> points,
                      std::vector<int>& labels) {
  impl_->Update(frame, points, labels);
}

int Labeller::TrackLabel(std::int64_t track_id) const { return impl_->GetTrackLabel(track_id); }

const LabellingStats& Labeller::stats() const { return impl_->stats; }

}  // namespace mocap::reconstruct
