// Exact comparison of marker trajectories, as the file round-trip tests
// need it: the same names, timing and bit-identical coordinates (NaN equal
// to NaN), the first few differing samples reported.
#pragma once

#include "mocap/reconstruct/marker_trajectories.h"

namespace mocap::testing {

// Bit-identical, NaN equal to NaN.
bool SameDouble(double a, double b);

// GoogleTest failures for every difference; the up axis only when
// `compare_up_axis` (TRC records none).
void ExpectIdenticalTrajectories(const reconstruct::MarkerTrajectories& a,
                                 const reconstruct::MarkerTrajectories& b, bool compare_up_axis);

}  // namespace mocap::testing
