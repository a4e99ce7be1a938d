// Gap filling and smoothing of labelled trajectories. Filled samples are
// flagged SampleSource::kFilled, never passed off as measured.
#pragma once

#include <cstdint>

#include "mocap/core/status.h"
#include "mocap/reconstruct/marker_set.h"
#include "mocap/reconstruct/marker_trajectories.h"

namespace mocap::reconstruct {

struct GapFillOptions {
  // Longest gap filled, frames; longer gaps stay missing.
  int max_gap_frames = 24;
  // Fill from rigid neighbours first: when at least three other markers of
  // the marker's segment are measured, the segment's pose (fitted to them
  // from the marker-set model) places the marker, at the offset in the
  // segment the data shows around the gap (averaged over the support frames
  // each side, blended across the gap; the model's offset without them).
  bool rigid_neighbours = true;
  // Otherwise a cubic spline through this many samples on each side (fewer
  // near ends of data; gaps at the start or end are not filled).
  int spline_support_frames = 4;
};
Status ValidateGapFillOptions(const GapFillOptions& options);

struct GapFillStats {
  std::int64_t filled_rigid = 0;
  std::int64_t filled_spline = 0;
  std::int64_t gaps_left = 0;  // gaps too long, at the ends or without support, left (partly) missing
};

// Fills gaps in `trajectories` in place. `set` (may be null) gives the rigid
// groups: marker names are matched to the set's by name. Sets `source`
// (creating it as kMeasured/kMissing if empty) to kFilled for filled samples;
// residual and camera mask of filled samples are -1 and 0.
Result<GapFillStats> FillGaps(MarkerTrajectories& trajectories, const MarkerSet* set,
                              const GapFillOptions& options = {});

// Zero-phase low-pass filter (second-order Butterworth run forwards and
// backwards) over each run of consecutive present samples; runs shorter
// than a period of the cutoff are left alone. cutoff_hz in (0, rate / 2) is
// the -3 dB point of the combined response (each pass is tuned higher, as
// Winter's correction does). Runs are extended by reflection at both ends
// so they keep their level and slope; sources are kept.
Status LowPassFilter(MarkerTrajectories& trajectories, double cutoff_hz);

}  // namespace mocap::reconstruct
