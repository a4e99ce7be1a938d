#include "mocap/reconstruct/skeleton_solver.h"

#include <fmt/format.h>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <optional>
#include <string>
#include <thread>
#include <unordered_map>
#include <utility>
#include <vector>

#include "mocap/calib/geometry.h"
#include "mocap/core/euler.h"

namespace mocap::reconstruct {
namespace {

// Fewer markers than this cannot fix the root's six degrees of freedom.
constexpr int kMinMarkersPerFrame = 3;
// The fit stops once no parameter moves more than this (radians or metres;
// 1e-8 rad is 6e-7 degrees) or a step gains less than this share of the
// cost.
constexpr double kStepTolerance = 1e-8;
constexpr double kCostTolerance = 1e-8;
// Levenberg-Marquardt damping: start, bounds, and the factor it moves by.
constexpr double kInitialDamping = 1e-4;
constexpr double kMinDamping = 1e-10;
constexpr double kMaxDamping = 1e8;
constexpr double kDampingFactor = 10.0;
// Keeps the damped diagonal positive for parameters nothing constrains.
constexpr double kDiagonalFloor = 1e-12;
// A frame rejects at most this share of its markers as outliers: beyond
// that the fit itself is suspect, not the markers.
constexpr double kMaxRejectedShare = 0.25;
constexpr int kMaxRejectionRounds = 3;
constexpr int kDetectionIterations = 8;
// Marker errors enter the cost through a Cauchy loss of this share of the
// outlier distance: least squares for errors well inside it (a 1 mm error
// weighs 0.4% less), while an outlier's pull fades with its distance
// instead of growing, so it cannot drag a limb out of place before it is
// rejected.
constexpr double kCauchyScaleShare = 0.5;
// Weighted Procrustes is rank deficient (one point, or points on a line
// through the joint) below this ratio of the second to the first singular
// value; the initialisation then turns by the smallest rotation instead.
constexpr double kRankRatio = 1e-3;
// CompareJointAngles: a segment whose rotation stays within this of its base
// rotation in both motions is "without motion" and skipped.
constexpr double kStillRad = 1e-9;

Eigen::Matrix3d Skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
  return m;
}

// Exponential map of so(3) as a unit quaternion.
Eigen::Quaterniond ExpRotation(const Eigen::Vector3d& rotation_vector) {
  const double angle = rotation_vector.norm();
  if (angle < 1e-12) {
    return Eigen::Quaterniond(1.0, 0.5 * rotation_vector.x(), 0.5 * rotation_vector.y(),
                              0.5 * rotation_vector.z())
        .normalized();
  }
  const double s = std::sin(0.5 * angle) / angle;
  return Eigen::Quaterniond(std::cos(0.5 * angle), s * rotation_vector.x(), s * rotation_vector.y(),
                            s * rotation_vector.z());
}

// Logarithm of a unit quaternion: the rotation vector, angle in [0, pi].
Eigen::Vector3d LogRotation(const Eigen::Quaterniond& q_in) {
  Eigen::Quaterniond q = q_in;
  if (q.w() < 0.0) q.coeffs() = -q.coeffs();
  const Eigen::Vector3d v = q.vec();
  const double sin_half = v.norm();
  if (sin_half < 1e-12) return 2.0 * v;
  const double angle = 2.0 * std::atan2(sin_half, q.w());
  return (angle / sin_half) * v;
}

// Inverse of the right Jacobian of SO(3): d log(R exp(d)) / d d at d = 0.
Eigen::Matrix3d InverseRightJacobian(const Eigen::Vector3d& phi) {
  const double angle = phi.norm();
  const Eigen::Matrix3d k = Skew(phi);
  double c;
  if (angle < 1e-4) {
    c = 1.0 / 12.0 + angle * angle / 720.0;
  } else if (std::sin(angle) < 1e-12) {  // a half turn: the limit of the term below
    c = 1.0 / (angle * angle);
  } else {
    c = 1.0 / (angle * angle) - (1.0 + std::cos(angle)) / (2.0 * angle * std::sin(angle));
  }
  return Eigen::Matrix3d::Identity() + 0.5 * k + c * k * k;
}

struct ModelMarker {
  int segment = 0;
  Eigen::Vector3d offset_in_segment_m = Eigen::Vector3d::Zero();
  int column = 0;  // in the trajectories
  // [chain_begin, chain_end) in Model::chain: the solved segments this
  // marker hangs from, its own (if solved) first.
  int chain_begin = 0;
  int chain_end = 0;
};

// The skeleton and markers reduced to what the solver needs.
struct Model {
  int num_segments = 0;
  std::vector<int> parent;  // -1 for a root
  std::vector<RigidTransform> base;
  // First parameter of the segment's rotation; -1 for a segment kept at its
  // base pose (no marker on it or below it, or an end site). A root's
  // translation follows its rotation (3 more parameters).
  std::vector<int> dof;
  int num_dofs = 0;
  std::vector<int> solved;  // segments with parameters, parents first
  std::vector<ModelMarker> markers;
  std::vector<int> chain;
  // Per segment: markers on it (indices into `markers`), and for segments
  // with none, the markers of the nearest descendant generation that has
  // some (initialisation only).
  std::vector<std::vector<int>> own_markers;
  std::vector<std::vector<int>> proxy_markers;
  int min_markers_per_frame = kMinMarkersPerFrame;
};

struct Observation {
  int marker = 0;  // into Model::markers
  Eigen::Vector3d measured_m = Eigen::Vector3d::Zero();
  double weight = 1.0;
  bool used = true;
};

struct Pose {
  std::vector<RigidTransform> local;  // parent_from_segment (root: world_from_root)
  std::vector<RigidTransform> world;  // world_from_segment, after ComputeWorld
};

struct ChunkStats {
  int frames_solved = 0;
  int frames_missing = 0;
  double sum_sq_m2 = 0.0;
  std::int64_t samples = 0;
  double max_m = 0.0;
  std::int64_t rejected = 0;
  std::vector<int> not_converged;  // frames
};

// The skeleton's hierarchy and base poses.
Status AddSegments(const MarkerSet& set, Model& model) {
  const Skeleton& skeleton = set.skeleton;
  model.num_segments = skeleton.size();
  if (model.num_segments == 0)
    return InvalidArgumentError("marker set '" + set.name + "' has an empty skeleton");
  model.parent.resize(static_cast<std::size_t>(model.num_segments));
  model.base.resize(static_cast<std::size_t>(model.num_segments));
  for (int s = 0; s < model.num_segments; ++s) {
    const Segment& segment = skeleton.segment(SegmentIndex(s));
    model.parent[static_cast<std::size_t>(s)] =
        segment.parent.valid() ? segment.parent.value() : -1;
    model.base[static_cast<std::size_t>(s)] = segment.parent_from_segment_base;
    if (!segment.parent_from_segment_base.translation_m().allFinite() ||
        !segment.parent_from_segment_base.rotation().coeffs().allFinite()) {
      return InvalidArgumentError("marker set skeleton segment " + segment.name +
                                  " has a non-finite base pose");
    }
  }
  return Status::Ok();
}

// The set's markers that have a trajectory column; returns per segment
// whether a marker rides on it or below it.
Result<std::vector<char>> AddMarkers(const MarkerSet& set, const MarkerTrajectories& trajectories,
                                     Model& model) {
  std::unordered_map<std::string, int> column_of;
  for (int c = 0; c < trajectories.num_markers(); ++c) {
    column_of.emplace(trajectories.marker_names[static_cast<std::size_t>(c)], c);
  }
  std::vector<char> has_marker_below(static_cast<std::size_t>(model.num_segments), 0);
  for (const MarkerModel& m : set.markers) {
    if (!m.segment.valid() || m.segment.value() >= model.num_segments) {
      return InvalidArgumentError("marker set marker " + m.name + " rides on segment " +
                                  std::to_string(m.segment.valid() ? m.segment.value() : -1) +
                                  ", which the skeleton (" + std::to_string(model.num_segments) +
                                  " segments) lacks");
    }
    if (!m.offset_in_segment_m.allFinite()) {
      return InvalidArgumentError("marker set marker " + m.name + " has a non-finite offset");
    }
    const auto found = column_of.find(m.name);
    if (found == column_of.end()) continue;
    ModelMarker marker;
    marker.segment = m.segment.value();
    marker.offset_in_segment_m = m.offset_in_segment_m;
    marker.column = found->second;
    model.markers.push_back(marker);
    for (int s = marker.segment; s >= 0; s = model.parent[static_cast<std::size_t>(s)]) {
      has_marker_below[static_cast<std::size_t>(s)] = 1;
    }
  }
  if (model.markers.empty()) {
    return NotFoundError("none of the " + std::to_string(trajectories.num_markers()) +
                         " trajectory markers is named as a marker of set '" + set.name + "'");
  }
  return has_marker_below;
}

// Parameters: a rotation per moving joint, plus a translation per root.
// A root with no markers anywhere below it keeps its base pose. Then each
// marker's chain of solved segments.
void AssignDofs(const Skeleton& skeleton, const std::vector<char>& has_marker_below, Model& model) {
  model.dof.assign(static_cast<std::size_t>(model.num_segments), -1);
  for (int s = 0; s < model.num_segments; ++s) {
    const bool root = model.parent[static_cast<std::size_t>(s)] < 0;
    const bool end_site = skeleton.segment(SegmentIndex(s)).end_site;
    if (!has_marker_below[static_cast<std::size_t>(s)] || (end_site && !root)) continue;
    model.dof[static_cast<std::size_t>(s)] = model.num_dofs;
    model.num_dofs += root ? 6 : 3;
    model.solved.push_back(s);
  }
  for (ModelMarker& marker : model.markers) {
    marker.chain_begin = static_cast<int>(model.chain.size());
    for (int s = marker.segment; s >= 0; s = model.parent[static_cast<std::size_t>(s)]) {
      if (model.dof[static_cast<std::size_t>(s)] >= 0) model.chain.push_back(s);
    }
    marker.chain_end = static_cast<int>(model.chain.size());
  }
}

// Per segment its own markers, and for solved segments with none the
// markers of the nearest descendant generation that has some.
void AssignInitialisationMarkers(Model& model) {
  model.own_markers.resize(static_cast<std::size_t>(model.num_segments));
  model.proxy_markers.resize(static_cast<std::size_t>(model.num_segments));
  for (int i = 0; i < static_cast<int>(model.markers.size()); ++i) {
    model.own_markers[static_cast<std::size_t>(model.markers[static_cast<std::size_t>(i)].segment)]
        .push_back(i);
  }
  for (int s : model.solved) {
    if (!model.own_markers[static_cast<std::size_t>(s)].empty()) continue;
    // Nearest generation below s with markers: the depth of each marker's
    // segment under s, smallest wins.
    int best_depth = std::numeric_limits<int>::max();
    for (int i = 0; i < static_cast<int>(model.markers.size()); ++i) {
      int depth = 0;
      int a = model.markers[static_cast<std::size_t>(i)].segment;
      while (a >= 0 && a != s) {
        a = model.parent[static_cast<std::size_t>(a)];
        ++depth;
      }
      if (a != s) continue;
      if (depth < best_depth) {
        best_depth = depth;
        model.proxy_markers[static_cast<std::size_t>(s)].clear();
      }
      if (depth == best_depth) model.proxy_markers[static_cast<std::size_t>(s)].push_back(i);
    }
  }
}

Result<Model> BuildModel(const MarkerSet& set, const MarkerTrajectories& trajectories,
                         const SkeletonSolveOptions& options) {
  Model model;
  if (Status s = AddSegments(set, model); !s.ok()) return s;
  MOCAP_ASSIGN_OR_RETURN(const std::vector<char> has_marker_below,
                         AddMarkers(set, trajectories, model));
  AssignDofs(set.skeleton, has_marker_below, model);
  AssignInitialisationMarkers(model);
  const double needed = options.min_marker_fraction * set.num_markers();
  model.min_markers_per_frame =
      std::max(kMinMarkersPerFrame, static_cast<int>(std::ceil(needed - 1e-9)));
  return model;
}

// Per-thread solver state; every buffer is sized once, so solving a frame
// does not allocate.
class FrameSolver {
 public:
  FrameSolver(const Model& model, const SkeletonSolveOptions& options)
      : model_(model),
        options_(options),
        smooth_sqrt_(options.smoothness_m_per_rad),
        cauchy_scale_sq_m2_(std::pow(kCauchyScaleShare * options.outlier_distance_m, 2)),
        hessian_(model.num_dofs, model.num_dofs),
        damped_(model.num_dofs, model.num_dofs),
        gradient_(model.num_dofs),
        step_(model.num_dofs),
        llt_(model.num_dofs) {
    for (Pose* pose : {&current_, &trial_, &start_, &previous_, &best_, &prior_}) {
      pose->local = model.base;
      pose->world = model.base;
      ComputeWorld(*pose);
    }
    observations_.reserve(model.markers.size());
    saved_used_.reserve(model.markers.size());
    outliers_.reserve(model.markers.size());
    points_a_.reserve(model.markers.size());
    points_b_.reserve(model.markers.size());
    // A chain's blocks: one per solved segment, and the root's translation.
    std::size_t longest_chain = 0;
    for (const ModelMarker& m : model.markers) {
      longest_chain =
          std::max(longest_chain, static_cast<std::size_t>(m.chain_end - m.chain_begin));
    }
    jacobian_blocks_.resize(longest_chain + 1);
    world_rotation_.resize(static_cast<std::size_t>(model.num_segments));
  }

  // Solves frames [begin, end) into `motion`; the first frame and any
  // frame after a missing one start from a global initialisation.
  void Solve(const MarkerTrajectories& trajectories, int begin, int end, Motion& motion,
             ChunkStats& stats) {
    bool warm = false;
    for (int f = begin; f < end; ++f) {
      Gather(trajectories, f);
      if (static_cast<int>(observations_.size()) < model_.min_markers_per_frame) {
        for (int s = 0; s < model_.num_segments; ++s) {
          motion.set_present(FrameIndex(f), SegmentIndex(s), false);
        }
        ++stats.frames_missing;
        warm = false;
        continue;
      }
      if (!SolveFrame(warm, stats)) stats.not_converged.push_back(f);
      warm = true;
      previous_.local = current_.local;
      previous_.world = current_.world;
      for (int s = 0; s < model_.num_segments; ++s) {
        motion.set_parent_from_segment(FrameIndex(f), SegmentIndex(s),
                                       current_.local[static_cast<std::size_t>(s)]);
        motion.set_present(FrameIndex(f), SegmentIndex(s), true);
      }
      for (const Observation& o : observations_) {
        if (!o.used) continue;
        const double d = MarkerError(current_, o).norm();
        stats.sum_sq_m2 += d * d;
        stats.max_m = std::max(stats.max_m, d);
        ++stats.samples;
      }
      ++stats.frames_solved;
    }
  }

 private:
  void Gather(const MarkerTrajectories& trajectories, int frame) {
    observations_.clear();
    const bool has_source = !trajectories.source.empty();
    for (int i = 0; i < static_cast<int>(model_.markers.size()); ++i) {
      const std::size_t k =
          trajectories.Offset(frame, model_.markers[static_cast<std::size_t>(i)].column);
      const Eigen::Vector3d& p = trajectories.positions_m[k];
      if (!p.allFinite()) continue;
      // Single-ray samples lie on a real ray: they count as measured.
      double weight = 1.0;
      if (has_source) {
        const SampleSource source = trajectories.source[k];
        if (source == SampleSource::kMissing) continue;
        if (source == SampleSource::kFilled) weight = options_.filled_weight;
      }
      if (weight <= 0.0) continue;
      observations_.push_back({i, p, weight, true});
    }
  }

  // Fit with outlier rejection from the previous frame's pose (warm) or a
  // global initialisation; a warm fit that rejects markers is tried again
  // from the initialisation, in case the warm start was what went wrong.
  // Whether the fit kept converged.
  bool SolveFrame(bool warm, ChunkStats& stats) {
    if (warm) {
      CopyPose(previous_, start_);
      CopyPose(previous_, prior_);
    } else {
      Initialise();
      CopyPose(current_, start_);
      CopyPose(current_, prior_);
    }
    double cost = 0.0;
    bool converged = false;
    int rejected = FitWithRejection(cost, converged);
    if (warm && rejected > 0) {
      CopyPose(current_, best_);
      saved_used_.clear();
      for (const Observation& o : observations_) saved_used_.push_back(o.used);
      const double warm_cost = cost;
      for (Observation& o : observations_) o.used = true;
      Initialise();
      CopyPose(current_, start_);
      double cold_cost = 0.0;
      bool cold_converged = false;
      const int cold_rejected = FitWithRejection(cold_cost, cold_converged);
      if (cold_rejected > rejected || (cold_rejected == rejected && cold_cost >= warm_cost)) {
        CopyPose(best_, current_);
        for (std::size_t i = 0; i < observations_.size(); ++i)
          observations_[i].used = saved_used_[i];
      } else {
        rejected = cold_rejected;
        converged = cold_converged;
      }
    }
    stats.rejected += rejected;
    return converged;
  }

  // Fits from start_, leaves out the markers beyond the outlier distance
  // and fits again from there, until none is left beyond it (or the cap on
  // rejections is reached: then the worst go first). The Cauchy loss keeps
  // an outlier from dragging the first fit far, so the refit starts close;
  // and the fits that look for outliers stop after kDetectionIterations (a
  // limb creeping towards an outlier converges slowly, but its outlier
  // shows long before). Returns the number left out; `converged`: whether
  // the last fit met its tolerance.
  int FitWithRejection(double& cost, bool& converged) {
    const int max_rejected =
        static_cast<int>(kMaxRejectedShare * static_cast<double>(observations_.size()));
    const int detection_iterations = std::min(options_.max_iterations, kDetectionIterations);
    int used = static_cast<int>(observations_.size());
    int rejected = 0;
    int iterations_left = options_.max_iterations;
    CopyPose(start_, current_);
    converged = false;
    cost = Fit(detection_iterations, converged);
    iterations_left -= detection_iterations;
    for (int round = 0; round < kMaxRejectionRounds; ++round) {
      const int allowed = std::min(max_rejected - rejected, used - model_.min_markers_per_frame);
      outliers_.clear();
      for (int i = 0; i < static_cast<int>(observations_.size()) && allowed > 0; ++i) {
        const Observation& o = observations_[static_cast<std::size_t>(i)];
        if (!o.used) continue;
        const double d = MarkerError(current_, o).norm();
        if (d > options_.outlier_distance_m) outliers_.emplace_back(d, i);
      }
      if (outliers_.empty()) {
        if (converged || iterations_left <= 0) break;
        // No outlier: finish the fit, then look once more.
        cost = Fit(iterations_left, converged);
        iterations_left = 0;
        continue;
      }
      if (static_cast<int>(outliers_.size()) > allowed) {
        std::partial_sort(outliers_.begin(), outliers_.begin() + allowed, outliers_.end(),
                          [](const auto& a, const auto& b) { return a.first > b.first; });
        outliers_.resize(static_cast<std::size_t>(allowed));
      }
      for (const auto& [distance_m, i] : outliers_) {
        observations_[static_cast<std::size_t>(i)].used = false;
      }
      rejected += static_cast<int>(outliers_.size());
      used -= static_cast<int>(outliers_.size());
      cost = Fit(options_.max_iterations, converged);
      iterations_left = 0;
    }
    return rejected;
  }

  static void CopyPose(const Pose& from, Pose& to) {
    std::copy(from.local.begin(), from.local.end(), to.local.begin());
    std::copy(from.world.begin(), from.world.end(), to.world.begin());
  }

  void ComputeWorld(Pose& pose) const {
    for (int s = 0; s < model_.num_segments; ++s) {
      const int p = model_.parent[static_cast<std::size_t>(s)];
      pose.world[static_cast<std::size_t>(s)] =
          p < 0 ? pose.local[static_cast<std::size_t>(s)]
                : pose.world[static_cast<std::size_t>(p)] * pose.local[static_cast<std::size_t>(s)];
    }
  }

  Eigen::Vector3d ModelPosition(const Pose& pose, const ModelMarker& marker) const {
    return pose.world[static_cast<std::size_t>(marker.segment)] * marker.offset_in_segment_m;
  }
  Eigen::Vector3d MarkerError(const Pose& pose, const Observation& o) const {
    return ModelPosition(pose, model_.markers[static_cast<std::size_t>(o.marker)]) - o.measured_m;
  }

  Eigen::Vector3d SmoothnessResidual(const Pose& pose, int s) const {
    const Eigen::Quaterniond prior_from_pose =
        prior_.local[static_cast<std::size_t>(s)].rotation().conjugate() *
        pose.local[static_cast<std::size_t>(s)].rotation();
    return LogRotation(prior_from_pose);
  }

  // Cauchy loss of a squared marker error and its derivative (the weight
  // of that marker in the Gauss-Newton step), square metres.
  double RobustLoss(double error_sq_m2) const {
    return cauchy_scale_sq_m2_ * std::log1p(error_sq_m2 / cauchy_scale_sq_m2_);
  }
  double RobustWeight(double error_sq_m2) const {
    return 1.0 / (1.0 + error_sq_m2 / cauchy_scale_sq_m2_);
  }

  // Cost in square metres; `pose.world` must be current.
  double Cost(const Pose& pose) const {
    double cost = 0.0;
    for (const Observation& o : observations_) {
      if (o.used) cost += o.weight * RobustLoss(MarkerError(pose, o).squaredNorm());
    }
    if (smooth_sqrt_ > 0.0) {
      const double w = smooth_sqrt_ * smooth_sqrt_;
      for (int s : model_.solved) cost += w * SmoothnessResidual(pose, s).squaredNorm();
    }
    return cost;
  }

  // Adds B_a^T B_b into the lower triangle of the Hessian.
  void AddBlock(int row, int col, const Eigen::Matrix3d& block_row,
                const Eigen::Matrix3d& block_col) {
    if (row >= col) {
      hessian_.block<3, 3>(row, col).noalias() += block_row.transpose() * block_col;
    } else {
      hessian_.block<3, 3>(col, row).noalias() += block_col.transpose() * block_row;
    }
  }

  // Gauss-Newton normal equations at current_ (world poses current):
  // rotation increments on the right of each local rotation, so the
  // derivative of a marker p for joint a is -[p - o_a]x R_world_a.
  void BuildNormalEquations() {
    hessian_.setZero();
    gradient_.setZero();
    for (int s : model_.solved) {
      world_rotation_[static_cast<std::size_t>(s)] =
          current_.world[static_cast<std::size_t>(s)].rotation_matrix();
    }
    for (const Observation& o : observations_) {
      if (!o.used) continue;
      const ModelMarker& marker = model_.markers[static_cast<std::size_t>(o.marker)];
      const Eigen::Vector3d p = ModelPosition(current_, marker);
      const Eigen::Vector3d error = p - o.measured_m;
      const double sqrt_w = std::sqrt(o.weight * RobustWeight(error.squaredNorm()));
      const Eigen::Vector3d r = sqrt_w * error;
      // Blocks of three parameters; a root contributes rotation and
      // translation.
      int n = 0;
      for (int c = marker.chain_begin; c < marker.chain_end; ++c) {
        const int s = model_.chain[static_cast<std::size_t>(c)];
        const Eigen::Vector3d& joint_in_world =
            current_.world[static_cast<std::size_t>(s)].translation_m();
        const int dof = model_.dof[static_cast<std::size_t>(s)];
        jacobian_blocks_[static_cast<std::size_t>(n)] = {
            dof, -sqrt_w * Skew(p - joint_in_world) * world_rotation_[static_cast<std::size_t>(s)]};
        ++n;
        if (model_.parent[static_cast<std::size_t>(s)] < 0) {
          jacobian_blocks_[static_cast<std::size_t>(n)] = {dof + 3,
                                                           sqrt_w * Eigen::Matrix3d::Identity()};
          ++n;
        }
      }
      for (int a = 0; a < n; ++a) {
        const auto& [dof_a, block_a] = jacobian_blocks_[static_cast<std::size_t>(a)];
        gradient_.segment<3>(dof_a).noalias() += block_a.transpose() * r;
        for (int b = 0; b <= a; ++b) {
          const auto& [dof_b, block_b] = jacobian_blocks_[static_cast<std::size_t>(b)];
          AddBlock(dof_a, dof_b, block_a, block_b);
        }
      }
    }
    if (smooth_sqrt_ > 0.0) {
      for (int s : model_.solved) {
        const int dof = model_.dof[static_cast<std::size_t>(s)];
        const Eigen::Vector3d phi = SmoothnessResidual(current_, s);
        const Eigen::Matrix3d block = smooth_sqrt_ * InverseRightJacobian(phi);
        gradient_.segment<3>(dof).noalias() += block.transpose() * (smooth_sqrt_ * phi);
        hessian_.block<3, 3>(dof, dof).noalias() += block.transpose() * block;
      }
    }
  }

  void ApplyStep(const Pose& from, Pose& to) const {
    for (int s : model_.solved) {
      const int dof = model_.dof[static_cast<std::size_t>(s)];
      const RigidTransform& local = from.local[static_cast<std::size_t>(s)];
      const Eigen::Quaterniond rotation = local.rotation() * ExpRotation(step_.segment<3>(dof));
      Eigen::Vector3d translation = local.translation_m();
      if (model_.parent[static_cast<std::size_t>(s)] < 0) translation += step_.segment<3>(dof + 3);
      to.local[static_cast<std::size_t>(s)] = RigidTransform(rotation, translation);
    }
    ComputeWorld(to);
  }

  // Levenberg-Marquardt from current_ for at most `max_iterations`;
  // returns the final cost. Converged (`done` true) when a step moves no
  // parameter by more than kStepTolerance, gains less than kCostTolerance of
  // the cost, or no damping gives a better pose.
  double Fit(int max_iterations, bool& done) {
    ComputeWorld(current_);
    double cost = Cost(current_);
    double damping = kInitialDamping;
    done = false;
    for (int iteration = 0; iteration < max_iterations; ++iteration) {
      BuildNormalEquations();
      bool accepted = false;
      bool converged = false;
      while (damping <= kMaxDamping) {
        damped_ = hessian_;
        damped_.diagonal().array() += damping * (hessian_.diagonal().array() + kDiagonalFloor);
        llt_.compute(damped_);
        if (llt_.info() != Eigen::Success) {
          damping *= kDampingFactor;
          continue;
        }
        step_ = -gradient_;
        llt_.solveInPlace(step_);
        if (step_.lpNorm<Eigen::Infinity>() < kStepTolerance) {
          converged = true;
          break;
        }
        ApplyStep(current_, trial_);
        const double trial_cost = Cost(trial_);
        if (trial_cost <= cost) {
          converged = cost - trial_cost <= kCostTolerance * cost;
          std::swap(current_.local, trial_.local);
          std::swap(current_.world, trial_.world);
          cost = trial_cost;
          damping = std::max(kMinDamping, damping / kDampingFactor);
          accepted = true;
          break;
        }
        damping *= kDampingFactor;
      }
      if (!accepted || converged) {
        done = true;
        break;
      }
    }
    return cost;
  }

  // Rotation about `origin` (world frame) that best maps the model points
  // points_a_ onto the measured points_b_ (both relative to the origin),
  // weighted by weights_; the smallest rotation taking the first direction
  // onto the second when the points cannot fix the twist.
  Eigen::Quaterniond FitRotationAboutOrigin() const {
    Eigen::Matrix3d cross = Eigen::Matrix3d::Zero();
    for (std::size_t i = 0; i < points_a_.size(); ++i) {
      cross.noalias() += points_b_[i] * points_a_[i].transpose();
    }
    const Eigen::JacobiSVD<Eigen::Matrix3d> svd(cross, Eigen::ComputeFullU | Eigen::ComputeFullV);
    const Eigen::Vector3d& sigma = svd.singularValues();
    if (sigma(0) <= 0.0) return Eigen::Quaterniond::Identity();
    if (sigma(1) < kRankRatio * sigma(0)) {
      // Rank one: the points all lie along one direction from the origin.
      const Eigen::Vector3d from = svd.matrixV().col(0);
      const Eigen::Vector3d to = svd.matrixU().col(0);
      return Eigen::Quaterniond::FromTwoVectors(from, to);
    }
    Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
    if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0.0) d(2, 2) = -1.0;
    return Eigen::Quaterniond(svd.matrixU() * d * svd.matrixV().transpose());
  }

  // Global initialisation into current_: each root from its own markers
  // (Kabsch) or, lacking three of them, from all its markers in the base
  // pose; then down the chain, each joint turned about its centre so that
  // its markers (or, for a joint without any, those of the nearest segments
  // below it, carried rigidly) line up.
  void Initialise() {
    std::copy(model_.base.begin(), model_.base.end(), current_.local.begin());
    ComputeWorld(current_);
    // Observation per model marker, for the segment-wise lookups below.
    observed_index_.assign(model_.markers.size(), -1);
    for (int i = 0; i < static_cast<int>(observations_.size()); ++i) {
      observed_index_[static_cast<std::size_t>(observations_[static_cast<std::size_t>(i)].marker)] =
          i;
    }
    for (int s : model_.solved) {
      if (model_.parent[static_cast<std::size_t>(s)] < 0) {
        InitialiseRoot(s);
      } else {
        InitialiseJoint(s);
      }
      ComputeWorld(current_);
    }
  }

  void InitialiseRoot(int root) {
    points_a_.clear();
    points_b_.clear();
    for (int i : model_.own_markers[static_cast<std::size_t>(root)]) {
      const int o = observed_index_[static_cast<std::size_t>(i)];
      if (o < 0) continue;
      points_a_.push_back(model_.markers[static_cast<std::size_t>(i)].offset_in_segment_m);
      points_b_.push_back(observations_[static_cast<std::size_t>(o)].measured_m);
    }
    if (points_a_.size() >= 3) {
      if (const auto fit = calib::AlignPoints(points_a_, points_b_, false)) {
        current_.local[static_cast<std::size_t>(root)] = fit->rigid;
        return;
      }
    }
    // Every observed marker below the root, where the base pose has it.
    points_a_.clear();
    points_b_.clear();
    for (const Observation& o : observations_) {
      const ModelMarker& marker = model_.markers[static_cast<std::size_t>(o.marker)];
      int a = marker.segment;
      while (model_.parent[static_cast<std::size_t>(a)] >= 0)
        a = model_.parent[static_cast<std::size_t>(a)];
      if (a != root) continue;
      points_a_.push_back(ModelPosition(current_, marker));
      points_b_.push_back(o.measured_m);
    }
    if (points_a_.empty()) return;
    if (points_a_.size() >= 3) {
      if (const auto fit = calib::AlignPoints(points_a_, points_b_, false)) {
        current_.local[static_cast<std::size_t>(root)] =
            fit->rigid * current_.local[static_cast<std::size_t>(root)];
        return;
      }
    }
    Eigen::Vector3d shift = Eigen::Vector3d::Zero();
    for (std::size_t i = 0; i < points_a_.size(); ++i) shift += points_b_[i] - points_a_[i];
    shift /= static_cast<double>(points_a_.size());
    current_.local[static_cast<std::size_t>(root)] =
        RigidTransform::FromTranslation(shift) * current_.local[static_cast<std::size_t>(root)];
  }

  void InitialiseJoint(int s) {
    const std::vector<int>& own = model_.own_markers[static_cast<std::size_t>(s)];
    const std::vector<int>& proxies = model_.proxy_markers[static_cast<std::size_t>(s)];
    const Eigen::Vector3d origin = current_.world[static_cast<std::size_t>(s)].translation_m();
    points_a_.clear();
    points_b_.clear();
    for (int i : own.empty() ? proxies : own) {
      const int o = observed_index_[static_cast<std::size_t>(i)];
      if (o < 0) continue;
      const Observation& obs = observations_[static_cast<std::size_t>(o)];
      const double w = obs.weight;
      points_a_.push_back(
          w * (ModelPosition(current_, model_.markers[static_cast<std::size_t>(i)]) - origin));
      points_b_.push_back(obs.measured_m - origin);
    }
    if (points_a_.empty()) return;
    const Eigen::Quaterniond turn_in_world = FitRotationAboutOrigin();
    // world_from_s' = turn * world_from_s about the origin, so
    // local' rotation = R_world_parent^-1 * turn * R_world_s.
    const int p = model_.parent[static_cast<std::size_t>(s)];
    const Eigen::Quaterniond rotation =
        current_.world[static_cast<std::size_t>(p)].rotation().conjugate() * turn_in_world *
        current_.world[static_cast<std::size_t>(s)].rotation();
    current_.local[static_cast<std::size_t>(s)] =
        RigidTransform(rotation, current_.local[static_cast<std::size_t>(s)].translation_m());
  }

  const Model& model_;
  const SkeletonSolveOptions& options_;
  double smooth_sqrt_;
  double cauchy_scale_sq_m2_;
  Pose current_, trial_, start_, previous_, best_, prior_;
  std::vector<Observation> observations_;
  std::vector<bool> saved_used_;
  std::vector<std::pair<double, int>> outliers_;  // distance, observation
  std::vector<int> observed_index_;
  std::vector<Eigen::Vector3d> points_a_, points_b_;
  std::vector<std::pair<int, Eigen::Matrix3d>> jacobian_blocks_;
  std::vector<Eigen::Matrix3d> world_rotation_;  // of current_, per segment
  Eigen::MatrixXd hessian_, damped_;
  Eigen::VectorXd gradient_, step_;
  Eigen::LLT<Eigen::MatrixXd> llt_;
};

}  // namespace

Status ValidateSkeletonSolveOptions(const SkeletonSolveOptions& options) {
  if (options.max_iterations < 1 || options.max_iterations > 10000) {
    return InvalidArgumentError("SkeletonSolveOptions.max_iterations must be in [1, 10000] (got " +
                                std::to_string(options.max_iterations) + ")");
  }
  if (!(options.outlier_distance_m > 0.0) || !std::isfinite(options.outlier_distance_m)) {
    return InvalidArgumentError("SkeletonSolveOptions.outlier_distance_m must be positive (got " +
                                std::to_string(options.outlier_distance_m) + ")");
  }
  if (!(options.min_marker_fraction > 0.0 && options.min_marker_fraction <= 1.0)) {
    return InvalidArgumentError("SkeletonSolveOptions.min_marker_fraction must be in (0, 1] (got " +
                                std::to_string(options.min_marker_fraction) + ")");
  }
  if (!(options.filled_weight >= 0.0 && options.filled_weight <= 1.0)) {
    return InvalidArgumentError("SkeletonSolveOptions.filled_weight must be in [0, 1] (got " +
                                std::to_string(options.filled_weight) + ")");
  }
  if (!(options.smoothness_m_per_rad >= 0.0) || !std::isfinite(options.smoothness_m_per_rad)) {
    return InvalidArgumentError("SkeletonSolveOptions.smoothness_m_per_rad must be >= 0 (got " +
                                std::to_string(options.smoothness_m_per_rad) + ")");
  }
  if (options.threads < 1 || options.threads > 256) {
    return InvalidArgumentError("SkeletonSolveOptions.threads must be in [1, 256] (got " +
                                std::to_string(options.threads) + ")");
  }
  return Status::Ok();
}

std::string SkeletonSolveSummary::BriefReport() const {
  return fmt::format(
      "skeleton: {} frames, {} solved, {} missing; marker error RMS {:.2f} mm, max {:.2f} mm; "
      "{} marker samples rejected as outliers; {}{}",
      frames, frames_solved, frames_missing, 1e3 * marker_rms_m, 1e3 * marker_max_m,
      markers_rejected, TerminationName(termination),
      frames_not_converged.empty()
          ? std::string()
          : fmt::format(" ({} frames at the iteration limit)", frames_not_converged.size()));
}

Result<Motion> SolveSkeleton(const MarkerSet& set, const MarkerTrajectories& trajectories,
                             const SkeletonSolveOptions& options, SkeletonSolveSummary* summary) {
  MOCAP_RETURN_IF_ERROR(ValidateSkeletonSolveOptions(options));
  MOCAP_RETURN_IF_ERROR(ValidateTrajectories(trajectories));
  if (trajectories.up_axis != set.up_axis) {
    return InvalidArgumentError(
        "marker trajectories are " + std::string(AxisName(trajectories.up_axis)) +
        " up but marker set '" + set.name + "' is " + std::string(AxisName(set.up_axis)) +
        " up; the skeleton would be solved in a world frame it was not built for");
  }
  MOCAP_ASSIGN_OR_RETURN(const Model model, BuildModel(set, trajectories, options));

  Motion motion(set.skeleton, trajectories.num_frames, trajectories.frame_rate_hz);
  motion.set_up_axis(set.up_axis);

  const int frames = trajectories.num_frames;
  const int chunks = std::max(1, std::min(options.threads, frames));
  std::vector<ChunkStats> stats(static_cast<std::size_t>(chunks));
  const auto run_chunk = [&](int chunk) {
    const int begin = static_cast<int>(static_cast<std::int64_t>(frames) * chunk / chunks);
    const int end = static_cast<int>(static_cast<std::int64_t>(frames) * (chunk + 1) / chunks);
    FrameSolver solver(model, options);
    solver.Solve(trajectories, begin, end, motion, stats[static_cast<std::size_t>(chunk)]);
  };
  if (chunks == 1) {
    run_chunk(0);
  } else {
    // Chunks write disjoint frames of `motion`.
    std::vector<std::thread> workers;
    workers.reserve(static_cast<std::size_t>(chunks));
    for (int c = 0; c < chunks; ++c) workers.emplace_back(run_chunk, c);
    for (std::thread& worker : workers) worker.join();
  }

  if (summary != nullptr) {
    *summary = SkeletonSolveSummary{};
    summary->frames = frames;
    double sum_sq = 0.0;
    std::int64_t samples = 0;
    for (const ChunkStats& s : stats) {
      summary->frames_solved += s.frames_solved;
      summary->frames_missing += s.frames_missing;
      summary->marker_max_m = std::max(summary->marker_max_m, s.max_m);
      summary->markers_rejected += s.rejected;
      summary->frames_not_converged.insert(summary->frames_not_converged.end(),
                                           s.not_converged.begin(), s.not_converged.end());
      sum_sq += s.sum_sq_m2;
      samples += s.samples;
    }
    summary->marker_rms_m = samples > 0 ? std::sqrt(sum_sq / static_cast<double>(samples)) : 0.0;
    summary->termination = summary->frames_not_converged.empty() ? Termination::kConverged
                                                                 : Termination::kIterationLimit;
  }
  return motion;
}

namespace {

// Truth frame for each solved frame, -1 outside the truth.
std::vector<int> TruthFrameOfSolvedFrame(const Motion& solved, double solved_first_time_s,
                                         const Motion& truth, double truth_first_time_s) {
  std::vector<int> truth_frame(static_cast<std::size_t>(solved.num_frames()), -1);
  for (int f = 0; f < solved.num_frames(); ++f) {
    const double t = solved_first_time_s + f / solved.frame_rate_hz();
    const double g = std::round((t - truth_first_time_s) * truth.frame_rate_hz());
    if (g >= 0.0 && g < truth.num_frames())
      truth_frame[static_cast<std::size_t>(f)] = static_cast<int>(g);
  }
  return truth_frame;
}

// One segment's angle error over the frames both motions have, with its
// sum of squared angles (rad^2); nullopt when neither motion moves it (the
// comparison then says nothing about the solve). Marks the frames compared.
std::optional<JointAngleError> CompareSegment(const Motion& solved, SegmentIndex s,
                                              const Motion& truth, SegmentIndex t,
                                              const std::vector<int>& truth_frame,
                                              double* sum_sq_rad2,
                                              std::vector<char>* frame_compared) {
  const Segment& segment = solved.skeleton().segment(s);
  const Eigen::Quaterniond solved_base = segment.parent_from_segment_base.rotation();
  const Eigen::Quaterniond truth_base =
      truth.skeleton().segment(t).parent_from_segment_base.rotation();
  const auto compared = [&](int f) {
    const int g = truth_frame[static_cast<std::size_t>(f)];
    return g >= 0 && solved.present(FrameIndex(f), s) && truth.present(FrameIndex(g), t);
  };
  JointAngleError error;
  error.segment = segment.name;
  double sum_sq = 0.0;
  bool moves = false;
  for (int f = 0; f < solved.num_frames(); ++f) {
    if (!compared(f)) continue;
    const int g = truth_frame[static_cast<std::size_t>(f)];
    const Eigen::Quaterniond& a = solved.parent_from_segment(FrameIndex(f), s).rotation();
    const Eigen::Quaterniond& b = truth.parent_from_segment(FrameIndex(g), t).rotation();
    if (a.angularDistance(solved_base) > kStillRad || b.angularDistance(truth_base) > kStillRad) {
      moves = true;
    }
    const double angle = b.angularDistance(a);
    sum_sq += angle * angle;
    error.max_deg = std::max(error.max_deg, RadToDeg(angle));
    ++error.frames;
  }
  if (!moves || error.frames == 0) return std::nullopt;
  error.rms_deg = RadToDeg(std::sqrt(sum_sq / error.frames));
  *sum_sq_rad2 = sum_sq;
  for (int f = 0; f < solved.num_frames(); ++f) {
    if (compared(f)) (*frame_compared)[static_cast<std::size_t>(f)] = 1;
  }
  return error;
}

}  // namespace

Result<std::vector<JointAngleError>> CompareJointAngles(const Motion& solved,
                                                        double solved_first_time_s,
                                                        const Motion& truth,
                                                        double truth_first_time_s) {
  if (!(solved.frame_rate_hz() > 0.0) || !(truth.frame_rate_hz() > 0.0)) {
    return InvalidArgumentError("joint angle comparison: both motions need a positive frame rate");
  }
  if (!std::isfinite(solved_first_time_s) || !std::isfinite(truth_first_time_s)) {
    return InvalidArgumentError("joint angle comparison: first frame times must be finite");
  }
  const std::vector<int> truth_frame =
      TruthFrameOfSolvedFrame(solved, solved_first_time_s, truth, truth_first_time_s);
  std::vector<JointAngleError> errors;
  double pooled_sum_sq = 0.0;
  std::int64_t pooled_samples = 0;
  double pooled_max = 0.0;
  std::vector<char> frame_compared(static_cast<std::size_t>(solved.num_frames()), 0);
  bool any_matched = false;
  for (int s = 0; s < solved.num_segments(); ++s) {
    const Segment& segment = solved.skeleton().segment(SegmentIndex(s));
    if (segment.end_site) continue;
    const std::optional<SegmentIndex> t = truth.skeleton().Find(segment.name);
    if (!t || truth.skeleton().segment(*t).end_site) continue;
    any_matched = true;
    double sum_sq = 0.0;
    std::optional<JointAngleError> error =
        CompareSegment(solved, SegmentIndex(s), truth, *t, truth_frame, &sum_sq, &frame_compared);
    if (!error) continue;
    pooled_sum_sq += sum_sq;
    pooled_samples += error->frames;
    pooled_max = std::max(pooled_max, error->max_deg);
    errors.push_back(std::move(*error));
  }
  if (!any_matched) {
    return NotFoundError(
        "joint angle comparison: no segment of the solved motion is named in the truth");
  }
  if (pooled_samples == 0) {
    return InvalidArgumentError(
        "joint angle comparison: no frame of the solved motion overlaps the truth in time with a "
        "moving segment present in both");
  }
  JointAngleError all;
  all.segment = "all";
  all.frames = static_cast<int>(std::count(frame_compared.begin(), frame_compared.end(), 1));
  all.rms_deg = RadToDeg(std::sqrt(pooled_sum_sq / static_cast<double>(pooled_samples)));
  all.max_deg = pooled_max;
  errors.push_back(std::move(all));
  return errors;
}

}  // namespace mocap::reconstruct
