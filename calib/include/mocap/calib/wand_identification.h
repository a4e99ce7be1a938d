// Finds the wand in each camera's blobs: a set of collinear blobs whose
// spacing ratios match the wand's, ordered end to end. Under perspective the
// order of points along a line is kept but their spacing ratios are not, so
// the test allows the ratios to stretch and refuses frames where both
// orientations fit about as well.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "mocap/calib/observations.h"
#include "mocap/calib/wand.h"

namespace mocap::calib {

struct WandIdentificationOptions {
  // Largest distance of an inner marker from the line through the two end
  // markers: this many pixels plus `line_tolerance_fraction` of the image
  // length of the wand.
  double line_tolerance_px = 1.5;
  double line_tolerance_fraction = 0.01;
  double min_image_length_px = 10.0;  // shorter wand images are too foreshortened
  // Largest |log(image ratio / nominal ratio)| of consecutive spacings
  // accepted (perspective stretches them); the other orientation must fit
  // worse by at least `orientation_margin` in the same log units.
  double max_log_ratio_error = 0.45;
  double orientation_margin = 0.25;
  // Frames with more blobs than this in one camera are skipped for that
  // camera (too many candidates; likely reflections).
  int max_blobs = 12;
};

struct WandIdentificationStats {
  std::int64_t frames = 0;       // frames this camera delivered
  std::int64_t identified = 0;   // frames with the wand found
  std::int64_t too_few = 0;      // fewer blobs than wand markers
  std::int64_t no_wand = 0;      // blobs, but no collinear set fitting the wand
  std::int64_t ambiguous = 0;    // several sets fit, or both orientations fit
  std::int64_t too_many = 0;     // more than max_blobs
};

struct WandIdentification {
  // Marker observations in wand order (marker 0 = the end at position 0),
  // only from frames where the wand was identified in that camera.
  std::vector<MarkerObservation> observations;
  std::vector<WandIdentificationStats> cameras;  // per camera index
};

// `camera_count`: number of cameras in the rig (views name indices below it).
WandIdentification IdentifyWand(std::span<const BlobFrame> frames, int camera_count,
                                const WandGeometry& wand,
                                const WandIdentificationOptions& options = {});

}  // namespace mocap::calib
