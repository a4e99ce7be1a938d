// The 2-D detections of a take (simulators/take_detections.h) as the
// commands use them, and how they show the take's damage.
#pragma once

#include <string>

#include "mocap/simulators/take_detections.h"

namespace mocap::apps {

using simulators::DetectTakeFrames;
using simulators::LoadDetectionsCsv;
using simulators::LoadTakeDetections;
using simulators::TakeCameraOrder;
using simulators::TakeDetections;
using simulators::ToBlobFrames;

// Prints `detections.warnings` to stderr as "<command>: warning: ...".
void PrintTakeWarnings(const TakeDetections& detections, const std::string& command);

}  // namespace mocap::apps
