// The calibration quality report: per camera RMS reprojection error and
// observation count, mean ray error, wand length against nominal, the grade,
// and a coverage picture per camera (where in the image the prop was seen),
// written as Markdown + PNG and as JSON.
#pragma once

#include <cstdint>
#include <filesystem>
#include <nlohmann/json_fwd.hpp>
#include <span>
#include <string>
#include <vector>

#include "mocap/calib/observations.h"
#include "mocap/calib/rig_calibration.h"
#include "mocap/calib/wand_identification.h"
#include "mocap/core/ids.h"
#include "mocap/core/status.h"

namespace mocap::calib {

// The report's figures as JSON (what `--json` prints and report.json holds).
nlohmann::json CalibrationReportJson(const RigCalibrationResult& result);

// The summary `mocap calibrate wand|points` prints: the per-camera table
// (frames, inliers, outliers, RMS, coverage), the figures, the grade, and a
// line per warning.
std::string CalibrationSummaryText(const RigCalibrationResult& result);

// Per camera (`ids`, in the identification's camera order): frames,
// identified, too_few_blobs, no_wand, ambiguous, too_many_blobs.
nlohmann::json WandIdentificationJson(const WandIdentification& found,
                                      std::span<const CameraId> ids);
// "camera sim-0: wand found in 950 of 1000 frames (3 ambiguous, 47 without
// the wand)", one line per camera.
std::string WandIdentificationText(const WandIdentification& found, std::span<const CameraId> ids);

// Markdown text of the report; `coverage_images` are file names relative to
// the Markdown file, one per camera (empty: no pictures linked).
std::string CalibrationReportMarkdown(const RigCalibrationResult& result,
                                      std::span<const std::string> coverage_images);

// Coverage picture of one camera: the image area (scaled to at most
// `max_width_px` wide) with inlier observations as green dots, outliers red,
// the 8x8 coverage grid shaded where empty. Written as PNG.
// `observations` are the ones `result` was solved from (result.outlier
// flags them in order); `camera` indexes result.rig.cameras.
struct CoverageImage {
  int width_px = 0;
  int height_px = 0;
  std::vector<std::uint8_t> rgb;  // 8-bit R, G, B per pixel, rows top first
};
Result<CoverageImage> RenderCoverageImage(const RigCalibrationResult& result, int camera,
                                          std::span<const MarkerObservation> observations,
                                          int max_width_px = 640);
Status WriteCoverageImage(const RigCalibrationResult& result, int camera,
                          std::span<const MarkerObservation> observations,
                          const std::filesystem::path& png_path, int max_width_px = 640);

// Writes report.md, report.json and coverage_<camera id>.png into `dir`
// (created if missing; existing report files are replaced).
Status WriteCalibrationReport(const RigCalibrationResult& result,
                              std::span<const MarkerObservation> observations,
                              const std::filesystem::path& dir);

}  // namespace mocap::calib
