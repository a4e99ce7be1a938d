#include "mocap/calib/rig_calibration.h"

#include <ceres/ceres.h>
#include <ceres/product_manifold.h>
#include <ceres/rotation.h>
#include <fmt/format.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <map>
#include <memory>
#include <numeric>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <set>
#include <thread>
#include <utility>

#include "mocap/calib/geometry.h"

namespace mocap::calib {
namespace {

using Clock = std::chrono::steady_clock;

// A pair of cameras needs this many shared frames (wand) or points (single
// marker) for its essential matrix: 5 points determine it, the rest make
// RANSAC and the pose reliable.
constexpr int kMinSharedFramesWand = 8;
constexpr int kMinSharedPoints = 20;
// Weight of the soft scale constraint of single-marker mode, per metre of
// error, against residuals in pixels: stiff enough to hold the gauge,
// well-conditioned for the solver.
constexpr double kScaleConstraintWeight = 1e4;
// Inner wand markers measured at a fraction of the wand length differing from
// the file's by more than this mean the wand file does not fit the wand.
constexpr double kMaxWandRatioError = 0.03;
constexpr int kCoverageGrid = 8;
// More outliers than this share of the observations means the solve found
// no rig the data agree on.
constexpr double kMaxOutlierShare = 0.25;
// Lost sync: a frame offset whose pairing has a median epipolar error below
// this share of the recorded pairing's, when that one is clearly above the
// noise (pixels).
constexpr double kSyncOffsetRatio = 0.5;
constexpr double kSyncOffsetMinErrorPx = 0.3;

// OpenCV's distortion in a form Ceres can differentiate (the formula of
// camera_model.h); k4-k6 are held fixed.
template <typename T>
void ProjectNormalized(const T* intrinsics, const T* distortion, const double* rational, const T& x,
                       const T& y, T* u, T* v) {
  const T r2 = x * x + y * y;
  const T num = T(1.0) + r2 * (distortion[0] + r2 * (distortion[1] + r2 * distortion[4]));
  const T den = T(1.0) + r2 * (T(rational[0]) + r2 * (T(rational[1]) + r2 * T(rational[2])));
  const T radial = num / den;
  const T p1 = distortion[2];
  const T p2 = distortion[3];
  const T xd = x * radial + T(2.0) * p1 * x * y + p2 * (r2 + T(2.0) * x * x);
  const T yd = y * radial + p1 * (r2 + T(2.0) * y * y) + T(2.0) * p2 * x * y;
  *u = intrinsics[0] * xd + intrinsics[2];
  *v = intrinsics[1] * yd + intrinsics[3];
}

template <typename T>
bool ReprojectWorldPoint(const T* rotation_xyzw, const T* translation, const T* intrinsics,
                         const T* distortion, const double* rational, const T* point,
                         const Eigen::Vector2d& observed, T* residual) {
  const Eigen::Map<const Eigen::Quaternion<T>> q(rotation_xyzw);
  const Eigen::Map<const Eigen::Matrix<T, 3, 1>> t(translation);
  const Eigen::Map<const Eigen::Matrix<T, 3, 1>> p(point);
  const Eigen::Matrix<T, 3, 1> in_cam = q * p + t;
  // Behind the camera the projection is meaningless; Ceres then shortens the
  // step.
  if (!(in_cam.z() > T(1e-6))) return false;
  T u;
  T v;
  ProjectNormalized(intrinsics, distortion, rational, in_cam.x() / in_cam.z(),
                    in_cam.y() / in_cam.z(), &u, &v);
  residual[0] = u - T(observed.x());
  residual[1] = v - T(observed.y());
  return true;
}

// Marker `position_m` along a wand at `origin` (marker 0) pointing along the
// unit `direction`.
struct WandMarkerResidual {
  WandMarkerResidual(const Eigen::Vector2d& observed_px, double marker_position_m,
                     const double* rational_terms)
      : observed(observed_px), position_m(marker_position_m) {
    std::copy(rational_terms, rational_terms + 3, rational);
  }
  template <typename T>
  bool operator()(const T* rotation, const T* translation, const T* intrinsics, const T* distortion,
                  const T* wand_pose, T* residual) const {
    T point[3];
    for (int i = 0; i < 3; ++i) point[i] = wand_pose[i] + T(position_m) * wand_pose[3 + i];
    return ReprojectWorldPoint(rotation, translation, intrinsics, distortion, rational, point,
                               observed, residual);
  }
  Eigen::Vector2d observed;
  double position_m;
  double rational[3];
};

struct PointResidual {
  PointResidual(const Eigen::Vector2d& observed_px, const double* rational_terms)
      : observed(observed_px) {
    std::copy(rational_terms, rational_terms + 3, rational);
  }
  template <typename T>
  bool operator()(const T* rotation, const T* translation, const T* intrinsics, const T* distortion,
                  const T* point, T* residual) const {
    return ReprojectWorldPoint(rotation, translation, intrinsics, distortion, rational, point,
                               observed, residual);
  }
  Eigen::Vector2d observed;
  double rational[3];
};

// Distance between two camera centres (C = -R^T t) held at `distance_m`.
struct CentreDistanceResidual {
  explicit CentreDistanceResidual(double held_distance_m) : distance_m(held_distance_m) {}
  template <typename T>
  bool operator()(const T* rotation_a, const T* translation_a, const T* rotation_b,
                  const T* translation_b, T* residual) const {
    const Eigen::Map<const Eigen::Quaternion<T>> qa(rotation_a);
    const Eigen::Map<const Eigen::Quaternion<T>> qb(rotation_b);
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> ta(translation_a);
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> tb(translation_b);
    const Eigen::Matrix<T, 3, 1> ca = -(qa.conjugate() * ta);
    const Eigen::Matrix<T, 3, 1> cb = -(qb.conjugate() * tb);
    const T d2 = (ca - cb).squaredNorm();
    // sqrt is not differentiable at 0; the cameras are never coincident here.
    residual[0] = T(kScaleConstraintWeight) * (ceres::sqrt(d2 + T(1e-18)) - T(distance_m));
    return true;
  }
  double distance_m;
};

// Solver state: one parameter block per camera pose, intrinsics, lens group
// and target (wand pose or point).
struct CameraParams {
  double rotation_xyzw[4] = {0, 0, 0, 1};
  double translation[3] = {0, 0, 0};
  double intrinsics[4] = {1, 1, 0, 0};  // fx fy cx cy
  bool posed = false;

  RigidTransform cam_from_world() const {
    return RigidTransform(
        Eigen::Quaterniond(rotation_xyzw[3], rotation_xyzw[0], rotation_xyzw[1], rotation_xyzw[2]),
        Eigen::Vector3d(translation[0], translation[1], translation[2]));
  }
  void set_cam_from_world(const RigidTransform& t) {
    const Eigen::Quaterniond q = t.rotation().normalized();
    rotation_xyzw[0] = q.x();
    rotation_xyzw[1] = q.y();
    rotation_xyzw[2] = q.z();
    rotation_xyzw[3] = q.w();
    for (int i = 0; i < 3; ++i) translation[i] = t.translation_m()(i);
    posed = true;
  }
  Eigen::Vector3d centre() const { return cam_from_world().Inverse().translation_m(); }
};

struct LensParams {
  double distortion[5] = {0, 0, 0, 0, 0};  // k1 k2 p1 p2 k3
  double rational[3] = {0, 0, 0};          // k4 k5 k6, fixed
};

struct Target {
  // Wand: marker 0's position then the unit direction, one parameter block
  // so that the Schur solver eliminates the whole pose per frame (two blocks
  // sharing residuals cannot both be eliminated). Point: the first three.
  double pose[6] = {0, 0, 0, 1, 0, 0};
  bool valid = false;
};

enum class Mode { kWand, kPoints };

// A camera pair's shared observations and their relative pose by the
// essential matrix, at unit baseline in the parent camera's frame.
struct PairPose {
  std::vector<cv::Point2d> points_parent;
  std::vector<cv::Point2d> points_child;
  std::vector<std::pair<std::size_t, int>> keys;  // (slot, marker)
  cv::Mat inlier_mask;                            // of the essential matrix / recoverPose
  RigidTransform child_from_parent_unit;
};

class IterationReporter : public ceres::IterationCallback {
 public:
  IterationReporter(const RigSolveOptions& options, int round, int rounds)
      : options_(options), round_(round), rounds_(rounds) {}
  ceres::CallbackReturnType operator()(const ceres::IterationSummary& summary) override {
    if (options_.progress) {
      SolveProgress progress;
      progress.round = round_;
      progress.rounds = rounds_;
      progress.iteration = summary.iteration;
      progress.cost = summary.cost;
      progress.stage = "solve";
      options_.progress(progress);
    }
    return ceres::SOLVER_CONTINUE;
  }

 private:
  const RigSolveOptions& options_;
  int round_;
  int rounds_;
};

// Column (or row) of the coverage grid holding a pixel coordinate; clamped
// while a double, as casting one beyond int's range is undefined.
int CoverageCell(double pixel_px, int size_px) {
  const double cell = std::floor((pixel_px + 0.5) * kCoverageGrid / size_px);
  return static_cast<int>(std::clamp(cell, 0.0, kCoverageGrid - 1.0));
}

class RigSolver {
 public:
  RigSolver(std::span<const RigCamera> cameras, std::span<const MarkerObservation> observations,
            Mode mode, const WandGeometry* wand, const RigSolveOptions& options)
      : cameras_(cameras),
        observations_(observations),
        mode_(mode),
        wand_(wand),
        options_(options) {}

  Result<RigCalibrationResult> Run();

 private:
  const CameraId& Id(int camera) const { return cameras_[static_cast<std::size_t>(camera)].id; }
  int MarkerCount() const {
    return mode_ == Mode::kWand ? static_cast<int>(wand_->marker_positions_m.size()) : 1;
  }
  double MarkerPosition(int marker) const {
    return mode_ == Mode::kWand ? wand_->marker_positions_m[static_cast<std::size_t>(marker)] : 0.0;
  }

  // Parameter blocks a round's problem holds.
  struct UsedBlocks {
    std::vector<bool> camera;
    std::vector<bool> lens;
    std::vector<bool> target;
  };

  Status Prepare();
  Status PrepareCameras();
  Status CheckObservations();
  Status IndexObservations();
  Status CheckCameraFrames(bool after_solve) const;
  Status Initialise();
  Status InitialisePair(int parent, int child);
  Status RelativePose(int parent, int child, PairPose* pair) const;
  Status CheckPairSync(int parent, int child, const PairPose& pair, double threshold,
                       double focal_px) const;
  Result<double> WandPairScale(int parent, int child, const PairPose& pair) const;
  Result<double> PointPairScale(int parent, int child, const PairPose& pair) const;
  void SharedPoints(int parent, int child, std::int64_t offset,
                    std::vector<cv::Point2d>* points_parent, std::vector<cv::Point2d>* points_child,
                    std::vector<std::pair<std::size_t, int>>* keys) const;
  void TriangulateTargets();
  std::optional<Eigen::Vector3d> Triangulate(std::int64_t frame, int marker, bool inliers_only,
                                             std::vector<WorldRay>* rays) const;
  Status SolveRound(int round, int rounds, ceres::Solver::Summary* summary);
  std::vector<bool> RoundObservations();
  UsedBlocks AddObservationResiduals(const std::vector<bool>& use, ceres::Problem* problem);
  Status ConfigureBlocks(const UsedBlocks& used, ceres::Problem* problem);
  void HoldScale(ceres::Problem* problem);
  ceres::Solver::Options SolverOptions() const;
  void ComputeResiduals();
  Eigen::Vector3d TargetPoint(std::size_t frame_slot, int marker) const;
  WorldRay RayOf(std::size_t observation) const;
  RigCalibrationResult Summarise(double seconds) const;
  void SummariseCameras(RigCalibrationResult* result) const;
  void MeasureSolvedFigures(RigCalibrationResult* result) const;
  void RecordInRig(RigCalibrationResult* result) const;
  std::vector<RigCamera> SolvedCameras() const;
  void Report(const std::string& stage, int round, int rounds, double rms_px) const {
    if (!options_.progress) return;
    SolveProgress progress;
    progress.stage = stage;
    progress.round = round;
    progress.rounds = rounds;
    progress.rms_px = rms_px;
    options_.progress(progress);
  }

  std::span<const RigCamera> cameras_;
  std::span<const MarkerObservation> observations_;
  Mode mode_;
  const WandGeometry* wand_;
  const RigSolveOptions& options_;

  std::vector<CameraParams> params_;
  std::vector<LensParams> lenses_;
  std::vector<int> lens_of_camera_;
  // Frames in ascending order; observation -> frame slot.
  std::vector<std::int64_t> frames_;
  std::vector<std::size_t> slot_of_observation_;
  std::vector<Target> targets_;
  // Normalised undistorted coordinates from the initial models (for the
  // initialisation only); valid_ false where undistortion failed.
  std::vector<Eigen::Vector2d> normalized_;
  std::vector<bool> valid_;
  std::vector<bool> inlier_;
  std::vector<Eigen::Vector2d> residual_px_;
  // observations per (slot, marker): indices into observations_.
  std::vector<std::vector<std::size_t>> by_slot_;
  int iterations_ = 0;
  int rounds_done_ = 0;
  Termination last_termination_ = Termination::kConverged;  // of the latest round
  std::vector<std::string> warnings_;
};

Status RigSolver::Prepare() {
  const int n = static_cast<int>(cameras_.size());
  if (n < 2)
    return InvalidArgumentError("rig calibration needs at least 2 cameras, got " +
                                std::to_string(n));
  if (Status s = ValidateRigSolveOptions(options_, n); !s.ok()) return s;
  if (mode_ == Mode::kWand) {
    if (Status s = ValidateWandGeometry(*wand_); !s.ok()) return s;
  }
  if (Status s = PrepareCameras(); !s.ok()) return s;
  if (Status s = CheckObservations(); !s.ok()) return s;
  if (Status s = IndexObservations(); !s.ok()) return s;
  inlier_ = valid_;
  residual_px_.assign(observations_.size(),
                      Eigen::Vector2d::Constant(std::numeric_limits<double>::quiet_NaN()));
  targets_.assign(frames_.size(), Target{});
  return CheckCameraFrames(/*after_solve=*/false);
}

// Initial intrinsics per camera and one distortion per lens group.
Status RigSolver::PrepareCameras() {
  const int n = static_cast<int>(cameras_.size());
  params_.resize(static_cast<std::size_t>(n));
  lens_of_camera_.resize(static_cast<std::size_t>(n));
  std::map<int, int> lens_index;
  for (int c = 0; c < n; ++c) {
    const RigCamera& camera = cameras_[static_cast<std::size_t>(c)];
    if (Status s = camera.model.Validate(); !s.ok()) {
      return InvalidArgumentError("camera " + camera.id.str() + ": " + s.message());
    }
    const PinholeIntrinsics& k = camera.model.intrinsics();
    CameraParams& p = params_[static_cast<std::size_t>(c)];
    p.intrinsics[0] = k.fx_px;
    p.intrinsics[1] = k.fy_px;
    p.intrinsics[2] = k.cx_px;
    p.intrinsics[3] = k.cy_px;
    const int group =
        options_.lens_groups.empty() ? c : options_.lens_groups[static_cast<std::size_t>(c)];
    auto [it, inserted] = lens_index.emplace(group, static_cast<int>(lenses_.size()));
    if (inserted) {
      const Distortion& d = camera.model.distortion();
      LensParams lens;
      const double values[5] = {d.k1, d.k2, d.p1, d.p2, d.k3};
      std::copy(values, values + 5, lens.distortion);
      lens.rational[0] = d.k4;
      lens.rational[1] = d.k5;
      lens.rational[2] = d.k6;
      lenses_.push_back(lens);
    }
    lens_of_camera_[static_cast<std::size_t>(c)] = it->second;
  }
  return Status::Ok();
}

// Every observation names a camera and marker of the rig and a finite pixel;
// frames_ gets the frames observed, ascending.
Status RigSolver::CheckObservations() {
  const int n = static_cast<int>(cameras_.size());
  const int markers = MarkerCount();
  std::set<std::int64_t> frames;
  for (std::size_t i = 0; i < observations_.size(); ++i) {
    const MarkerObservation& o = observations_[i];
    if (o.camera < 0 || o.camera >= n) {
      return InvalidArgumentError(fmt::format(
          "observation {} (frame {}): camera index {} is not one of the rig's {} cameras", i,
          o.frame, o.camera, n));
    }
    if (o.marker < 0 || o.marker >= markers) {
      return InvalidArgumentError(
          fmt::format("observation {} (frame {}, camera {}): marker {} but the {} has {} marker(s)",
                      i, o.frame, Id(o.camera).str(), o.marker,
                      mode_ == Mode::kWand ? "wand" : "single-marker mode", markers));
    }
    if (!o.pixel_px.allFinite()) {
      return InvalidArgumentError(
          fmt::format("observation {} (frame {}, camera {}): pixel is not finite", i, o.frame,
                      Id(o.camera).str()));
    }
    frames.insert(o.frame);
  }
  frames_.assign(frames.begin(), frames.end());
  return Status::Ok();
}

// Frame slot of every observation, the observations per slot and their
// normalised undistorted coordinates; a marker seen twice by one camera in
// one frame is an error.
Status RigSolver::IndexObservations() {
  std::map<std::int64_t, std::size_t> slot;
  for (std::size_t s = 0; s < frames_.size(); ++s) slot[frames_[s]] = s;
  slot_of_observation_.resize(observations_.size());
  by_slot_.assign(frames_.size(), {});
  normalized_.resize(observations_.size());
  valid_.assign(observations_.size(), false);
  std::set<std::tuple<std::size_t, int, int>> seen;
  for (std::size_t i = 0; i < observations_.size(); ++i) {
    const MarkerObservation& o = observations_[i];
    const std::size_t s = slot[o.frame];
    slot_of_observation_[i] = s;
    if (!seen.insert({s, o.camera, o.marker}).second) {
      return InvalidArgumentError(fmt::format("frame {}, camera {}: marker {} observed twice",
                                              o.frame, Id(o.camera).str(), o.marker));
    }
    by_slot_[s].push_back(i);
    const CameraModel& model = cameras_[static_cast<std::size_t>(o.camera)].model;
    const PinholeIntrinsics& k = model.intrinsics();
    const Eigen::Vector2d distorted((o.pixel_px.x() - k.cx_px) / k.fx_px,
                                    (o.pixel_px.y() - k.cy_px) / k.fy_px);
    if (auto u = model.Undistort(distorted)) {
      normalized_[i] = *u;
      valid_[i] = true;
    }
  }
  return Status::Ok();
}

// Every camera needs enough frames of the prop.
Status RigSolver::CheckCameraFrames(bool after_solve) const {
  const std::size_t n = cameras_.size();
  std::vector<std::set<std::size_t>> frames(n);
  for (std::size_t i = 0; i < observations_.size(); ++i) {
    if (!inlier_[i]) continue;
    if (after_solve && !targets_[slot_of_observation_[i]].valid) continue;
    frames[static_cast<std::size_t>(observations_[i].camera)].insert(slot_of_observation_[i]);
  }
  const char* prop = mode_ == Mode::kWand ? "the wand" : "the marker";
  for (std::size_t c = 0; c < n; ++c) {
    const auto count = static_cast<int>(frames[c].size());
    if (count == 0) {
      return FailedPreconditionError(fmt::format(
          "camera {}: never saw {}{}; check that it is connected, aimed at the volume and its "
          "exposure shows the markers, or leave it out of the rig",
          cameras_[c].id.str(), prop,
          after_solve ? " in frames consistent with the other cameras" : ""));
    }
    if (count < options_.min_frames_per_camera) {
      return FailedPreconditionError(fmt::format(
          "camera {}: {} frame(s) of {}{}, at least {} needed; wave it longer in front of this "
          "camera",
          cameras_[c].id.str(), count, prop, after_solve ? " left after outlier rejection" : "",
          options_.min_frames_per_camera));
    }
  }
  return Status::Ok();
}

// Rays of marker `marker` in frame `frame` from the posed cameras.
std::optional<Eigen::Vector3d> RigSolver::Triangulate(std::int64_t frame_slot, int marker,
                                                      bool inliers_only,
                                                      std::vector<WorldRay>* rays) const {
  rays->clear();
  for (std::size_t i : by_slot_[static_cast<std::size_t>(frame_slot)]) {
    const MarkerObservation& o = observations_[i];
    if (o.marker != marker || !valid_[i] || (inliers_only && !inlier_[i])) continue;
    if (!params_[static_cast<std::size_t>(o.camera)].posed) continue;
    rays->push_back(RayOf(i));
  }
  if (rays->size() < 2) return std::nullopt;
  return IntersectRays(*rays);
}

// World ray of an observation with the current cameras; the normalised point
// comes from the current intrinsics when they are refined.
WorldRay RigSolver::RayOf(std::size_t i) const {
  const MarkerObservation& o = observations_[i];
  const CameraParams& p = params_[static_cast<std::size_t>(o.camera)];
  const RigidTransform world_from_cam = p.cam_from_world().Inverse();
  Eigen::Vector2d n = normalized_[i];
  if (options_.refine_intrinsics || options_.refine_distortion) {
    const LensParams& lens =
        lenses_[static_cast<std::size_t>(lens_of_camera_[static_cast<std::size_t>(o.camera)])];
    Distortion d;
    d.k1 = lens.distortion[0];
    d.k2 = lens.distortion[1];
    d.p1 = lens.distortion[2];
    d.p2 = lens.distortion[3];
    d.k3 = lens.distortion[4];
    d.k4 = lens.rational[0];
    d.k5 = lens.rational[1];
    d.k6 = lens.rational[2];
    const CameraModel model(
        cameras_[static_cast<std::size_t>(o.camera)].model.width_px(),
        cameras_[static_cast<std::size_t>(o.camera)].model.height_px(),
        PinholeIntrinsics{p.intrinsics[0], p.intrinsics[1], p.intrinsics[2], p.intrinsics[3]}, d);
    const Eigen::Vector2d distorted((o.pixel_px.x() - p.intrinsics[2]) / p.intrinsics[0],
                                    (o.pixel_px.y() - p.intrinsics[3]) / p.intrinsics[1]);
    if (auto u = model.Undistort(distorted)) n = *u;
  }
  WorldRay ray;
  ray.origin_m = world_from_cam.translation_m();
  ray.direction = (world_from_cam.rotation() * Eigen::Vector3d(n.x(), n.y(), 1.0)).normalized();
  return ray;
}

// Normalised points of the markers both cameras saw, the child's `offset`
// frames after the parent's; `keys` gets (parent's slot, marker).
void RigSolver::SharedPoints(int parent, int child, std::int64_t offset,
                             std::vector<cv::Point2d>* points_parent,
                             std::vector<cv::Point2d>* points_child,
                             std::vector<std::pair<std::size_t, int>>* keys) const {
  points_parent->clear();
  points_child->clear();
  if (keys != nullptr) keys->clear();
  for (std::size_t s = 0; s < frames_.size(); ++s) {
    std::size_t child_slot = s;
    if (offset != 0) {
      const auto it = std::lower_bound(frames_.begin(), frames_.end(), frames_[s] + offset);
      if (it == frames_.end() || *it != frames_[s] + offset) continue;
      child_slot = static_cast<std::size_t>(it - frames_.begin());
    }
    std::map<int, std::size_t> in_parent;
    std::map<int, std::size_t> in_child;
    for (std::size_t i : by_slot_[s]) {
      if (valid_[i] && observations_[i].camera == parent) in_parent[observations_[i].marker] = i;
    }
    for (std::size_t i : by_slot_[child_slot]) {
      if (valid_[i] && observations_[i].camera == child) in_child[observations_[i].marker] = i;
    }
    for (const auto& [marker, i] : in_parent) {
      auto it = in_child.find(marker);
      if (it == in_child.end()) continue;
      points_parent->emplace_back(normalized_[i].x(), normalized_[i].y());
      points_child->emplace_back(normalized_[it->second].x(), normalized_[it->second].y());
      if (keys != nullptr) keys->emplace_back(s, marker);
    }
  }
}

// Median Sampson distance (normalised units) of the best essential matrix
// for these correspondences; infinity when none is found.
double MedianEpipolarError(const std::vector<cv::Point2d>& all_a,
                           const std::vector<cv::Point2d>& all_b, double threshold) {
  if (all_a.size() < 8) return std::numeric_limits<double>::infinity();
  // A median needs no more than a spread-out sample; least-median fitting
  // costs in proportion to the points.
  constexpr std::size_t kMaxPoints = 1200;
  std::vector<cv::Point2d> a;
  std::vector<cv::Point2d> b;
  const std::size_t stride = (all_a.size() + kMaxPoints - 1) / kMaxPoints;
  for (std::size_t k = 0; k < all_a.size(); k += stride) {
    a.push_back(all_a[k]);
    b.push_back(all_b[k]);
  }
  cv::Mat mask;
  const cv::Mat e_cv =
      cv::findEssentialMat(a, b, cv::Mat::eye(3, 3, CV_64F), cv::LMEDS, 0.999, threshold, mask);
  if (e_cv.rows != 3 || e_cv.cols != 3) return std::numeric_limits<double>::infinity();
  Eigen::Matrix3d e;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) e(i, j) = e_cv.at<double>(i, j);
  }
  std::vector<double> d;
  d.reserve(a.size());
  for (std::size_t k = 0; k < a.size(); ++k) {
    const Eigen::Vector3d x1(a[k].x, a[k].y, 1.0);
    const Eigen::Vector3d x2(b[k].x, b[k].y, 1.0);
    const Eigen::Vector3d ex1 = e * x1;
    const Eigen::Vector3d etx2 = e.transpose() * x2;
    const double num = x2.dot(ex1);
    const double den = ex1.head<2>().squaredNorm() + etx2.head<2>().squaredNorm();
    d.push_back(den > 0.0 ? std::abs(num) / std::sqrt(den)
                          : std::numeric_limits<double>::infinity());
  }
  std::nth_element(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(d.size() / 2), d.end());
  return d[d.size() / 2];
}

// Relative pose of `child` from `parent` (already posed) by the essential
// matrix of their shared observations, scaled by the wand (or by points the
// parent's earlier cameras already fix).
Status RigSolver::InitialisePair(int parent, int child) {
  PairPose pair;
  MOCAP_RETURN_IF_ERROR(RelativePose(parent, child, &pair));
  MOCAP_ASSIGN_OR_RETURN(const double scale, mode_ == Mode::kWand
                                                 ? WandPairScale(parent, child, pair)
                                                 : PointPairScale(parent, child, pair));
  const CameraParams& pp = params_[static_cast<std::size_t>(parent)];
  CameraParams& pc = params_[static_cast<std::size_t>(child)];
  const RigidTransform child_from_parent(pair.child_from_parent_unit.rotation(),
                                         scale * pair.child_from_parent_unit.translation_m());
  pc.set_cam_from_world(child_from_parent * pp.cam_from_world());
  return Status::Ok();
}

// The pair's shared observations and their relative pose at unit baseline;
// fails when no essential matrix fits, the cameras are out of sync or too few
// observations lie in front of both cameras.
Status RigSolver::RelativePose(int parent, int child, PairPose* pair) const {
  SharedPoints(parent, child, 0, &pair->points_parent, &pair->points_child, &pair->keys);
  const CameraParams& pp = params_[static_cast<std::size_t>(parent)];
  const CameraParams& pc = params_[static_cast<std::size_t>(child)];
  // RANSAC threshold: about 2 px in normalised units.
  const double focal_px =
      0.5 * (pp.intrinsics[0] + pp.intrinsics[1] + pc.intrinsics[0] + pc.intrinsics[1]) / 2.0;
  const double threshold = 2.0 / focal_px;
  const cv::Mat essential =
      cv::findEssentialMat(pair->points_parent, pair->points_child, cv::Mat::eye(3, 3, CV_64F),
                           cv::RANSAC, 0.9999, threshold, pair->inlier_mask);
  if (essential.empty() || essential.rows != 3) {
    return FailedPreconditionError(fmt::format(
        "cameras {} and {}: no consistent relative pose from {} shared observations (essential "
        "matrix failed); is the wand identified correctly, are the cameras in sync?",
        Id(parent).str(), Id(child).str(), pair->points_parent.size()));
  }
  MOCAP_RETURN_IF_ERROR(CheckPairSync(parent, child, *pair, threshold, focal_px));
  cv::Mat r_cv;
  cv::Mat t_cv;
  const int in_front = cv::recoverPose(essential, pair->points_parent, pair->points_child,
                                       cv::Mat::eye(3, 3, CV_64F), r_cv, t_cv, pair->inlier_mask);
  if (in_front < static_cast<int>(0.5 * static_cast<double>(pair->points_parent.size()))) {
    return FailedPreconditionError(fmt::format(
        "cameras {} and {}: only {} of {} shared observations fit one relative pose; check the "
        "cameras' intrinsics and sync",
        Id(parent).str(), Id(child).str(), in_front, pair->points_parent.size()));
  }
  Eigen::Matrix3d r;
  Eigen::Vector3d t;
  for (int i = 0; i < 3; ++i) {
    t(i) = t_cv.at<double>(i);
    for (int j = 0; j < 3; ++j) r(i, j) = r_cv.at<double>(i, j);
  }
  pair->child_from_parent_unit = RigidTransform(r, t);
  return Status::Ok();
}

// A camera whose frames are numbered off by one or two against the others
// (lost sync) still gives an essential matrix, but a worse one than the
// shifted pairing: detect it rather than calibrate a wrong rig.
Status RigSolver::CheckPairSync(int parent, int child, const PairPose& pair, double threshold,
                                double focal_px) const {
  const double at_zero = MedianEpipolarError(pair.points_parent, pair.points_child, threshold);
  std::vector<cv::Point2d> shifted_parent;
  std::vector<cv::Point2d> shifted_child;
  for (const std::int64_t offset : {-2, -1, 1, 2}) {
    SharedPoints(parent, child, offset, &shifted_parent, &shifted_child, nullptr);
    if (shifted_parent.size() < pair.points_parent.size() / 2) continue;
    const double shifted = MedianEpipolarError(shifted_parent, shifted_child, threshold);
    if (shifted < kSyncOffsetRatio * at_zero && at_zero * focal_px > kSyncOffsetMinErrorPx) {
      return FailedPreconditionError(
          fmt::format("cameras {} and {} are out of sync: camera {}'s frame n matches camera "
                      "{}'s frame n{:+d} "
                      "(median epipolar error {:.2f} px as recorded, {:.2f} px shifted); check "
                      "the sync cable or the "
                      "cameras' timestamps, or re-record",
                      Id(parent).str(), Id(child).str(), Id(parent).str(), Id(child).str(), offset,
                      at_zero * focal_px, shifted * focal_px));
    }
  }
  return Status::Ok();
}

// Shared observation `k` triangulated in the pair frame (parent camera, unit
// baseline); nullopt for a pose outlier or a point behind the parent.
std::optional<Eigen::Vector3d> TriangulateInPair(const PairPose& pair, std::size_t k) {
  if (!pair.inlier_mask.empty() && pair.inlier_mask.at<unsigned char>(static_cast<int>(k)) == 0)
    return std::nullopt;
  WorldRay rays[2];
  rays[0].origin_m = Eigen::Vector3d::Zero();
  rays[0].direction =
      Eigen::Vector3d(pair.points_parent[k].x, pair.points_parent[k].y, 1.0).normalized();
  const RigidTransform parent_from_child = pair.child_from_parent_unit.Inverse();
  rays[1].origin_m = parent_from_child.translation_m();
  rays[1].direction = (parent_from_child.rotation() *
                       Eigen::Vector3d(pair.points_child[k].x, pair.points_child[k].y, 1.0))
                          .normalized();
  auto x = IntersectRays(rays);
  if (!x || x->z() <= 0.0) return std::nullopt;
  return x;
}

// Median by partial sort (the upper median of an even count).
double UpperMedian(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

// Wand mode: the pair frame's scale from the wand's length, the median over
// frames with both ends triangulated; the inner markers must lie where the
// wand file says.
Result<double> RigSolver::WandPairScale(int parent, int child, const PairPose& pair) const {
  // Per frame: the markers triangulated in the pair frame.
  std::map<std::size_t, std::map<int, Eigen::Vector3d>> by_frame;
  for (std::size_t k = 0; k < pair.keys.size(); ++k) {
    if (auto x = TriangulateInPair(pair, k)) by_frame[pair.keys[k].first][pair.keys[k].second] = *x;
  }
  const int last = MarkerCount() - 1;
  std::vector<double> lengths;
  std::vector<std::vector<double>> ratios(static_cast<std::size_t>(MarkerCount()));
  for (const auto& [slot, markers] : by_frame) {
    auto first = markers.find(0);
    auto end = markers.find(last);
    if (first == markers.end() || end == markers.end()) continue;
    const double length = (end->second - first->second).norm();
    if (!(length > 0.0)) continue;
    lengths.push_back(length);
    for (const auto& [marker, x] : markers) {
      if (marker == 0 || marker == last) continue;
      ratios[static_cast<std::size_t>(marker)].push_back((x - first->second).norm() / length);
    }
  }
  if (lengths.size() < 3) {
    return FailedPreconditionError(fmt::format(
        "cameras {} and {}: the wand's ends were triangulated in only {} frames; the scale "
        "cannot be fixed",
        Id(parent).str(), Id(child).str(), lengths.size()));
  }
  for (int marker = 1; marker < last; ++marker) {
    const auto& r_m = ratios[static_cast<std::size_t>(marker)];
    if (r_m.size() < 3) continue;
    const double measured = UpperMedian(r_m);
    const double nominal = MarkerPosition(marker) / wand_->length_m();
    if (std::abs(measured - nominal) > kMaxWandRatioError) {
      return FailedPreconditionError(fmt::format(
          "the wand does not fit the wand file: between cameras {} and {} marker {} lies at "
          "{:.3f} "
          "of the wand length, the file '{}' says {:.3f} ({:.0f} of {:.0f} mm); check the wand "
          "file's marker positions",
          Id(parent).str(), Id(child).str(), marker, measured, wand_->name, nominal,
          1000.0 * MarkerPosition(marker), 1000.0 * wand_->length_m()));
    }
  }
  return wand_->length_m() / UpperMedian(lengths);
}

// Points mode: the parent's depths of points its earlier cameras already fix
// against their depths in the pair frame; the first pair fixes the
// (arbitrary) scale at 1.
Result<double> RigSolver::PointPairScale(int parent, int child, const PairPose& pair) const {
  bool parent_is_root = true;
  for (std::size_t c = 0; c < params_.size(); ++c) {
    if (static_cast<int>(c) != parent && params_[c].posed) parent_is_root = false;
  }
  if (parent_is_root) return 1.0;
  std::vector<double> ratios;
  std::vector<WorldRay> rays;
  const RigidTransform parent_from_world =
      params_[static_cast<std::size_t>(parent)].cam_from_world();
  for (std::size_t k = 0; k < pair.keys.size(); ++k) {
    auto in_pair = TriangulateInPair(pair, k);
    if (!in_pair) continue;
    auto in_world = Triangulate(static_cast<std::int64_t>(pair.keys[k].first), pair.keys[k].second,
                                /*inliers_only=*/false, &rays);
    if (!in_world) continue;
    const double depth_world = (parent_from_world * *in_world).z();
    if (depth_world > 0.0) ratios.push_back(depth_world / in_pair->z());
  }
  if (ratios.size() < 5) {
    return FailedPreconditionError(fmt::format(
        "camera {}: cannot fix its scale: only {} points seen by it, camera {} and another "
        "calibrated camera",
        Id(child).str(), ratios.size(), Id(parent).str()));
  }
  return UpperMedian(std::move(ratios));
}

Status RigSolver::Initialise() {
  const std::size_t n = cameras_.size();
  // Shared observation counts: frames (wand) or points seen by both.
  std::vector<std::vector<int>> shared(n, std::vector<int>(n, 0));
  for (std::size_t s = 0; s < frames_.size(); ++s) {
    std::map<int, std::set<int>> markers_of_camera;
    for (std::size_t i : by_slot_[s]) {
      if (valid_[i]) markers_of_camera[observations_[i].camera].insert(observations_[i].marker);
    }
    for (const auto& [a, ma] : markers_of_camera) {
      for (const auto& [b, mb] : markers_of_camera) {
        if (a >= b) continue;
        int common = 0;
        for (int m : ma) common += mb.count(m) ? 1 : 0;
        if (common == 0) continue;
        const int add = mode_ == Mode::kWand ? (common == MarkerCount() ? 1 : 0) : common;
        shared[static_cast<std::size_t>(a)][static_cast<std::size_t>(b)] += add;
        shared[static_cast<std::size_t>(b)][static_cast<std::size_t>(a)] += add;
      }
    }
  }
  const int min_shared = mode_ == Mode::kWand ? kMinSharedFramesWand : kMinSharedPoints;
  // Maximum spanning tree (Prim) from the first camera, which fixes the gauge.
  params_[0].set_cam_from_world(RigidTransform::Identity());
  std::vector<bool> in_tree(n, false);
  in_tree[0] = true;
  Report("init", 0, 0, 0.0);
  for (std::size_t added = 1; added < n; ++added) {
    int best_parent = -1;
    int best_child = -1;
    int best = 0;
    for (std::size_t a = 0; a < n; ++a) {
      if (!in_tree[a]) continue;
      for (std::size_t b = 0; b < n; ++b) {
        if (in_tree[b] || shared[a][b] <= best) continue;
        best = shared[a][b];
        best_parent = static_cast<int>(a);
        best_child = static_cast<int>(b);
      }
    }
    if (best < min_shared) {
      std::string missing;
      int strongest = 0;
      for (std::size_t b = 0; b < n; ++b) {
        if (in_tree[b]) continue;
        missing += (missing.empty() ? "" : ", ") + cameras_[b].id.str();
        for (std::size_t a = 0; a < n; ++a) {
          if (in_tree[a]) strongest = std::max(strongest, shared[a][b]);
        }
      }
      return FailedPreconditionError(fmt::format(
          "camera(s) {}: share at most {} {} with the calibrated cameras, at least {} needed; wave "
          "the {} where these cameras and others see it together",
          missing, strongest, mode_ == Mode::kWand ? "wand frames" : "points", min_shared,
          mode_ == Mode::kWand ? "wand" : "marker"));
    }
    if (Status s = InitialisePair(best_parent, best_child); !s.ok()) return s;
    in_tree[static_cast<std::size_t>(best_child)] = true;
  }
  TriangulateTargets();
  return Status::Ok();
}

// Wand poses (or points) from the current cameras.
void RigSolver::TriangulateTargets() {
  std::vector<WorldRay> rays;
  const int markers = MarkerCount();
  for (std::size_t s = 0; s < frames_.size(); ++s) {
    Target& target = targets_[s];
    target.valid = false;
    std::vector<std::pair<int, Eigen::Vector3d>> points;
    for (int m = 0; m < markers; ++m) {
      if (auto x = Triangulate(static_cast<std::int64_t>(s), m, /*inliers_only=*/true, &rays)) {
        points.emplace_back(m, *x);
      }
    }
    if (mode_ == Mode::kPoints) {
      if (points.empty()) continue;
      for (int i = 0; i < 3; ++i) target.pose[i] = points[0].second(i);
      target.valid = true;
      continue;
    }
    if (points.size() < 2) continue;
    // Line through the points: direction along the largest spread, pointing
    // from marker 0 towards the far end; origin where marker 0 lies on it.
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (const auto& [m, x] : points) mean += x;
    mean /= static_cast<double>(points.size());
    Eigen::Matrix3d spread = Eigen::Matrix3d::Zero();
    for (const auto& [m, x] : points) spread += (x - mean) * (x - mean).transpose();
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(spread);
    Eigen::Vector3d direction = eigen.eigenvectors().col(2);
    const auto& [m_first, x_first] = points.front();
    const auto& [m_last, x_last] = points.back();
    if (direction.dot(x_last - x_first) < 0.0) direction = -direction;
    (void)m_first;
    (void)m_last;
    Eigen::Vector3d origin = Eigen::Vector3d::Zero();
    for (const auto& [m, x] : points) origin += x - MarkerPosition(m) * direction;
    origin /= static_cast<double>(points.size());
    for (int i = 0; i < 3; ++i) {
      target.pose[i] = origin(i);
      target.pose[3 + i] = direction(i);
    }
    target.valid = true;
  }
}

Eigen::Vector3d RigSolver::TargetPoint(std::size_t slot, int marker) const {
  const Target& t = targets_[slot];
  const Eigen::Vector3d origin(t.pose[0], t.pose[1], t.pose[2]);
  if (mode_ == Mode::kPoints) return origin;
  return origin + MarkerPosition(marker) * Eigen::Vector3d(t.pose[3], t.pose[4], t.pose[5]);
}

Status RigSolver::SolveRound(int round, int rounds, ceres::Solver::Summary* summary) {
  ceres::Problem problem;
  const std::vector<bool> use = RoundObservations();
  const UsedBlocks used = AddObservationResiduals(use, &problem);
  MOCAP_RETURN_IF_ERROR(ConfigureBlocks(used, &problem));
  if (mode_ == Mode::kPoints) HoldScale(&problem);

  ceres::Solver::Options solver = SolverOptions();
  IterationReporter reporter(options_, round, rounds);
  solver.callbacks.push_back(&reporter);
  ceres::Solve(solver, &problem, summary);
  iterations_ += static_cast<int>(summary->iterations.size());
  if (summary->termination_type == ceres::FAILURE || !summary->IsSolutionUsable()) {
    return NotConvergedError("bundle adjustment failed in round " + std::to_string(round) + ": " +
                             summary->message);
  }
  last_termination_ = summary->termination_type == ceres::CONVERGENCE
                          ? Termination::kConverged
                          : Termination::kIterationLimit;
  return Status::Ok();
}

// The observations this round solves from. An observation whose target lies
// behind its camera at the start cannot be evaluated, and Ceres gives up on a
// problem that fails at its initial point: such observations (a wrong
// identification triangulated from two cameras lands anywhere) sit this round
// out and are judged after it. Only frames where the target is seen by at
// least two cameras (inliers) take part: one camera alone leaves the wand
// pose badly determined.
std::vector<bool> RigSolver::RoundObservations() {
  ComputeResiduals();
  std::vector<bool> use(observations_.size(), false);
  for (std::size_t i = 0; i < observations_.size(); ++i) {
    use[i] = inlier_[i] && residual_px_[i].allFinite();
  }
  for (std::size_t s = 0; s < frames_.size(); ++s) {
    std::set<int> cams;
    for (std::size_t i : by_slot_[s]) {
      if (use[i]) cams.insert(observations_[i].camera);
    }
    if (cams.size() < 2) targets_[s].valid = false;
  }
  return use;
}

// One robustified reprojection residual per used observation of a valid
// target.
RigSolver::UsedBlocks RigSolver::AddObservationResiduals(const std::vector<bool>& use,
                                                         ceres::Problem* problem) {
  // Owned by the problem once a residual uses it (and freed here otherwise).
  auto loss_owner = std::make_unique<ceres::CauchyLoss>(options_.robust_loss_px);
  ceres::LossFunction* loss = loss_owner.get();
  UsedBlocks used;
  used.camera.assign(params_.size(), false);
  used.lens.assign(lenses_.size(), false);
  used.target.assign(frames_.size(), false);
  for (std::size_t i = 0; i < observations_.size(); ++i) {
    if (!use[i]) continue;
    const std::size_t s = slot_of_observation_[i];
    if (!targets_[s].valid) continue;
    const MarkerObservation& o = observations_[i];
    CameraParams& p = params_[static_cast<std::size_t>(o.camera)];
    const auto lens_index =
        static_cast<std::size_t>(lens_of_camera_[static_cast<std::size_t>(o.camera)]);
    LensParams& lens = lenses_[lens_index];
    Target& target = targets_[s];
    if (mode_ == Mode::kWand) {
      auto* cost = new ceres::AutoDiffCostFunction<WandMarkerResidual, 2, 4, 3, 4, 5, 6>(
          new WandMarkerResidual(o.pixel_px, MarkerPosition(o.marker), lens.rational));
      problem->AddResidualBlock(cost, loss, p.rotation_xyzw, p.translation, p.intrinsics,
                                lens.distortion, target.pose);
    } else {
      auto* cost = new ceres::AutoDiffCostFunction<PointResidual, 2, 4, 3, 4, 5, 3>(
          new PointResidual(o.pixel_px, lens.rational));
      problem->AddResidualBlock(cost, loss, p.rotation_xyzw, p.translation, p.intrinsics,
                                lens.distortion, target.pose);
    }
    used.camera[static_cast<std::size_t>(o.camera)] = true;
    used.lens[lens_index] = true;
    used.target[s] = true;
    if (loss_owner) static_cast<void>(loss_owner.release());  // the problem frees it now
  }
  return used;
}

// Manifolds and fixed blocks: the first camera fixes the gauge, intrinsics
// and distortion are held unless refined, wand poses keep a unit direction.
// Fails naming a camera left without observations.
Status RigSolver::ConfigureBlocks(const UsedBlocks& used, ceres::Problem* problem) {
  for (std::size_t c = 0; c < params_.size(); ++c) {
    if (!used.camera[c]) {
      return FailedPreconditionError(
          fmt::format("camera {}: no observations left in frames another camera also sees",
                      cameras_[c].id.str()));
    }
    CameraParams& p = params_[c];
    problem->SetManifold(p.rotation_xyzw, new ceres::EigenQuaternionManifold);
    if (c == 0) {
      problem->SetParameterBlockConstant(p.rotation_xyzw);
      problem->SetParameterBlockConstant(p.translation);
    }
    if (!options_.refine_intrinsics) problem->SetParameterBlockConstant(p.intrinsics);
  }
  for (std::size_t l = 0; l < lenses_.size(); ++l) {
    if (used.lens[l] && !options_.refine_distortion)
      problem->SetParameterBlockConstant(lenses_[l].distortion);
  }
  if (mode_ == Mode::kWand) {
    for (std::size_t s = 0; s < frames_.size(); ++s) {
      if (used.target[s]) {
        problem->SetManifold(
            targets_[s].pose,
            new ceres::ProductManifold<ceres::EuclideanManifold<3>, ceres::SphereManifold<3>>());
      }
    }
  }
  return Status::Ok();
}

// Without a wand the scale is free: hold one camera distance (the given
// scale cameras', else the camera farthest from the first keeps its initial
// distance).
void RigSolver::HoldScale(ceres::Problem* problem) {
  int a = 0;
  int b = -1;
  double distance_m = 0.0;
  if (options_.scale_cameras) {
    a = options_.scale_cameras->first;
    b = options_.scale_cameras->second;
    distance_m = options_.scale_distance_m;
  } else {
    for (std::size_t c = 1; c < params_.size(); ++c) {
      const double d = (params_[c].centre() - params_[0].centre()).norm();
      if (d > distance_m) {
        distance_m = d;
        b = static_cast<int>(c);
      }
    }
  }
  CameraParams& pa = params_[static_cast<std::size_t>(a)];
  CameraParams& pb = params_[static_cast<std::size_t>(b)];
  problem->AddResidualBlock(new ceres::AutoDiffCostFunction<CentreDistanceResidual, 1, 4, 3, 4, 3>(
                                new CentreDistanceResidual(distance_m)),
                            nullptr, pa.rotation_xyzw, pa.translation, pb.rotation_xyzw,
                            pb.translation);
}

ceres::Solver::Options RigSolver::SolverOptions() const {
  ceres::Solver::Options solver;
  // Few cameras, many targets: eliminate the targets (Schur) and solve the
  // small dense camera system.
  solver.linear_solver_type = params_.size() <= 40 ? ceres::DENSE_SCHUR : ceres::SPARSE_SCHUR;
  solver.max_num_iterations = options_.max_iterations;
  solver.num_threads = options_.threads > 0
                           ? options_.threads
                           : std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  solver.function_tolerance = 1e-10;
  solver.gradient_tolerance = 1e-12;
  solver.parameter_tolerance = 1e-10;
  solver.minimizer_progress_to_stdout = false;
  solver.logging_type = ceres::SILENT;
  return solver;
}

void RigSolver::ComputeResiduals() {
  for (std::size_t i = 0; i < observations_.size(); ++i) {
    residual_px_[i] = Eigen::Vector2d::Constant(std::numeric_limits<double>::quiet_NaN());
    const std::size_t s = slot_of_observation_[i];
    if (!targets_[s].valid) continue;
    const MarkerObservation& o = observations_[i];
    const CameraParams& p = params_[static_cast<std::size_t>(o.camera)];
    const LensParams& lens =
        lenses_[static_cast<std::size_t>(lens_of_camera_[static_cast<std::size_t>(o.camera)])];
    const Eigen::Vector3d x = TargetPoint(s, o.marker);
    double r[2];
    if (ReprojectWorldPoint(p.rotation_xyzw, p.translation, p.intrinsics, lens.distortion,
                            lens.rational, x.data(), o.pixel_px, r)) {
      residual_px_[i] = Eigen::Vector2d(r[0], r[1]);
    }
  }
}

std::vector<RigCamera> RigSolver::SolvedCameras() const {
  std::vector<RigCamera> cameras;
  for (std::size_t c = 0; c < cameras_.size(); ++c) {
    RigCamera camera = cameras_[c];
    const CameraParams& p = params_[c];
    const LensParams& lens = lenses_[static_cast<std::size_t>(lens_of_camera_[c])];
    camera.cam_from_world = p.cam_from_world();
    Distortion d = camera.model.distortion();
    d.k1 = lens.distortion[0];
    d.k2 = lens.distortion[1];
    d.p1 = lens.distortion[2];
    d.p2 = lens.distortion[3];
    d.k3 = lens.distortion[4];
    camera.model = CameraModel(
        camera.model.width_px(), camera.model.height_px(),
        PinholeIntrinsics{p.intrinsics[0], p.intrinsics[1], p.intrinsics[2], p.intrinsics[3]}, d);
    cameras.push_back(std::move(camera));
  }
  return cameras;
}

Result<RigCalibrationResult> RigSolver::Run() {
  const auto start = Clock::now();
  if (Status s = Prepare(); !s.ok()) return s;
  try {
    if (Status s = Initialise(); !s.ok()) return s;
  } catch (const cv::Exception& e) {
    return InternalError(std::string("initialising the cameras: OpenCV failed: ") + e.what());
  }

  const std::vector<double>& thresholds = options_.round_thresholds_px;
  const int rounds = static_cast<int>(thresholds.size()) + 1;
  for (int round = 1; round <= rounds; ++round) {
    ceres::Solver::Summary summary;
    if (Status s = SolveRound(round, rounds, &summary); !s.ok()) return s;
    ++rounds_done_;
    ComputeResiduals();
    // Flag by this round's threshold; the last solve keeps the last flags.
    double sum2 = 0.0;
    std::int64_t count = 0;
    for (std::size_t i = 0; i < observations_.size(); ++i) {
      if (inlier_[i] && residual_px_[i].allFinite()) {
        sum2 += residual_px_[i].squaredNorm();
        ++count;
      }
    }
    const double rms = count > 0 ? std::sqrt(sum2 / static_cast<double>(count)) : 0.0;
    Report("round done", round, rounds, rms);
    if (round == rounds) break;
    double threshold = thresholds[static_cast<std::size_t>(round - 1)];
    if (round == rounds - 1) threshold = std::max(threshold, options_.outlier_sigmas * rms);
    for (std::size_t i = 0; i < observations_.size(); ++i) {
      if (!valid_[i]) continue;
      // Observations of frames without a solved target cannot be judged;
      // they stay out.
      inlier_[i] = residual_px_[i].allFinite() && residual_px_[i].norm() <= threshold;
    }
    if (Status s = CheckCameraFrames(/*after_solve=*/true); !s.ok()) return s;
  }
  ComputeResiduals();
  const double seconds = std::chrono::duration<double>(Clock::now() - start).count();
  RigCalibrationResult result = Summarise(seconds);
  // A solve whose inliers still reproject badly has not found the rig.
  if (!(result.rms_reprojection_px <= options_.max_inlier_rms_px)) {
    return FailedPreconditionError(fmt::format(
        "the bundle adjustment did not converge to a consistent rig: inlier RMS reprojection "
        "error {:.2f} px after {} rounds (at most {:.2f} px accepted); check the intrinsics "
        "(--intrinsics, or "
        "--refine-intrinsics), the wand file and sync",
        result.rms_reprojection_px, result.rounds, options_.max_inlier_rms_px));
  }
  // Rounds of outlier rejection always leave inliers that fit; when they are
  // too few of the data, the data do not fit one rig (wrong intrinsics, a
  // bent wand, cameras out of sync).
  std::int64_t given = 0;
  std::int64_t flagged = 0;
  for (const auto& camera : result.cameras) {
    given += camera.observations;
    flagged += camera.outliers;
  }
  if (given > 0 && static_cast<double>(flagged) > kMaxOutlierShare * static_cast<double>(given)) {
    return FailedPreconditionError(
        fmt::format("the bundle adjustment did not converge to a consistent rig: {:.0f}% of the {} "
                    "observations are "
                    "outliers (at most {:.0f}% expected); check the intrinsics (--intrinsics, or "
                    "--refine-intrinsics), "
                    "the wand file and sync",
                    100.0 * static_cast<double>(flagged) / static_cast<double>(given), given,
                    100.0 * kMaxOutlierShare));
  }
  return result;
}

RigCalibrationResult RigSolver::Summarise(double seconds) const {
  RigCalibrationResult result;
  result.metric = mode_ == Mode::kWand || options_.scale_cameras.has_value();
  result.residual_px = residual_px_;
  SummariseCameras(&result);
  MeasureSolvedFigures(&result);
  result.rounds = rounds_done_;
  result.iterations = iterations_;
  result.solve_seconds = seconds;
  // Without a scale the ray error is in the rig's arbitrary unit: no grade
  // until the floor (or a known distance) sets the scale.
  result.grade = result.metric
                     ? GradeCalibration(result.mean_ray_error_mm, result.wand_length_std_mm)
                     : CalibrationGrade::kUngraded;
  result.termination = last_termination_;
  if (!result.metric) {
    result.warnings.push_back(
        "no metric scale: the mean ray error is in the rig's own unit (the first cameras' "
        "distance); "
        "`mocap calibrate floor` sets the scale from the L-frame");
  }
  result.warnings.insert(result.warnings.end(), warnings_.begin(), warnings_.end());
  result.rig.cameras = SolvedCameras();
  RecordInRig(&result);
  return result;
}

// Per camera: observations, inliers, outliers, RMS and coverage (warning
// where the prop covered little of the image); the outlier flags and the
// RMS over all inliers.
void RigSolver::SummariseCameras(RigCalibrationResult* result) const {
  result->outlier.assign(observations_.size(), false);
  const std::size_t n = cameras_.size();
  std::vector<double> sum2(n, 0.0);
  std::vector<std::set<std::size_t>> frames(n);
  std::vector<std::set<int>> cells(n);
  result->cameras.resize(n);
  double total2 = 0.0;
  std::int64_t total = 0;
  for (std::size_t c = 0; c < n; ++c) result->cameras[c].id = cameras_[c].id;
  for (std::size_t i = 0; i < observations_.size(); ++i) {
    const MarkerObservation& o = observations_[i];
    CameraCalibrationQuality& q = result->cameras[static_cast<std::size_t>(o.camera)];
    ++q.observations;
    const bool judged = residual_px_[i].allFinite();
    if (!valid_[i] || (judged && !inlier_[i])) {
      result->outlier[i] = true;
      ++q.outliers;
      continue;
    }
    if (!inlier_[i] || !judged) continue;
    ++q.inliers;
    const double r2 = residual_px_[i].squaredNorm();
    sum2[static_cast<std::size_t>(o.camera)] += r2;
    total2 += r2;
    ++total;
    frames[static_cast<std::size_t>(o.camera)].insert(slot_of_observation_[i]);
    const CameraModel& model = cameras_[static_cast<std::size_t>(o.camera)].model;
    const int cx = CoverageCell(o.pixel_px.x(), model.width_px());
    const int cy = CoverageCell(o.pixel_px.y(), model.height_px());
    cells[static_cast<std::size_t>(o.camera)].insert(cy * kCoverageGrid + cx);
  }
  for (std::size_t c = 0; c < n; ++c) {
    CameraCalibrationQuality& q = result->cameras[c];
    q.frames = static_cast<std::int64_t>(frames[c].size());
    q.rms_reprojection_px =
        q.inliers > 0 ? std::sqrt(sum2[c] / static_cast<double>(q.inliers)) : 0.0;
    q.coverage_fraction = static_cast<double>(cells[c].size()) / (kCoverageGrid * kCoverageGrid);
    if (q.coverage_fraction < 0.15) {
      result->warnings.push_back(fmt::format(
          "camera {}: the {} covered {:.0f}% of the image; wave it through the corners too",
          q.id.str(), mode_ == Mode::kWand ? "wand" : "marker", 100.0 * q.coverage_fraction));
    }
  }
  result->rms_reprojection_px = total > 0 ? std::sqrt(total2 / static_cast<double>(total)) : 0.0;
}

// Ray error and free wand length from the final cameras; frames with a
// solved target.
void RigSolver::MeasureSolvedFigures(RigCalibrationResult* result) const {
  // std::vector<bool> has no contiguous storage to view as a span.
  const std::unique_ptr<bool[]> use(new bool[observations_.size()]);
  for (std::size_t i = 0; i < observations_.size(); ++i) {
    use[i] = inlier_[i] && residual_px_[i].allFinite();
  }
  for (std::size_t s = 0; s < frames_.size(); ++s) result->frames_used += targets_[s].valid ? 1 : 0;
  Rig solved;
  solved.cameras = SolvedCameras();
  const PropFigures figures = MeasurePropFigures(
      solved, observations_, wand_, std::span<const bool>(use.get(), observations_.size()));
  result->mean_ray_error_mm = figures.mean_ray_error_mm;
  if (mode_ == Mode::kWand) {
    result->wand_length_nominal_mm = 1000.0 * wand_->length_m();
    result->wand_length_mean_mm = figures.wand_length_mean_mm;
    result->wand_length_std_mm = figures.wand_length_std_mm;
  }
}

// The rig file's provenance (source, gauge, prop, scale, grade) and quality
// figures.
void RigSolver::RecordInRig(RigCalibrationResult* result) const {
  Rig& rig = result->rig;
  rig.provenance["source"] =
      mode_ == Mode::kWand ? "mocap calibrate wand" : "mocap calibrate points";
  rig.provenance["created"] = ProvenanceTimestamp();
  rig.provenance["gauge"] =
      "world = camera " + cameras_[0].id.str() + " frame (until the floor is set)";
  if (mode_ == Mode::kWand) {
    rig.provenance["wand"] = fmt::format("{} ({} markers, {:.1f} mm)", wand_->name, MarkerCount(),
                                         1000.0 * wand_->length_m());
    rig.provenance["scale"] = "wand";
  } else if (options_.scale_cameras) {
    rig.provenance["scale"] =
        fmt::format("cameras {} and {} {:.1f} mm apart",
                    cameras_[static_cast<std::size_t>(options_.scale_cameras->first)].id.str(),
                    cameras_[static_cast<std::size_t>(options_.scale_cameras->second)].id.str(),
                    1000.0 * options_.scale_distance_m);
  } else {
    rig.provenance["scale"] = "unknown";
  }
  rig.provenance["intrinsics"] = options_.refine_intrinsics ? "refined" : "fixed";
  rig.provenance["grade"] = std::string(CalibrationGradeName(result->grade));
  rig.quality["rms_reprojection_px"] = result->rms_reprojection_px;
  rig.quality["mean_ray_error_mm"] = result->mean_ray_error_mm;
  rig.quality["frames_used"] = static_cast<double>(result->frames_used);
  if (result->wand_length_mean_mm) {
    rig.quality["wand_length_mean_mm"] = *result->wand_length_mean_mm;
    rig.quality["wand_length_std_mm"] = *result->wand_length_std_mm;
  }
  std::int64_t outliers = 0;
  for (const auto& q : result->cameras) {
    outliers += q.outliers;
    rig.quality["rms_reprojection_px." + q.id.str()] = q.rms_reprojection_px;
  }
  rig.quality["outliers"] = static_cast<double>(outliers);
}

}  // namespace

Status ValidateRigSolveOptions(const RigSolveOptions& options, int camera_count) {
  if (!options.lens_groups.empty() &&
      static_cast<int>(options.lens_groups.size()) != camera_count) {
    return InvalidArgumentError(fmt::format("lens_groups has {} entries for {} cameras",
                                            options.lens_groups.size(), camera_count));
  }
  for (double t : options.round_thresholds_px) {
    if (!(t > 0.0 && std::isfinite(t)))
      return InvalidArgumentError("outlier thresholds must be positive pixels");
  }
  if (!(options.outlier_sigmas > 0.0))
    return InvalidArgumentError("outlier_sigmas must be positive");
  if (!(options.robust_loss_px > 0.0))
    return InvalidArgumentError("robust_loss_px must be positive");
  if (!(options.max_inlier_rms_px > 0.0))
    return InvalidArgumentError("max_inlier_rms_px must be positive");
  if (options.max_iterations < 1) return InvalidArgumentError("max_iterations must be at least 1");
  if (options.min_frames_per_camera < 1)
    return InvalidArgumentError("min_frames_per_camera must be at least 1");
  if (options.scale_cameras) {
    const auto [a, b] = *options.scale_cameras;
    if (a < 0 || b < 0 || a >= camera_count || b >= camera_count || a == b) {
      return InvalidArgumentError("scale cameras must be two different cameras of the rig");
    }
    if (!(options.scale_distance_m > 0.0 && std::isfinite(options.scale_distance_m))) {
      return InvalidArgumentError("the scale distance must be a positive length");
    }
  }
  return Status::Ok();
}

std::string_view CalibrationGradeName(CalibrationGrade grade) {
  switch (grade) {
    case CalibrationGrade::kExceptional:
      return "exceptional";
    case CalibrationGrade::kExcellent:
      return "excellent";
    case CalibrationGrade::kGreat:
      return "great";
    case CalibrationGrade::kGood:
      return "good";
    case CalibrationGrade::kFair:
      return "fair";
    case CalibrationGrade::kPoor:
      return "poor";
    case CalibrationGrade::kUngraded:
      return "ungraded (no scale)";
  }
  return "?";
}

CalibrationGrade GradeCalibration(double mean_ray_error_mm,
                                  std::optional<double> wand_length_std_mm) {
  const double figure = std::max(mean_ray_error_mm, wand_length_std_mm.value_or(0.0));
  if (!std::isfinite(figure)) return CalibrationGrade::kPoor;
  if (figure < 0.3) return CalibrationGrade::kExceptional;
  if (figure < 0.6) return CalibrationGrade::kExcellent;
  if (figure < 1.0) return CalibrationGrade::kGreat;
  if (figure < 1.5) return CalibrationGrade::kGood;
  if (figure < 3.0) return CalibrationGrade::kFair;
  return CalibrationGrade::kPoor;
}

std::string RigCalibrationResult::BriefReport() const {
  return fmt::format(
      "{} cameras, {} frames, {} rounds, {} iterations ({}); reprojection RMS {:.3f} px, "
      "ray error {:.3f} mm, grade {}",
      cameras.size(), frames_used, rounds, iterations, TerminationName(termination),
      rms_reprojection_px, mean_ray_error_mm, CalibrationGradeName(grade));
}

Result<RigCalibrationResult> CalibrateRigFromWand(std::span<const RigCamera> cameras,
                                                  std::span<const MarkerObservation> observations,
                                                  const WandGeometry& wand,
                                                  const RigSolveOptions& options) {
  RigSolver solver(cameras, observations, Mode::kWand, &wand, options);
  return solver.Run();
}

Result<RigCalibrationResult> CalibrateRigFromPoints(std::span<const RigCamera> cameras,
                                                    std::span<const MarkerObservation> observations,
                                                    const RigSolveOptions& options) {
  RigSolver solver(cameras, observations, Mode::kPoints, nullptr, options);
  return solver.Run();
}

PropFigures MeasurePropFigures(const Rig& rig, std::span<const MarkerObservation> observations,
                               const WandGeometry* wand, std::span<const bool> use) {
  // Reading past `use` would be undefined.
  MOCAP_CHECK(use.empty() || use.size() == observations.size(),
              fmt::format("MeasurePropFigures: {} use flags for {} observations", use.size(),
                          observations.size()));
  PropFigures figures;
  // (frame, marker) -> rays.
  std::map<std::pair<std::int64_t, int>, std::vector<WorldRay>> rays;
  for (std::size_t i = 0; i < observations.size(); ++i) {
    if (!use.empty() && !use[i]) continue;
    const MarkerObservation& o = observations[i];
    if (o.camera < 0 || o.camera >= static_cast<int>(rig.cameras.size())) continue;
    const RigCamera& camera = rig.cameras[static_cast<std::size_t>(o.camera)];
    auto ray_in_cam = camera.model.RayInCam(o.pixel_px);
    if (!ray_in_cam) continue;
    const RigidTransform world_from_cam = camera.cam_from_world.Inverse();
    rays[{o.frame, o.marker}].push_back(
        {world_from_cam.translation_m(), world_from_cam.rotation() * *ray_in_cam});
  }
  const int last = wand != nullptr ? static_cast<int>(wand->marker_positions_m.size()) - 1 : 0;
  std::map<std::int64_t, std::pair<std::optional<Eigen::Vector3d>, std::optional<Eigen::Vector3d>>>
      ends;
  std::set<std::int64_t> frames;
  double ray_sum = 0.0;
  std::int64_t ray_count = 0;
  for (const auto& [key, marker_rays] : rays) {
    auto x = IntersectRays(marker_rays);
    if (!x) continue;
    frames.insert(key.first);
    double sum = 0.0;
    for (const WorldRay& ray : marker_rays) sum += RayDistance(ray, *x);
    ray_sum += sum / static_cast<double>(marker_rays.size());
    ++ray_count;
    if (wand != nullptr && key.second == 0) ends[key.first].first = x;
    if (wand != nullptr && key.second == last) ends[key.first].second = x;
  }
  figures.frames = static_cast<std::int64_t>(frames.size());
  figures.mean_ray_error_mm =
      ray_count > 0 ? 1000.0 * ray_sum / static_cast<double>(ray_count) : 0.0;
  std::vector<double> lengths;
  for (const auto& [frame, pair] : ends) {
    if (pair.first && pair.second) lengths.push_back((*pair.second - *pair.first).norm());
  }
  if (!lengths.empty()) {
    const double mean =
        std::accumulate(lengths.begin(), lengths.end(), 0.0) / static_cast<double>(lengths.size());
    double var = 0.0;
    for (double l : lengths) var += (l - mean) * (l - mean);
    var /= static_cast<double>(std::max<std::size_t>(1, lengths.size() - 1));
    figures.wand_length_mean_mm = 1000.0 * mean;
    figures.wand_length_std_mm = 1000.0 * std::sqrt(var);
  }
  return figures;
}

std::vector<MarkerObservation> SingleMarkerObservations(std::span<const BlobFrame> frames) {
  std::vector<MarkerObservation> observations;
  for (const BlobFrame& frame : frames) {
    for (const CameraBlobs& view : frame.views) {
      if (view.blobs_px.size() != 1) continue;
      observations.push_back({frame.frame, view.camera, 0, view.blobs_px.front()});
    }
  }
  return observations;
}

Result<std::vector<RigCamera>> InitialCameras(const Rig& models, std::span<const CameraId> ids,
                                              std::string_view models_name,
                                              bool* one_model_for_all) {
  *one_model_for_all = false;
  std::vector<RigCamera> cameras;
  if (ids.empty()) {
    cameras = models.cameras;
  } else if (models.cameras.size() == 1 && !models.Find(ids.front())) {
    // One lens model for every camera of the take.
    for (const CameraId& id : ids) {
      RigCamera camera = models.cameras.front();
      camera.id = id;
      cameras.push_back(camera);
    }
    *one_model_for_all = true;
  } else {
    for (const CameraId& id : ids) {
      const RigCamera* camera = models.Find(id);
      if (camera == nullptr) {
        return NotFoundError(
            fmt::format("camera {} of the take has no intrinsics in {}", id.str(), models_name));
      }
      cameras.push_back(*camera);
    }
  }
  for (RigCamera& camera : cameras) camera.cam_from_world = RigidTransform::Identity();
  return cameras;
}

}  // namespace mocap::calib
