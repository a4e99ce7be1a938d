// The labeller's model of a marker set: distance bounds between its markers
// and joints over a skeleton whose joints rotate but do not stretch.
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <vector>

#include "labelling_internal.h"

namespace mocap::reconstruct::labelling_internal {
namespace {

// ---------------------------------------------------------------------------
// The model: distance bounds between points fixed in segments of a skeleton
// whose joints rotate but do not stretch (the segment translations are the
// base pose's; only roots translate).

struct ChainPoint {
  int segment;
  Eigen::Vector3d offset_m;  // in the segment's frame
};

// Lengths of the links of the chain from `a` to `b` through the joint
// centres between them; nullopt when the two are on different trees.
std::optional<std::vector<double>> ChainLinks(const Skeleton& skeleton, ChainPoint a,
                                              ChainPoint b) {
  const auto depth = [&](int s) {
    int d = 0;
    while (skeleton.segment(SegmentIndex(s)).parent.valid()) {
      s = skeleton.segment(SegmentIndex(s)).parent.value();
      ++d;
    }
    return d;
  };
  std::vector<double> from_a, from_b;
  // Climbing from a segment to its parent: the link runs from the point to
  // the segment's origin (the joint), which sits at the base translation in
  // the parent's frame.
  const auto climb = [&](ChainPoint& p, std::vector<double>& links) {
    const Segment& s = skeleton.segment(SegmentIndex(p.segment));
    links.push_back(p.offset_m.norm());
    p.offset_m = s.parent_from_segment_base.translation_m();
    p.segment = s.parent.value();
  };
  int da = depth(a.segment), db = depth(b.segment);
  for (; da > db; --da) climb(a, from_a);
  for (; db > da; --db) climb(b, from_b);
  while (a.segment != b.segment) {
    if (!skeleton.segment(SegmentIndex(a.segment)).parent.valid()) return std::nullopt;
    climb(a, from_a);
    climb(b, from_b);
  }
  from_a.push_back((a.offset_m - b.offset_m).norm());
  from_a.insert(from_a.end(), from_b.rbegin(), from_b.rend());
  return from_a;
}

struct Bounds {
  double lo = 0.0;
  double hi = std::numeric_limits<double>::infinity();
  bool rigid = false;  // a single link: the two points are fixed in one segment
};

// A chain of fixed links with free joints spans every distance from the
// polygon inequality's minimum to the sum of its links.
Bounds ChainBounds(const Skeleton& skeleton, const ChainPoint& a, const ChainPoint& b) {
  const std::optional<std::vector<double>> links = ChainLinks(skeleton, a, b);
  Bounds bounds;
  if (!links) return bounds;
  double sum = 0.0, longest = 0.0;
  int nonzero = 0;
  for (const double l : *links) {
    sum += l;
    longest = std::max(longest, l);
    nonzero += l > 0.0;
  }
  bounds.hi = sum;
  bounds.lo = std::max(0.0, 2.0 * longest - sum);
  bounds.rigid = nonzero <= 1;
  return bounds;
}

ChainPoint MarkerPoint(const Model& model, int m) {
  return ChainPoint{model.marker_segment[Idx(m)], model.marker_offset_m[Idx(m)]};
}

// Evidence level of a constraint of these bounds (before tolerances).
char EvidenceOf(const Bounds& bounds) {
  return bounds.rigid ? kExact : bounds.hi - bounds.lo < kEvidenceRangeM ? kNarrow : 0;
}

// Marker x marker bounds, tolerances included.
void SetMarkerPairBounds(const Skeleton& skeleton, const LabellingOptions& options, Model& model) {
  const std::size_t nn = Idx(model.n) * Idx(model.n);
  model.lo.assign(nn, 0.0);
  model.hi.assign(nn, std::numeric_limits<double>::infinity());
  model.evidence.assign(nn, 0);
  for (int a = 0; a < model.n; ++a) {
    for (int b = 0; b < model.n; ++b) {
      if (a == b) continue;
      const Bounds bounds = ChainBounds(skeleton, MarkerPoint(model, a), MarkerPoint(model, b));
      const double tol = bounds.rigid ? options.rigid_tolerance_m : options.joint_tolerance_m;
      model.lo[model.Pair(a, b)] = std::max(0.0, bounds.lo - tol);
      model.hi[model.Pair(a, b)] = bounds.hi + tol;
      model.evidence[model.Pair(a, b)] = EvidenceOf(bounds);
    }
  }
}

// One joint per segment with a parent: its origin.
void SetJoints(const Skeleton& skeleton, Model& model) {
  model.segment_joints.resize(Idx(model.num_segments));
  for (int s = 0; s < model.num_segments; ++s) {
    const Segment& segment = skeleton.segment(SegmentIndex(s));
    if (!segment.parent.valid()) continue;
    const int j = model.num_joints++;
    model.joint_child.push_back(s);
    model.joint_parent.push_back(segment.parent.value());
    model.joint_in_parent_m.push_back(segment.parent_from_segment_base.translation_m());
    model.segment_joints[Idx(s)].push_back(j);
    model.segment_joints[Idx(segment.parent.value())].push_back(j);
  }
  for (int s = 0; s < model.num_segments; ++s) {
    model.max_fit_points =
        std::max(model.max_fit_points, static_cast<int>(model.segment_markers[Idx(s)].size() +
                                                        model.segment_joints[Idx(s)].size()));
  }
}

// Joint x marker and joint x joint bounds, tolerances included.
void SetJointBounds(const Skeleton& skeleton, const LabellingOptions& options, Model& model) {
  const std::size_t jm = Idx(model.num_joints) * Idx(model.n);
  model.jm_lo.assign(jm, 0.0);
  model.jm_hi.assign(jm, std::numeric_limits<double>::infinity());
  model.jm_evidence.assign(jm, 0);
  for (int j = 0; j < model.num_joints; ++j) {
    const ChainPoint joint{model.joint_child[Idx(j)], Eigen::Vector3d::Zero()};
    for (int m = 0; m < model.n; ++m) {
      const Bounds bounds = ChainBounds(skeleton, joint, MarkerPoint(model, m));
      // Joint centres are extrapolated from marker clusters: joint tolerance.
      model.jm_lo[model.JointMarker(j, m)] = std::max(0.0, bounds.lo - options.joint_tolerance_m);
      model.jm_hi[model.JointMarker(j, m)] = bounds.hi + options.joint_tolerance_m;
      model.jm_evidence[model.JointMarker(j, m)] = EvidenceOf(bounds);
    }
  }
  const std::size_t jj = Idx(model.num_joints) * Idx(model.num_joints);
  model.jj_lo.assign(jj, 0.0);
  model.jj_hi.assign(jj, std::numeric_limits<double>::infinity());
  for (int j = 0; j < model.num_joints; ++j) {
    for (int k = 0; k < model.num_joints; ++k) {
      if (j == k) continue;
      const Bounds bounds =
          ChainBounds(skeleton, {model.joint_child[Idx(j)], Eigen::Vector3d::Zero()},
                      {model.joint_child[Idx(k)], Eigen::Vector3d::Zero()});
      model.jj_lo[model.JointJoint(j, k)] = std::max(0.0, bounds.lo - model.joint_consistency_m);
      model.jj_hi[model.JointJoint(j, k)] = bounds.hi + model.joint_consistency_m;
    }
  }
}
}  // namespace

Model MakeModel(const MarkerSet& set, const LabellingOptions& options) {
  Model model;
  const Skeleton& skeleton = set.skeleton;
  model.n = set.num_markers();
  model.num_segments = skeleton.size();
  model.rigid_tolerance_m = options.rigid_tolerance_m;
  model.prediction_tolerance_m = 2.0 * options.rigid_tolerance_m;
  model.joint_consistency_m = 2.0 * options.joint_tolerance_m + options.rigid_tolerance_m;
  const double spacing = set.SmallestSpacingM();
  model.duplicate_radius_m = std::isfinite(spacing) ? std::min(0.4 * spacing, 0.010) : 0.010;
  model.segment_markers = set.MarkersBySegment();
  for (const MarkerModel& m : set.markers) {
    model.marker_segment.push_back(m.segment.value());
    model.marker_offset_m.push_back(m.offset_in_segment_m);
  }
  for (int m = 0; m < model.n; ++m) {
    model.group_size.push_back(
        static_cast<int>(model.segment_markers[Idx(model.marker_segment[Idx(m)])].size()));
  }
  SetMarkerPairBounds(skeleton, options, model);
  SetJoints(skeleton, model);
  SetJointBounds(skeleton, options, model);
  return model;
}

// world_from_model by least squares (Kabsch), without allocation. False for
// fewer than three points or (nearly) collinear model points.
bool FitRigid(const Eigen::Vector3d* model, const Eigen::Vector3d* world, int count,
              RigidTransform& world_from_model, double& max_residual_m) {
  if (count < 3) return false;
  Eigen::Vector3d mean_model = Eigen::Vector3d::Zero(), mean_world = Eigen::Vector3d::Zero();
  for (int i = 0; i < count; ++i) {
    mean_model += model[i];
    mean_world += world[i];
  }
  mean_model /= count;
  mean_world /= count;
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero(), cross = Eigen::Matrix3d::Zero();
  for (int i = 0; i < count; ++i) {
    const Eigen::Vector3d dm = model[i] - mean_model;
    scatter += dm * dm.transpose();
    cross += (world[i] - mean_world) * dm.transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(scatter, Eigen::EigenvaluesOnly);
  if (!(eigen.eigenvalues()(1) > kMinSpreadM2)) return false;
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(cross, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0.0) d(2, 2) = -1.0;
  const Eigen::Matrix3d rotation = svd.matrixU() * d * svd.matrixV().transpose();
  world_from_model = RigidTransform(rotation, mean_world - rotation * mean_model);
  max_residual_m = 0.0;
  for (int i = 0; i < count; ++i) {
    max_residual_m = std::max(max_residual_m, (world_from_model * model[i] - world[i]).norm());
  }
  return true;
}

}  // namespace mocap::reconstruct::labelling_internal
