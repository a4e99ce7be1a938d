// Paints an analysis figure (mocap/core/analysis/report_figures.h) with
// OpenCV and writes it as a PNG.
#pragma once

#include <string>

#include "mocap/core/analysis/report_figures.h"

namespace mocap::apps {

// False when the image cannot be written.
bool WriteFigurePng(const analysis::Figure& figure, const std::string& path);

}  // namespace mocap::apps
