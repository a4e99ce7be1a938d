// Labelling tracked markers against the marker-set model. Cues: markers on
// one segment keep their distances (rigid groups, tight tolerance); markers
// on neighbouring segments stay within the range of distances their joint
// allows (the distance of each to the joint centre bounds it; further apart,
// the chain of segments between them does). A segment with three points
// (markers, or joint centres its posed neighbours place) is posed by a
// rigid fit, which checks a group's chirality, places its joints and
// predicts its missing markers.
// The first labelling waits for a window of frames with most markers tracked
// throughout and solves the assignment by backtracking over these
// constraints in every frame of the window (a moving start works as well as
// a static one): most constrained label first, branch and bound on the
// number of tracks labelled, and only labels every best assignment agrees
// on are given.
// Later, new tracks (a marker back after a gap, or a track broken by the
// tracker) are labelled together: each may take the free labels whose
// constraints it meets in every frame since it appeared, the tracks' labels
// must fit each other too, and a track gets a label when every best joint
// assignment gives it that label for confirm_frames frames in a row: rather
// unlabelled than wrong. A labelled track that breaks its constraints, or
// that a swap may have exchanged with another (one is nearer where the
// other was expected than that one is), is in doubt: not output until the
// same solve gives it its label again (or another: it moves), and withdrawn
// when it keeps breaking them.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "mocap/core/status.h"
#include "mocap/reconstruct/marker_set.h"
#include "mocap/reconstruct/tracker.h"

namespace mocap::reconstruct {

struct LabellingOptions {
  // Allowed |distance - model distance| within a rigid group, metres
  // (skin motion on real subjects is a few mm).
  double rigid_tolerance_m = 0.006;
  // Slack added to the joint-allowed distance range between markers on
  // neighbouring segments, metres.
  double joint_tolerance_m = 0.015;
  // The first labelling is tried once this share of the set's markers are
  // tracked in one frame, (0, 1].
  double start_fraction = 0.75;
  // A new track is labelled after this many frames of consistent fit.
  int confirm_frames = 3;
  // A labelled track breaking a constraint in this many consecutive frames
  // loses its label (from the first it is not output).
  int unlabel_after_frames = 4;
};
Status ValidateLabellingOptions(const LabellingOptions& options);

struct LabellingStats {
  std::int64_t frames = 0;
  std::int64_t initial_labelling_frame = -1;  // -1 while not done
  std::int64_t labels_given = 0;
  std::int64_t labels_withdrawn = 0;  // swaps and violations resolved by taking a label away
  std::int64_t points_unlabelled = 0; // points output without a label
};

class Labeller {
 public:
  // Fails on an invalid marker set or options.
  static Result<Labeller> Create(const MarkerSet& set, const LabellingOptions& options);
  Labeller(Labeller&&) noexcept;
  Labeller& operator=(Labeller&&) noexcept;
  ~Labeller();

  // Frames in order. Replaces `labels` with one entry per point: the marker
  // index in the set, or -1 (not labelled). At any frame a label is on at
  // most one point, and a track keeps its label until it ends or loses it.
  void Update(std::int64_t frame, std::span<const TrackedPoint> points, std::vector<int>& labels);

  // The label track `track_id` had when last seen (or has now), -1 if none
  // or unknown: offline reconstruction gives a track's earlier, unlabelled
  // samples this label where it is free. Also -1 for a track whose label was
  // in doubt when last seen, and for one that may have shown two markers
  // (it carried two labels, or a swap touched it before it had one): its
  // earlier samples may be the other marker.
  int TrackLabel(std::int64_t track_id) const;

  const LabellingStats& stats() const;

 private:
  struct Impl;
  explicit Labeller(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace mocap::reconstruct
