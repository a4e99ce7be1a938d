// Extrinsic rig calibration from a wand wave (or one waved marker): an
// initial rig from pairwise essential matrices over a spanning tree of the
// cameras chosen by shared observations, then one bundle adjustment (Ceres)
// over all cameras, with a robust loss and outlier rejection in rounds of
// shrinking thresholds. The first camera fixes the gauge: the solved world
// frame is its camera frame until the floor step moves it.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "mocap/calib/camera_model.h"
#include "mocap/calib/observations.h"
#include "mocap/calib/rig.h"
#include "mocap/calib/wand.h"
#include "mocap/core/ids.h"
#include "mocap/core/status.h"
#include "mocap/core/termination.h"

namespace mocap::calib {

struct SolveProgress {
  int round = 0;        // outlier-rejection round, from 1
  int rounds = 0;       // rounds planned
  int iteration = 0;    // Ceres iteration within the round
  double cost = 0.0;    // Ceres cost (0.5 sum of squared robustified residuals)
  double rms_px = 0.0;  // RMS reprojection error of the round's inliers, at round end (else 0)
  std::string stage;    // "init", "solve", "round done"
};

struct RigSolveOptions {
  // Refine fx, fy, cx, cy of every camera (otherwise fixed at the initial
  // models, e.g. from `mocap calibrate intrinsics`).
  bool refine_intrinsics = false;
  // Refine distortion k1 k2 p1 p2 k3, one set per lens group.
  bool refine_distortion = false;
  // Lens group per camera (cameras with the same lens share distortion);
  // empty = every camera its own group.
  std::vector<int> lens_groups;
  // Outlier thresholds, pixels, one round each: observations whose
  // reprojection error exceeds the round's threshold after it are flagged
  // and left out of the next. The last round's threshold is also at least
  // `outlier_sigmas` times the inliers' RMS error.
  std::vector<double> round_thresholds_px = {10.0, 4.0, 2.0};
  double outlier_sigmas = 5.0;
  // Scale of the Cauchy robust loss, pixels.
  double robust_loss_px = 1.0;
  int max_iterations = 100;  // per round
  // A solve whose inliers reproject worse than this (RMS, pixels) has not
  // found the rig (wrong intrinsics, a bent wand): an error, no rig. Good
  // calibrations are at the detection noise, a few tenths of a pixel.
  double max_inlier_rms_px = 1.5;
  // A camera needs this many frames of identified prop (after outliers) to
  // be calibrated; fewer is an error naming it.
  int min_frames_per_camera = 20;
  // Single-marker mode only: the solve fixes the scale so that the centres of
  // cameras `scale_cameras` are `scale_distance_m` apart; without it the
  // scale is arbitrary (distance of first two tree cameras = 1 m) and the
  // floor step must set it.
  std::optional<std::pair<int, int>> scale_cameras;
  double scale_distance_m = 0.0;
  // Ceres threads; 0 = hardware concurrency. With more than one Ceres sums
  // in thread order and results differ run to run in the last digits; one is
  // as fast for a few cameras and gives bit-identical rig files.
  int threads = 1;
  std::function<void(const SolveProgress&)> progress;  // called from the solving thread
};
Status ValidateRigSolveOptions(const RigSolveOptions& options, int camera_count);

struct CameraCalibrationQuality {
  CameraId id;
  std::int64_t frames = 0;        // frames with the prop identified (inliers)
  std::int64_t observations = 0;  // marker observations given
  std::int64_t inliers = 0;
  std::int64_t outliers = 0;         // flagged by the bundle adjustment
  double rms_reprojection_px = 0.0;  // inliers
  // Fraction of an 8x8 grid over the image holding at least one inlier.
  double coverage_fraction = 0.0;
};

enum class CalibrationGrade { kExceptional, kExcellent, kGreat, kGood, kFair, kPoor, kUngraded };
// "exceptional", ..., "poor", "ungraded (no scale)".
std::string_view CalibrationGradeName(CalibrationGrade grade);

struct RigCalibrationResult {
  Rig rig;             // solved cameras, in input order; quality and provenance filled
  bool metric = true;  // false: single-marker mode without scale
  std::vector<CameraCalibrationQuality> cameras;
  // Per input observation, in input order.
  std::vector<Eigen::Vector2d> residual_px;  // projected - observed (final solve)
  std::vector<bool> outlier;
  double rms_reprojection_px = 0.0;  // all inliers
  // Mean distance of inlier rays from the point triangulated from them
  // (each marker of each frame seen by >= 2 cameras), millimetres.
  double mean_ray_error_mm = 0.0;
  // Wand mode: distance of the end markers triangulated freely (not from the
  // solved wand pose) per frame seen by >= 2 cameras.
  std::optional<double> wand_length_nominal_mm;
  std::optional<double> wand_length_mean_mm;
  std::optional<double> wand_length_std_mm;
  std::int64_t frames_used = 0;  // frames with a solved wand pose or point
  int rounds = 0;
  int iterations = 0;                                 // Ceres iterations, all rounds
  double solve_seconds = 0.0;                         // initialisation + all rounds, wall clock
  Termination termination = Termination::kConverged;  // of the last round's solve
  CalibrationGrade grade = CalibrationGrade::kUngraded;
  std::vector<std::string> warnings;  // e.g. "camera sim-3: 34 frames only"
  // "wand: 6 cameras, 2950 frames, 3 rounds, 41 iterations (converged);
  // reprojection RMS 0.102 px, ray error 0.35 mm, grade excellent".
  std::string BriefReport() const;
};

// Grades a calibration the way vendors do, from the mean ray error and wand
// length spread: exceptional (< 0.3 mm), excellent (< 0.6), great (< 1.0),
// good (< 1.5), fair (< 3.0), poor. Without a wand only the ray error
// counts; without a metric scale there is no grade (kUngraded).
CalibrationGrade GradeCalibration(double mean_ray_error_mm,
                                  std::optional<double> wand_length_std_mm);

// `cameras`: ids and initial models (intrinsics; poses are not used) of the
// rig's cameras; observation camera indices refer to this list.
// `observations`: the wand's markers per frame and camera (IdentifyWand).
// Fails, naming the camera, when a camera has too few frames or shares no
// frames with the others, when the initialisation finds no consistent
// geometry (e.g. wrong wand lengths: the pairwise scales disagree), or when
// the solve does not converge.
Result<RigCalibrationResult> CalibrateRigFromWand(std::span<const RigCamera> cameras,
                                                  std::span<const MarkerObservation> observations,
                                                  const WandGeometry& wand,
                                                  const RigSolveOptions& options = {});

// Single-marker mode: every observation is marker 0, one free 3-D point per
// frame. Scale from options.scale_cameras/scale_distance_m, else arbitrary
// (result.metric = false).
Result<RigCalibrationResult> CalibrateRigFromPoints(std::span<const RigCamera> cameras,
                                                    std::span<const MarkerObservation> observations,
                                                    const RigSolveOptions& options = {});

// Figures of a rig measured on prop observations by free triangulation (each
// marker of each frame from every camera seeing it, >= 2): mean ray error and,
// with a wand, the spread of the end-to-end length. Run on the true rig with
// the same detections it gives the floor the detection noise alone sets.
struct PropFigures {
  double mean_ray_error_mm = 0.0;
  std::optional<double> wand_length_mean_mm;
  std::optional<double> wand_length_std_mm;
  std::int64_t frames = 0;  // frames with at least one triangulated marker
};
// `use`: per observation, whether to use it (empty = all); `wand` may be null
// (single marker).
PropFigures MeasurePropFigures(const Rig& rig, std::span<const MarkerObservation> observations,
                               const WandGeometry* wand, std::span<const bool> use = {});

// Single-marker input from blob frames: one observation per camera and frame
// where the camera saw exactly one blob (others skipped).
std::vector<MarkerObservation> SingleMarkerObservations(std::span<const BlobFrame> frames);

// The cameras to calibrate, with their initial models taken from `models`
// (a rig file's cameras; their poses are not used: cam_from_world is set to
// identity). With `ids` empty: every camera of `models`. Else one camera per
// id, in order: its own model, or, when `models` holds a single camera not
// named among the ids (from `mocap calibrate intrinsics`), that model for
// every id (`*one_model_for_all` is then set true). A camera without a model
// is a NotFound error naming it and `models_name` (e.g. the file).
Result<std::vector<RigCamera>> InitialCameras(const Rig& models, std::span<const CameraId> ids,
                                              std::string_view models_name,
                                              bool* one_model_for_all);

}  // namespace mocap::calib
