// The marker-file (TRC, C3D) branches of `mocap info` and `mocap convert`.
#pragma once

#include <string>

#include "motion_input.h"

namespace mocap::apps {

int RunMarkerInfo(const MotionFileArg& in, bool json);
// TRC/C3D -> TRC/C3D by the output's extension. Without --units
// (`units_given` false) the output keeps the input's unit where it can (cm,
// m), else millimetres. `htr_options_given`: --euler-order or --radians.
int RunMarkerConvert(const MotionFileArg& in, const std::string& out, const std::string& unit,
                     bool units_given, bool htr_options_given, bool json);

}  // namespace mocap::apps
