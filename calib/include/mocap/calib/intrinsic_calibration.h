// Intrinsic calibration of one camera from images of a chessboard or ChArUco
// board, with OpenCV: corners refined to sub-pixel, calibrateCamera, per-view
// errors, rejection of bad views (and a re-solve without them), and a check
// that the corner order is consistent between views (a chessboard whose
// detected order flips by 180 degrees gives a fine RMS but wrong poses).
#pragma once

#include <filesystem>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "mocap/calib/camera_model.h"
#include "mocap/core/status.h"
#include "mocap/core/termination.h"

namespace mocap::calib {

struct CalibrationPattern {
  enum class Kind { kChessboard, kCharuco };
  Kind kind = Kind::kChessboard;
  // Chessboard: inner corners per row (columns) and per column (rows).
  // ChArUco: squares per row and per column.
  int columns = 9;
  int rows = 6;
  double square_m = 0.025;
  double marker_m = 0.0;                   // ChArUco marker side; 0 = 0.75 of the square
  std::string dictionary = "DICT_4X4_50";  // ChArUco: an OpenCV predefined dictionary
};

// "chessboard:9x6" or "charuco:5x7" / "charuco:5x7:DICT_5X5_100"; the square
// size comes separately (`square_mm`). Errors say what form is expected.
Result<CalibrationPattern> ParseCalibrationPattern(std::string_view text, double square_mm);

struct IntrinsicOptions {
  // cornerSubPix half window (OpenCV's winSize); OpenCV's own test uses 5.
  int corner_window_px = 5;
  bool rational_model = false;  // k4-k6 too
  bool fix_aspect_ratio = false;
  bool zero_tangential = false;
  // Views whose RMS error exceeds max(max_view_rms_px, view_rms_sigmas x the
  // median view RMS) are rejected and the camera solved again without them.
  double max_view_rms_px = 1.0;
  double view_rms_sigmas = 3.0;
  int min_views = 3;
};

struct ViewReport {
  std::filesystem::path image;
  bool pattern_found = false;
  int corners = 0;
  double rms_px = 0.0;  // after the final solve (0 when not used)
  bool rejected = false;
  // Why not used ("no pattern", "rms 2.3 px"), or a note on a used view whose
  // corners were reordered ("corner order flipped, reordered").
  std::string reason;
};

struct IntrinsicResult {
  CameraModel model;
  double rms_px = 0.0;  // OpenCV's RMS over all used views
  int views_used = 0;
  std::vector<ViewReport> views;  // input order
  // OpenCV's Levenberg-Marquardt stops at its tolerance or after 30
  // iterations without saying which; a solve that gives a finite error and a
  // valid camera counts as converged, one that does not is a NotConverged
  // error instead of a result.
  Termination termination = Termination::kConverged;
  // "12 of 14 views (1 rejected), RMS 0.231 px (converged); 640x480 px,
  // fx 600.1 fy 600.3 px".
  std::string BriefReport() const;
};

// Reads every image (grey or colour), finds the pattern, calibrates. Fails
// when an image cannot be read (naming it), when images differ in size, or
// when fewer than min_views views have the pattern.
Result<IntrinsicResult> CalibrateIntrinsics(std::span<const std::filesystem::path> images,
                                            const CalibrationPattern& pattern,
                                            const IntrinsicOptions& options = {});

}  // namespace mocap::calib
