#include "take_detections.h"

#include <iostream>

namespace mocap::apps {

void PrintTakeWarnings(const TakeDetections& detections, const std::string& command) {
  for (const std::string& warning : detections.warnings) {
    std::cerr << command << ": warning: " << warning << "\n";
  }
}

}  // namespace mocap::apps
