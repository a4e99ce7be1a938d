#include "mocap/reconstruct/labelling.h"

#include <Eigen/Dense>
#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <optional>
#include <unordered_map>
#include <utility>
#include <vector>

#include "labelling_internal.h"

namespace mocap::reconstruct {
namespace {

// The parts shared with labelling_model.cc and labelling_search.cc.
using namespace labelling_internal;  // NOLINT(google-build-using-namespace)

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
      const double steps =
          static_cast<double>(frame - last_frame) / static_cast<double>(last_frame - before_frame);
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
  std::vector<Word> candidates;     // per slot, label_words words
  std::vector<Word> exact_support;  // per slot: candidates with an exact constraint this frame
  std::vector<int> point_slot;
  std::vector<int> label_slot;      // slot holding each label, or -1
  std::vector<int> labelled;        // labels held by points with a position this frame
  std::vector<char> label_present;  // per label: in `labelled`
  std::vector<int> violations;      // per label, this frame
  std::vector<char> blamed;         // per label: a violation that is its own
  std::vector<char> used_in_fit;    // per label: its segment's pose used it
  std::vector<std::pair<int, int>> violated_pairs;
  // Segment poses and joint positions this frame.
  std::vector<char> segment_posed, segment_bad;
  std::vector<RigidTransform> world_from_segment;
  std::vector<char> joint_known;
  std::vector<Eigen::Vector3d> joint_in_world;
  std::vector<Eigen::Vector3d> fit_model, fit_world;
  // Joint solve of the unlabelled tracks.
  std::vector<int> joint_tracks;  // slots
  std::vector<int> joint_value;   // per joint track: label or -1
  std::vector<int> joint_agreed;  // per joint track
  std::vector<char> label_taken;  // per label, during the solve
  int joint_best = 0;
  int joint_solutions = 0;
  int joint_nodes = 0;

  // Recent frames for the first labelling: ring of kHistoryFrames.
  std::vector<int> history_count;
  std::vector<std::int64_t> history_ids;     // kHistoryFrames x max_slots
  std::vector<Eigen::Vector3d> history_pos;  // same
  int history_head = -1;                     // newest entry
  int history_size = 0;

  // Track id -> what TrackLabel says: the label + 1 (0: none), and flags.
  // Ids are dense from 0 in practice; others go to the map.
  static constexpr std::uint32_t kDoubted = 1u << 30;  // on probation or withdrawn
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
      if (label_slot[Idx(label)] >= 0) fixed[Idx(label)] = kExcludedLabel;
    }
    for (int t = 0; t < num_tracks; ++t) {
      const int label = SlotAt(track_slots[Idx(t)]).label;
      if (label >= 0) fixed[Idx(label)] = t;
    }
    std::vector<int> label_track;
    long nodes = 0;
    const int min_count = std::max(3, (model.n + 1) / 2);
    if (!RunInitialSearch(model, num_tracks, std::move(positions), fixed, min_count, label_track,
                          nodes)) {
      return;
    }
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
        if (a == b ||
            !((points[Idx(SlotAt(a).point)].position_in_world_m - expected).norm() < miss)) {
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
      const Eigen::Vector3d predicted =
          world_from_segment[Idx(s)] * model.marker_offset_m[Idx(label)];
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
    CollectJointTracks(points);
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
    DecideProposals(complete);
  }

  // The tracks for the joint solve (joint_tracks), each with its candidate
  // and exact labels narrowed by this frame.
  void CollectJointTracks(std::span<const TrackedPoint> points) {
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
  }

  // Decisions on the joint solve's labels (none unless `complete`):
  // confirmations and moves first (they free labels), then the new labels.
  void DecideProposals(bool complete) {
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
