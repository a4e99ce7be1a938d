// Checks every take-level pass makes of its input (reconstruction.cc,
// rigid_body_take.cc).
#pragma once

#include <span>

#include "mocap/calib/observations.h"
#include "mocap/calib/rig.h"
#include "mocap/core/status.h"

namespace mocap::reconstruct::internal {

// One time per frame set, at least one set, a positive rate, frame numbers
// increasing, camera indices in the rig.
Status CheckTake(const calib::Rig& rig, std::span<const calib::BlobFrame> frames,
                 std::span<const double> times_s, double frame_rate_hz);

}  // namespace mocap::reconstruct::internal
