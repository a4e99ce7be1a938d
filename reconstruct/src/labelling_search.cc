// The labeller's first labelling: a constraint search over the tracks of a
// window of frames.
#include <Eigen/Dense>
#include <algorithm>
#include <limits>
#include <utility>
#include <vector>

#include "labelling_internal.h"

namespace mocap::reconstruct::labelling_internal {
namespace {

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
          [&](int o) { return Posed(o); },
          [&](int o, int k) -> const RigidTransform& { return Pose(o, k); },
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
          if (!InRange(d, m_.jj_lo[m_.JointJoint(j, q)], m_.jj_hi[m_.JointJoint(j, q)]))
            return false;
        }
        for (int b = 0; b < m_.n; ++b) {
          const int t = assigned_[Idx(b)];
          if (t < 0 || m_.marker_segment[Idx(b)] == s) continue;
          const double d = (Pos(k, t) - joint).norm();
          if (!InRange(d, m_.jm_lo[m_.JointMarker(j, b)], m_.jm_hi[m_.JointMarker(j, b)]))
            return false;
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
            ok =
                (pose * m_.marker_offset_m[Idx(b)] - Pos(k, t)).norm() <= m_.prediction_tolerance_m;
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
    int nonempty = 0;
    const int a = MostConstrainedLabel(depth, nonempty);
    if (a < 0) {
      RecordSolution(assigned_count);
      return;
    }
    // Bound: every label still possible, but no more than the tracks left.
    const int bound = assigned_count + std::min(nonempty, PopCount(union_.data(), w_));
    if (bound < best_count_) return;

    const int num_values = OrderValues(depth, a);
    const std::pair<int, int>* values = values_.data() + Idx(depth) * Idx(t_);
    for (int v = 0; v < num_values; ++v) {
      const int t = values[v].second;
      NarrowDomains(depth, a, t);
      assigned_[Idx(a)] = t;
      if (PoseCheck(depth + 1, a)) Search(depth + 1, assigned_count + 1);
      Unpose(depth + 1);
      assigned_[Idx(a)] = kUnassigned;
      if (aborted_) return;
    }
    if (fixed_[Idx(a)] >= 0) return;  // a label already given is not dropped
    // "Missing": a's domain goes, the others stay.
    const int n = m_.n;
    std::copy(Domain(depth, 0), Domain(depth, 0) + Idx(n) * Idx(w_), Domain(depth + 1, 0));
    assigned_[Idx(a)] = kMissing;
    Search(depth + 1, assigned_count);
    assigned_[Idx(a)] = kUnassigned;
  }

  // Most constrained unassigned label first; ties to the larger rigid
  // group. -1 when every label is assigned. Leaves the union of the open
  // domains in union_ and counts the nonempty ones.
  int MostConstrainedLabel(int depth, int& nonempty) {
    int best = -1, best_size = std::numeric_limits<int>::max();
    nonempty = 0;
    union_.assign(Idx(w_), 0);
    for (int a = 0; a < m_.n; ++a) {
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
    return best;
  }

  // Label a's tracks into values_ at `depth`, in order of the labels they
  // leave without a track (fewest first): a right track for one marker of a
  // rigid group leaves the rest of the group theirs, a wrong one empties
  // their domains. Finding the best assignment early lets the bound prune
  // the rest. Returns how many.
  int OrderValues(int depth, int a) {
    const int n = m_.n;
    std::pair<int, int>* values = values_.data() + Idx(depth) * Idx(t_);
    int num_values = 0;
    for (int t = NextBit(Domain(depth, a), w_, 0); t >= 0;
         t = NextBit(Domain(depth, a), w_, t + 1)) {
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
    return num_values;
  }

  // The domains at depth + 1 once label a takes track t.
  void NarrowDomains(int depth, int a, int t) {
    for (int b = 0; b < m_.n; ++b) {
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
  std::vector<int> posed_at_;          // per segment: the depth it was posed at, -1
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

bool RunInitialSearch(const Model& model, int num_tracks, std::vector<Eigen::Vector3d> positions,
                      std::vector<int> fixed, int min_count, std::vector<int>& label_track,
                      long& nodes) {
  InitialSearch search(model, num_tracks, std::move(positions), std::move(fixed));
  return search.Run(min_count, label_track, nodes);
}

}  // namespace mocap::reconstruct::labelling_internal
