#include "mocap/reconstruct/triangulation.h"

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "mocap/reconstruct/internal/correspondence_scratch.h"

namespace mocap::reconstruct {
namespace {

constexpr double kPi = 3.14159265358979323846;
// Gauss-Newton stops once a step moves the point less than this, metres
// (from the linear point the first step lands within ~1e-9 m of the
// optimum at mocap scales, so this usually ends after two steps).
constexpr double kConvergedStepM = 1e-7;
// Rays whose closest approach lies nearer a camera than this do not start a
// candidate: a marker cannot touch the lens, and the crossing of two rays
// just outside one camera is always a chance one.
constexpr double kMinDepthM = 0.05;
// A candidate's ray is an outlier beyond this many times the frame's median
// pixel residual, and never below kMinOutlierPx: true rays' residuals are
// Rayleigh-like, and 4 medians is about 4.7 sigma (odds ~1e-5); the floor
// keeps noiseless data from calling rounding an outlier.
constexpr double kOutlierFactor = 4.0;
constexpr double kMinOutlierPx = 0.2;
// A candidate reprojecting worse (RMS) than this many times the frame's
// median ray error is implausible for a marker: true candidates' RMS is
// ~1.2 medians, beyond 2 for one in a few hundred; ordering them later
// costs them nothing unless a better one wants their rays.
constexpr double kPlausibleFactor = 2.0;
// Most Gauss-Newton steps a caller can ask for; more is a mistake.
constexpr int kMaxRefineIterations = 100;

// One ray being triangulated: the observation and where the point is seen
// from, i.e. the point moved by the velocity times the ray's time offset.
struct WorkRay {
  const RayObservation* observation = nullptr;
  int index = 0;  // into the caller's ray list
  Eigen::Vector3d shift_m = Eigen::Vector3d::Zero();
};

// Least-squares point nearest the (shifted) rays. False for (nearly)
// parallel rays: the normal matrix is then singular.
bool LinearPoint(const WorkRay* rays, int count, Eigen::Vector3d& point_m) {
  Eigen::Matrix3d a = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  for (int i = 0; i < count; ++i) {
    const Eigen::Vector3d& d = rays[i].observation->ray.direction;
    // The ray moved back by the shift passes through the point at the
    // frame set's instant.
    const Eigen::Vector3d origin = rays[i].observation->ray.origin_m - rays[i].shift_m;
    const Eigen::Matrix3d p = Eigen::Matrix3d::Identity() - d * d.transpose();
    a += p;
    b += p * origin;
  }
  // Two unit rays at angle t give det = 2 sin^2 t; this refuses rays within
  // about 0.001 degrees of parallel, where the depth is meaningless.
  const double det = a.determinant();
  if (!(det > 1e-12 * count * count * count)) return false;
  point_m = a.inverse() * b;
  return point_m.allFinite();
}

// Gauss-Newton on the pixel reprojection error: the maximum-likelihood point
// under isotropic pixel noise. Each pass projects every ray once; a pass
// after the last step only measures. Sets `pixel2` to the sum of squared
// pixel errors at the point (when the last step was below kConvergedStepM,
// at the point before it: the same to far below a micrometre). Returns the
// position in `rays` of a ray whose camera cannot image the point (behind
// it), or -1.
int RefinePoint(const RigRays& rig, const WorkRay* rays, int count, int iterations,
                Eigen::Vector3d& point_m, double& pixel2) {
  for (int iteration = 0;; ++iteration) {
    Eigen::Matrix3d h = Eigen::Matrix3d::Zero();
    Eigen::Vector3d g = Eigen::Vector3d::Zero();
    pixel2 = 0.0;
    for (int i = 0; i < count; ++i) {
      const RayObservation& obs = *rays[i].observation;
      const RigRays::CameraPose& pose = rig.pose(obs.camera);
      const Eigen::Vector3d point_in_cam =
          pose.cam_from_world_rotation * (point_m + rays[i].shift_m) +
          pose.cam_from_world_translation_m;
      Eigen::Matrix<double, 2, 3> d_pixel_d_cam;
      const std::optional<Eigen::Vector2d> pixel =
          rig.rig().cameras[static_cast<std::size_t>(obs.camera)].model.Project(point_in_cam,
                                                                                &d_pixel_d_cam);
      if (!pixel) return i;
      const Eigen::Vector2d r = *pixel - obs.pixel_px;
      pixel2 += r.squaredNorm();
      if (iteration == iterations) continue;
      const Eigen::Matrix<double, 2, 3> j = d_pixel_d_cam * pose.cam_from_world_rotation;
      h.noalias() += j.transpose() * j;
      g.noalias() += j.transpose() * r;
    }
    if (iteration == iterations) return -1;
    const double det = h.determinant();
    // Degenerate (nearly parallel rays): keep the point, measure it.
    if (!(det > 0.0) || !std::isfinite(det)) {
      iterations = iteration + 1;
      continue;
    }
    const Eigen::Vector3d step = -(h.inverse() * g);
    if (!step.allFinite()) {
      iterations = iteration + 1;
      continue;
    }
    point_m += step;
    if (step.squaredNorm() < kConvergedStepM * kConvergedStepM) return -1;
  }
}

double SquaredRayDistance(const WorkRay& ray, const Eigen::Vector3d& point_m) {
  const Eigen::Vector3d& d = ray.observation->ray.direction;
  const Eigen::Vector3d v = point_m + ray.shift_m - ray.observation->ray.origin_m;
  // |v x d|^2 rather than |v|^2 - (v.d)^2: no cancellation metres away.
  return v.cross(d).squaredNorm();
}

// The pair test of correspondence, given d_a.m_b + d_b.m_a (Pluecker
// moments m = o x d): the lines are |that| / |d_a x d_b| apart.
bool PairMeets(const calib::WorldRay& ra, const calib::WorldRay& rb, double numerator,
               double gate_m, double min_sin2) {
  // |d_a x d_b| <= 1: most pairs fail here, before anything else.
  if (!(std::abs(numerator) <= gate_m)) return false;
  const double cosine = ra.direction.dot(rb.direction);
  const double sin2 = 1.0 - cosine * cosine;
  if (sin2 < min_sin2 || !(sin2 > 0.0) || numerator * numerator > gate_m * gate_m * sin2) {
    return false;
  }
  // Closest points o_a + s d_a and o_b + t d_b, in front of both cameras.
  const Eigen::Vector3d w = ra.origin_m - rb.origin_m;
  const double da = ra.direction.dot(w);
  const double db = rb.direction.dot(w);
  const double s = (cosine * db - da) / sin2;
  const double t = (db - cosine * da) / sin2;
  return s > kMinDepthM && t > kMinDepthM;
}

double MinSin2(const TriangulationOptions& options) {
  const double sin_min_angle = std::sin(options.min_ray_angle_deg * kPi / 180.0);
  return sin_min_angle * sin_min_angle;
}

// |reprojection - detection| of one ray at a point; infinite where its
// camera cannot image the point.
double RayPixelError(const RigRays& rig, const RayObservation& obs,
                     const Eigen::Vector3d& point_m) {
  const RigRays::CameraPose& pose = rig.pose(obs.camera);
  const std::optional<Eigen::Vector2d> pixel =
      rig.rig().cameras[static_cast<std::size_t>(obs.camera)].model.Project(
          pose.cam_from_world_rotation * point_m + pose.cam_from_world_translation_m);
  return pixel ? (*pixel - obs.pixel_px).norm() : std::numeric_limits<double>::infinity();
}

// Pixel error of each ray of `point` (in its ray order).
void RayPixelErrors(const RigRays& rig, std::span<const RayObservation> rays,
                    const TriangulatedPoint& point, std::vector<double>& errors_px) {
  errors_px.clear();
  for (int i = 0; i < point.ray_count; ++i) {
    errors_px.push_back(
        RayPixelError(rig, rays[static_cast<std::size_t>(point.rays[static_cast<std::size_t>(i)])],
                      point.position_in_world_m));
  }
}

// Squared angle between a ray and the direction from its origin to a point
// (as pixel distances compare within one camera); infinite behind it.
double RayAngle2(const RayObservation& ray, const Eigen::Vector3d& point_m) {
  const Eigen::Vector3d v = point_m - ray.ray.origin_m;
  const double along = v.dot(ray.ray.direction);
  if (!(along > 0.0)) return std::numeric_limits<double>::infinity();
  return v.cross(ray.ray.direction).squaredNorm() / (along * along);
}

// Candidate order, as a heap's "less" on indices into `candidates`:
// candidates that reproject within what the frame's noise allows first,
// then more rays, then lower residual. A crossing of rays of several
// markers (the performer's left and right markers, seen from cameras placed
// symmetrically, meet within a millimetre or two more often than chance)
// reprojects worse than a true marker; taken after the plausible
// candidates, it finds its rays gone. A composite candidate, every ray of
// which some other candidate also has, goes after all others, lowest pixel
// residual first: a crossing of k markers each seen by k - 1 other cameras
// (a frame set missing one camera) has more rays than any of them.
struct CandidateOrder {
  const std::vector<TriangulatedPoint>* candidates = nullptr;
  const std::vector<std::uint8_t>* composite = nullptr;
  double plausible_rms_px = std::numeric_limits<double>::infinity();
  bool operator()(std::int32_t ia, std::int32_t ib) const {
    const TriangulatedPoint& a = (*candidates)[static_cast<std::size_t>(ia)];
    const TriangulatedPoint& b = (*candidates)[static_cast<std::size_t>(ib)];
    const bool a_composite = (*composite)[static_cast<std::size_t>(ia)] != 0;
    const bool b_composite = (*composite)[static_cast<std::size_t>(ib)] != 0;
    if (a_composite != b_composite) return a_composite;
    if (a_composite) return a.reprojection_rms_px > b.reprojection_rms_px;
    const bool a_plausible = a.reprojection_rms_px <= plausible_rms_px;
    const bool b_plausible = b.reprojection_rms_px <= plausible_rms_px;
    if (a_plausible != b_plausible) return b_plausible;
    if (a.ray_count != b.ray_count) return a.ray_count < b.ray_count;
    return a.residual_m > b.residual_m;
  }
};

}  // namespace

Result<RigRays> RigRays::Create(const calib::Rig& rig) {
  MOCAP_RETURN_IF_ERROR(calib::ValidateRig(rig));
  if (rig.cameras.empty()) return InvalidArgumentError("rig rays: the rig has no cameras");
  if (rig.cameras.size() > static_cast<std::size_t>(kMaxCameras)) {
    return InvalidArgumentError("rig rays: the rig has " + std::to_string(rig.cameras.size()) +
                                " cameras; reconstruction handles at most " +
                                std::to_string(kMaxCameras));
  }
  RigRays out;
  out.rig_ = rig;
  out.poses_.reserve(rig.cameras.size());
  for (const calib::RigCamera& camera : rig.cameras) {
    CameraPose pose;
    pose.cam_from_world_rotation = camera.cam_from_world.rotation_matrix();
    pose.cam_from_world_translation_m = camera.cam_from_world.translation_m();
    const RigidTransform world_from_cam = camera.cam_from_world.Inverse();
    pose.world_from_cam_rotation = world_from_cam.rotation_matrix();
    pose.centre_in_world_m = world_from_cam.translation_m();
    out.poses_.push_back(pose);
  }
  return out;
}

int RigRays::Cast(const calib::BlobFrame& frame, std::vector<RayObservation>& out) const {
  out.clear();
  int skipped = 0;
  for (const calib::CameraBlobs& view : frame.views) {
    if (view.camera < 0 || view.camera >= num_cameras()) continue;
    const calib::CameraModel& model = rig_.cameras[static_cast<std::size_t>(view.camera)].model;
    const CameraPose& pose = poses_[static_cast<std::size_t>(view.camera)];
    // A non-finite offset would poison every point the ray joins.
    const double time_offset_s = std::isfinite(view.time_offset_s) ? view.time_offset_s : 0.0;
    for (std::size_t b = 0; b < view.blobs_px.size(); ++b) {
      const Eigen::Vector2d& pixel = view.blobs_px[b];
      const std::optional<Eigen::Vector3d> ray_in_cam = model.RayInCam(pixel);
      if (!ray_in_cam) {
        ++skipped;
        continue;
      }
      RayObservation& ray = out.emplace_back();
      ray.camera = view.camera;
      ray.blob = static_cast<int>(b);
      ray.pixel_px = pixel;
      ray.ray.origin_m = pose.centre_in_world_m;
      ray.ray.direction = pose.world_from_cam_rotation * *ray_in_cam;
      ray.time_offset_s = time_offset_s;
    }
  }
  return skipped;
}

Status ValidateTriangulationOptions(const TriangulationOptions& options) {
  if (!std::isfinite(options.ray_gate_m) || !(options.ray_gate_m > 0.0)) {
    return InvalidArgumentError("triangulation options: ray_gate_m must be finite and > 0, got " +
                                std::to_string(options.ray_gate_m));
  }
  if (options.min_rays < 2 || options.min_rays > kMaxCameras) {
    return InvalidArgumentError("triangulation options: min_rays must be in [2, " +
                                std::to_string(kMaxCameras) + "], got " +
                                std::to_string(options.min_rays));
  }
  if (options.refine_iterations < 0 || options.refine_iterations > kMaxRefineIterations) {
    return InvalidArgumentError("triangulation options: refine_iterations must be in [0, " +
                                std::to_string(kMaxRefineIterations) + "], got " +
                                std::to_string(options.refine_iterations));
  }
  if (!(options.min_ray_angle_deg >= 0.0 && options.min_ray_angle_deg < 90.0)) {
    return InvalidArgumentError(
        "triangulation options: min_ray_angle_deg must be in [0, 90), got " +
        std::to_string(options.min_ray_angle_deg));
  }
  return Status::Ok();
}

std::optional<TriangulatedPoint> TriangulateRays(const RigRays& rig,
                                                 std::span<const RayObservation> rays,
                                                 std::span<const int> chosen,
                                                 const TriangulationOptions& options,
                                                 const Eigen::Vector3d* velocity_m_per_s) {
  if (chosen.size() > static_cast<std::size_t>(kMaxCameras)) return std::nullopt;
  const int min_rays = std::max(2, options.min_rays);
  std::array<WorkRay, kMaxCameras> work;
  int count = 0;
  for (const int index : chosen) {
    if (index < 0 || static_cast<std::size_t>(index) >= rays.size()) return std::nullopt;
    const RayObservation& obs = rays[static_cast<std::size_t>(index)];
    if (obs.camera < 0 || obs.camera >= rig.num_cameras()) return std::nullopt;
    WorkRay& w = work[static_cast<std::size_t>(count++)];
    w.observation = &obs;
    w.index = index;
    w.shift_m = velocity_m_per_s != nullptr ? Eigen::Vector3d(*velocity_m_per_s * obs.time_offset_s)
                                            : Eigen::Vector3d::Zero();
    if (!w.shift_m.allFinite()) w.shift_m.setZero();
  }
  const double gate2 = options.ray_gate_m * options.ray_gate_m;
  const auto drop = [&](int position) {
    work[static_cast<std::size_t>(position)] = work[static_cast<std::size_t>(count - 1)];
    --count;
  };

  while (count >= min_rays) {
    Eigen::Vector3d point_m;
    if (!LinearPoint(work.data(), count, point_m)) return std::nullopt;
    double pixel2 = 0.0;
    const int unprojectable =
        RefinePoint(rig, work.data(), count, options.refine_iterations, point_m, pixel2);
    if (unprojectable >= 0) {
      // A camera that cannot image the point cannot have seen it.
      if (count == min_rays) return std::nullopt;
      drop(unprojectable);
      continue;
    }
    int worst = -1;
    double worst2 = 0.0;
    double sum2 = 0.0;
    for (int i = 0; i < count; ++i) {
      const double d2 = SquaredRayDistance(work[static_cast<std::size_t>(i)], point_m);
      sum2 += d2;
      if (d2 > worst2) {
        worst2 = d2;
        worst = i;
      }
    }
    if (worst2 > gate2) {
      if (count == min_rays) return std::nullopt;
      drop(worst);
      continue;
    }
    if (!std::isfinite(pixel2) || !point_m.allFinite()) return std::nullopt;
    TriangulatedPoint out;
    out.position_in_world_m = point_m;
    out.residual_m = std::sqrt(sum2 / count);
    out.reprojection_rms_px = std::sqrt(pixel2 / count);
    out.ray_count = count;
    for (int i = 0; i < count; ++i) {
      const WorkRay& w = work[static_cast<std::size_t>(i)];
      out.rays[static_cast<std::size_t>(i)] = w.index;
      out.camera_mask |= std::uint32_t{1} << static_cast<unsigned>(w.observation->camera);
    }
    // Rays in ascending index order: callers compare and print them.
    std::sort(out.rays.begin(), out.rays.begin() + count);
    return out;
  }
  return std::nullopt;
}

bool RaysMeet(const RayObservation& a, const RayObservation& b,
              const TriangulationOptions& options) {
  if (a.camera == b.camera) return false;
  const double numerator = a.ray.direction.dot(b.ray.origin_m.cross(b.ray.direction)) +
                           b.ray.direction.dot(a.ray.origin_m.cross(a.ray.direction));
  return PairMeets(a.ray, b.ray, numerator, options.ray_gate_m, MinSin2(options));
}

namespace {

// Candidate states in CorrespondenceScratch::candidate_state.
enum CandidateState : std::uint8_t {
  kLive = 0,     // competes for its rays
  kRemnant = 1,  // fell under three rays dropping an outlier: counts as a
                 // user of its rays (for composites), takes none
  kGone = 2,
};

// FindMarkers, stage by stage (see the header and each stage's comment).
class Correspondence {
 public:
  Correspondence(const RigRays& rig, std::span<const RayObservation> rays,
                 std::span<std::uint8_t> used, const TriangulationOptions& options,
                 std::vector<TriangulatedPoint>& out, CorrespondenceScratch& scratch)
      : rig_(rig),
        rays_(rays),
        used_(used),
        options_(options),
        out_(out),
        s_(scratch),
        out_begin_(out.size()),
        num_cameras_(rig.num_cameras()),
        min_rays_(std::max(2, options.min_rays)),
        min_gathered_(std::max(3, options.min_rays)),
        gate2_(options.ray_gate_m * options.ray_gate_m),
        order_{&scratch.candidates, &scratch.composite} {}

  void Run() {
    GroupFreeRays();
    BuildEdges();
    GatherCandidates();
    MeasureNoise();
    DropOutliers();
    MoveClaimedRays();
    MarkComposites();
    TakeBestFirst();
    RescueOrphans();
    if (min_rays_ == 2) TakePairs();
  }

 private:
  const RayObservation& Ray(std::int32_t i) const { return rays_[static_cast<std::size_t>(i)]; }
  bool IsFree(std::int32_t i) const { return used_[static_cast<std::size_t>(i)] == 0; }
  std::optional<TriangulatedPoint> Triangulate(const int* chosen, int count) const {
    return TriangulateRays(rig_, rays_,
                           std::span<const int>(chosen, static_cast<std::size_t>(count)), options_);
  }
  void Accept(const TriangulatedPoint& p) {
    for (int i = 0; i < p.ray_count; ++i)
      used_[static_cast<std::size_t>(p.rays[static_cast<std::size_t>(i)])] = 1;
    out_.push_back(p);
  }

  // Free rays grouped by camera (counting sort), with their Pluecker
  // moments: lines (o1, d1), (o2, d2) are |d1.m2 + d2.m1| / |d1 x d2|
  // apart with m = o x d, two dot products per pair.
  void GroupFreeRays() {
    std::array<std::int32_t, kMaxCameras + 1>& begin = s_.camera_begin;
    begin.fill(0);
    const auto num_rays = static_cast<std::int32_t>(rays_.size());
    for (std::int32_t i = 0; i < num_rays; ++i) {
      const int c = Ray(i).camera;
      if (IsFree(i) && c >= 0 && c < num_cameras_) ++begin[static_cast<std::size_t>(c) + 1];
    }
    for (int c = 0; c < num_cameras_; ++c) {
      begin[static_cast<std::size_t>(c) + 1] += begin[static_cast<std::size_t>(c)];
    }
    s_.by_camera.resize(static_cast<std::size_t>(begin[static_cast<std::size_t>(num_cameras_)]));
    std::array<std::int32_t, kMaxCameras> fill{};
    for (std::int32_t i = 0; i < num_rays; ++i) {
      const int c = Ray(i).camera;
      if (!IsFree(i) || c < 0 || c >= num_cameras_) continue;
      const auto cs = static_cast<std::size_t>(c);
      s_.by_camera[static_cast<std::size_t>(begin[cs] + fill[cs]++)] = i;
    }
    s_.moments.resize(rays_.size());
    for (const std::int32_t i : s_.by_camera) {
      const calib::WorldRay& r = Ray(i).ray;
      s_.moments[static_cast<std::size_t>(i)] = r.origin_m.cross(r.direction);
    }
  }

  // Edges: pairs of free rays of two cameras that pass within the gate, at
  // a useful angle, and meet in front of both cameras; and the neighbour
  // lists (CSR). Edges are made camera pair by camera pair in lexicographic
  // order, so every list comes out sorted by camera.
  void BuildEdges() {
    const std::array<std::int32_t, kMaxCameras + 1>& begin = s_.camera_begin;
    const double min_sin2 = MinSin2(options_);
    s_.edges.clear();
    for (int ca = 0; ca < num_cameras_; ++ca) {
      for (int cb = ca + 1; cb < num_cameras_; ++cb) {
        for (std::int32_t ia = begin[static_cast<std::size_t>(ca)];
             ia < begin[static_cast<std::size_t>(ca) + 1]; ++ia) {
          const std::int32_t a = s_.by_camera[static_cast<std::size_t>(ia)];
          const calib::WorldRay& ra = Ray(a).ray;
          const Eigen::Vector3d& ma = s_.moments[static_cast<std::size_t>(a)];
          for (std::int32_t ib = begin[static_cast<std::size_t>(cb)];
               ib < begin[static_cast<std::size_t>(cb) + 1]; ++ib) {
            const std::int32_t b = s_.by_camera[static_cast<std::size_t>(ib)];
            const calib::WorldRay& rb = Ray(b).ray;
            const double numerator =
                ra.direction.dot(s_.moments[static_cast<std::size_t>(b)]) + rb.direction.dot(ma);
            if (PairMeets(ra, rb, numerator, options_.ray_gate_m, min_sin2)) {
              s_.edges.push_back({a, b});
            }
          }
        }
      }
    }
    s_.neighbour_begin.assign(rays_.size() + 1, 0);
    for (const CorrespondenceScratch::Edge& e : s_.edges) {
      ++s_.neighbour_begin[static_cast<std::size_t>(e.low) + 1];
      ++s_.neighbour_begin[static_cast<std::size_t>(e.high) + 1];
    }
    for (std::size_t i = 0; i < rays_.size(); ++i)
      s_.neighbour_begin[i + 1] += s_.neighbour_begin[i];
    s_.neighbours.resize(2 * s_.edges.size());
    s_.degree.assign(rays_.size(), 0);  // fill counters here
    for (const CorrespondenceScratch::Edge& e : s_.edges) {
      const auto low = static_cast<std::size_t>(e.low);
      const auto high = static_cast<std::size_t>(e.high);
      s_.neighbours[static_cast<std::size_t>(s_.neighbour_begin[low] + s_.degree[low]++)] = e.high;
      s_.neighbours[static_cast<std::size_t>(s_.neighbour_begin[high] + s_.degree[high]++)] = e.low;
    }
  }

  // Candidates of three or more rays: each edge gathers, per other camera,
  // the ray nearest its crossing within the gate. A marker seen by k
  // cameras is reached from all its k(k-1)/2 edges; only the edge of its two
  // lowest cameras builds it, the others stop as soon as they see that.
  void GatherCandidates() {
    s_.gathered.clear();
    for (const CorrespondenceScratch::Edge& e : s_.edges) {
      const RayObservation& oa = Ray(e.low);
      const RayObservation& ob = Ray(e.high);
      // The crossing: midpoint of the closest approach.
      const Eigen::Vector3d w = oa.ray.origin_m - ob.ray.origin_m;
      const double cosine = oa.ray.direction.dot(ob.ray.direction);
      const double sin2 = 1.0 - cosine * cosine;
      const double da = oa.ray.direction.dot(w);
      const double db = ob.ray.direction.dot(w);
      const double sa = (cosine * db - da) / sin2;
      const double sb = (db - cosine * da) / sin2;
      const Eigen::Vector3d crossing =
          0.5 * (oa.ray.origin_m + sa * oa.ray.direction + ob.ray.origin_m + sb * ob.ray.direction);
      std::array<int, kMaxCameras> chosen;
      chosen[0] = e.low;
      chosen[1] = e.high;
      int count = 2;
      // Neighbours come by increasing camera: keep the nearest of each.
      bool canonical = true;
      int current_camera = -1;
      int current_ray = -1;
      double current2 = 0.0;
      for (std::int32_t n = s_.neighbour_begin[static_cast<std::size_t>(e.low)];
           n < s_.neighbour_begin[static_cast<std::size_t>(e.low) + 1]; ++n) {
        const std::int32_t k = s_.neighbours[static_cast<std::size_t>(n)];
        const RayObservation& ok = Ray(k);
        if (ok.camera == ob.camera) continue;
        const Eigen::Vector3d v = crossing - ok.ray.origin_m;
        const double d2 = v.cross(ok.ray.direction).squaredNorm();
        if (d2 > gate2_) continue;
        if (ok.camera < ob.camera) {  // a lower camera sees it: not this edge's candidate
          canonical = false;
          break;
        }
        if (ok.camera != current_camera) {
          if (current_ray >= 0) chosen[static_cast<std::size_t>(count++)] = current_ray;
          current_camera = ok.camera;
          current_ray = k;
          current2 = d2;
        } else if (d2 < current2) {
          current_ray = k;
          current2 = d2;
        }
      }
      if (!canonical) continue;
      if (current_ray >= 0) chosen[static_cast<std::size_t>(count++)] = current_ray;
      if (count < min_gathered_) continue;
      std::optional<TriangulatedPoint> point = Triangulate(chosen.data(), count);
      if (point && point->ray_count >= min_gathered_) s_.gathered.push_back(*point);
    }
    s_.candidates.assign(s_.gathered.begin(), s_.gathered.end());
    s_.candidate_state.assign(s_.candidates.size(), kLive);
  }

  // The frame's noise scale: the median pixel error of all candidate rays
  // (true rays are the large majority), whatever the calibration quality.
  void MeasureNoise() {
    std::vector<double>& errors = s_.pixel_errors;
    errors.clear();
    for (const TriangulatedPoint& g : s_.gathered) {
      RayPixelErrors(rig_, rays_, g, s_.ray_pixel_errors);
      errors.insert(errors.end(), s_.ray_pixel_errors.begin(), s_.ray_pixel_errors.end());
    }
    if (errors.empty()) return;
    const auto middle = errors.begin() + static_cast<std::ptrdiff_t>(errors.size() / 2);
    std::nth_element(errors.begin(), middle, errors.end());
    outlier_px_ = std::max(kMinOutlierPx, kOutlierFactor * *middle);
    order_.plausible_rms_px = kPlausibleFactor * *middle;
  }

  // A marker hidden behind another in one camera has the other's ray
  // through it (within the occluder's radius), and a candidate with that
  // ray has one more than the occluder's: best-first would hand it the ray.
  // While a candidate has a ray beyond the outlier bound, it drops the ray
  // whose removal leaves the lowest pixel RMS (with a contaminated fit the
  // worst ray need not be the foreign one). A candidate that would fall
  // under three rays stays as a remnant of the best two.
  void DropOutliers() {
    for (std::size_t c = 0; c < s_.candidates.size(); ++c) {
      TriangulatedPoint& p = s_.candidates[c];
      while (true) {
        RayPixelErrors(rig_, rays_, p, s_.ray_pixel_errors);
        const auto worst = std::max_element(s_.ray_pixel_errors.begin(), s_.ray_pixel_errors.end());
        if (worst == s_.ray_pixel_errors.end() || !(*worst > outlier_px_)) break;
        std::optional<TriangulatedPoint> best;
        for (int skip = 0; skip < p.ray_count; ++skip) {
          std::array<int, kMaxCameras> left;
          int count = 0;
          for (int i = 0; i < p.ray_count; ++i) {
            if (i != skip)
              left[static_cast<std::size_t>(count++)] = p.rays[static_cast<std::size_t>(i)];
          }
          std::optional<TriangulatedPoint> without = Triangulate(left.data(), count);
          if (without && (!best || without->ray_count > best->ray_count ||
                          (without->ray_count == best->ray_count &&
                           without->reprojection_rms_px < best->reprojection_rms_px))) {
            best = without;
          }
        }
        if (!best) {
          s_.candidate_state[c] = kGone;
          break;
        }
        p = *best;
        if (p.ray_count < min_gathered_) {
          s_.candidate_state[c] = kRemnant;
          break;
        }
      }
    }
  }

  // Whether ray `skip` of `p` is out of line with the others: the point they
  // make without it (all of them kept) fits them within what the noise
  // allows, and reprojects onto that ray beyond the outlier bound. Judged on
  // the fit with the ray, a foreign ray pulls the point its way and spreads
  // its error over the true rays.
  bool OutOfLine(const TriangulatedPoint& p, int skip) const {
    std::array<int, kMaxCameras> others;
    int count = 0;
    for (int i = 0; i < p.ray_count; ++i) {
      if (i == skip) continue;
      others[static_cast<std::size_t>(count++)] = p.rays[static_cast<std::size_t>(i)];
    }
    const std::optional<TriangulatedPoint> without = Triangulate(others.data(), count);
    return without && without->ray_count == count &&
           without->reprojection_rms_px <= order_.plausible_rms_px &&
           RayPixelError(rig_, Ray(p.rays[static_cast<std::size_t>(skip)]),
                         without->position_in_world_m) > outlier_px_;
  }

  // An occluder's ray passing close by the hidden marker may stay under the
  // outlier bound. When another candidate passes nearer that ray, the ray
  // is clearly out of line here (over twice the RMS angle of the other
  // rays, or beyond the outlier bound from the point the others make; see
  // OutOfLine) and this candidate keeps enough rays, the ray moves. A
  // chance crossing passing nearer a true marker's ray does not take it:
  // the ray is in line with its marker's other rays.
  void MoveClaimedRays() {
    const std::size_t n = s_.candidates.size();
    s_.nearest_angle2.assign(rays_.size(), std::numeric_limits<double>::infinity());
    s_.nearest_candidate.assign(rays_.size(), -1);
    for (std::size_t c = 0; c < n; ++c) {
      if (s_.candidate_state[c] != kLive) continue;
      const TriangulatedPoint& p = s_.candidates[c];
      for (int i = 0; i < p.ray_count; ++i) {
        const auto r = static_cast<std::size_t>(p.rays[static_cast<std::size_t>(i)]);
        const double angle2 = RayAngle2(rays_[r], p.position_in_world_m);
        if (angle2 < s_.nearest_angle2[r]) {
          s_.nearest_angle2[r] = angle2;
          s_.nearest_candidate[r] = static_cast<std::int32_t>(c);
        }
      }
    }
    for (std::size_t c = 0; c < n; ++c) {
      TriangulatedPoint& p = s_.candidates[c];
      if (s_.candidate_state[c] != kLive || p.ray_count - 1 < min_gathered_) continue;
      double sum_angle2 = 0.0;
      for (int i = 0; i < p.ray_count; ++i) {
        sum_angle2 += RayAngle2(Ray(p.rays[static_cast<std::size_t>(i)]), p.position_in_world_m);
      }
      std::array<int, kMaxCameras> left;
      int count = 0;
      for (int i = 0; i < p.ray_count; ++i) {
        const int r = p.rays[static_cast<std::size_t>(i)];
        const std::int32_t owner = s_.nearest_candidate[static_cast<std::size_t>(r)];
        const double angle2 = RayAngle2(Ray(r), p.position_in_world_m);
        const double others_ms = (sum_angle2 - angle2) / (p.ray_count - 1);
        const bool moves = owner >= 0 && owner != static_cast<std::int32_t>(c) &&
                           count + (p.ray_count - i - 1) >= min_gathered_ &&
                           (angle2 > 4.0 * others_ms || OutOfLine(p, i));
        if (!moves) left[static_cast<std::size_t>(count++)] = r;
      }
      if (count == p.ray_count) continue;
      std::optional<TriangulatedPoint> again = Triangulate(left.data(), count);
      if (again && again->ray_count >= min_gathered_) p = *again;
    }
  }

  // Composite: a live candidate every ray of which another candidate (live
  // or remnant) also has; see CandidateOrder.
  void MarkComposites() {
    const std::size_t n = s_.candidates.size();
    s_.ray_uses.assign(rays_.size(), 0);
    for (std::size_t c = 0; c < n; ++c) {
      if (s_.candidate_state[c] == kGone) continue;
      const TriangulatedPoint& p = s_.candidates[c];
      for (int i = 0; i < p.ray_count; ++i)
        ++s_.ray_uses[static_cast<std::size_t>(p.rays[static_cast<std::size_t>(i)])];
    }
    s_.composite.assign(n, 0);
    for (std::size_t c = 0; c < n; ++c) {
      if (s_.candidate_state[c] != kLive) continue;
      const TriangulatedPoint& p = s_.candidates[c];
      bool all_shared = true;
      for (int i = 0; i < p.ray_count && all_shared; ++i) {
        all_shared = s_.ray_uses[static_cast<std::size_t>(p.rays[static_cast<std::size_t>(i)])] > 1;
      }
      s_.composite[c] = all_shared ? 1 : 0;
    }
  }

  // Best first; a candidate that lost rays to a better one is triangulated
  // again from what it has left and goes back in its new place. The rays
  // an accepted candidate gathered are claimed (see RescueOrphans).
  void TakeBestFirst() {
    std::vector<std::int32_t>& order = s_.order;
    order.clear();
    for (std::size_t c = 0; c < s_.candidates.size(); ++c) {
      if (s_.candidate_state[c] == kLive) order.push_back(static_cast<std::int32_t>(c));
    }
    std::make_heap(order.begin(), order.end(), order_);
    s_.claimed.assign(rays_.size(), 0);
    while (!order.empty()) {
      std::pop_heap(order.begin(), order.end(), order_);
      const std::int32_t index = order.back();
      order.pop_back();
      const TriangulatedPoint& candidate = s_.candidates[static_cast<std::size_t>(index)];
      std::array<int, kMaxCameras> left;
      int count = 0;
      for (int i = 0; i < candidate.ray_count; ++i) {
        const int r = candidate.rays[static_cast<std::size_t>(i)];
        if (IsFree(r)) left[static_cast<std::size_t>(count++)] = r;
      }
      if (count == candidate.ray_count) {
        const TriangulatedPoint& g = s_.gathered[static_cast<std::size_t>(index)];
        for (int i = 0; i < g.ray_count; ++i)
          s_.claimed[static_cast<std::size_t>(g.rays[static_cast<std::size_t>(i)])] = 1;
        Accept(candidate);
        continue;
      }
      if (count < min_gathered_) continue;
      std::optional<TriangulatedPoint> again = Triangulate(left.data(), count);
      if (!again || again->ray_count < min_gathered_) continue;
      s_.candidates[static_cast<std::size_t>(index)] = *again;
      order.push_back(index);
      std::push_heap(order.begin(), order.end(), order_);
    }
  }

  // A claimed ray left free (it went to a crossing that then lost its other
  // rays, or was dropped on the way) belongs to a marker just found, most
  // likely: it joins the marker it passes nearest when that marker has no
  // ray of its camera yet and the ray stays after refinement.
  void RescueOrphans() {
    const auto num_rays = static_cast<std::int32_t>(rays_.size());
    for (std::int32_t r = 0; r < num_rays; ++r) {
      if (s_.claimed[static_cast<std::size_t>(r)] == 0 || !IsFree(r)) continue;
      const RayObservation& ray = Ray(r);
      const std::uint32_t camera_bit = std::uint32_t{1} << static_cast<unsigned>(ray.camera);
      std::size_t best = out_.size();
      double best_angle2 = std::numeric_limits<double>::infinity();
      for (std::size_t k = out_begin_; k < out_.size(); ++k) {
        if ((out_[k].camera_mask & camera_bit) != 0) continue;
        const Eigen::Vector3d v = out_[k].position_in_world_m - ray.ray.origin_m;
        if (v.cross(ray.ray.direction).squaredNorm() > gate2_) continue;
        const double angle2 = RayAngle2(ray, out_[k].position_in_world_m);
        if (angle2 < best_angle2) {
          best_angle2 = angle2;
          best = k;
        }
      }
      if (best == out_.size()) continue;
      const TriangulatedPoint& p = out_[best];
      std::array<int, kMaxCameras> with;
      std::copy(p.rays.begin(), p.rays.begin() + p.ray_count, with.begin());
      with[static_cast<std::size_t>(p.ray_count)] = r;
      std::optional<TriangulatedPoint> again = Triangulate(with.data(), p.ray_count + 1);
      if (!again || again->ray_count != p.ray_count + 1) continue;
      out_[best] = *again;
      used_[static_cast<std::size_t>(r)] = 1;
    }
  }

  // Two-ray markers among what is left. Two rays of different markers cross
  // within the gate often enough, so (with ghost suppression) an edge is
  // taken only when neither of its rays has another free partner and
  // neither is claimed (a claimed ray belongs to a marker more cameras see,
  // found with its other rays). Without suppression: every edge left,
  // lowest residual first.
  void TakePairs() {
    std::fill(s_.degree.begin(), s_.degree.end(), 0);
    for (const CorrespondenceScratch::Edge& e : s_.edges) {
      if (!IsFree(e.low) || !IsFree(e.high)) continue;
      ++s_.degree[static_cast<std::size_t>(e.low)];
      ++s_.degree[static_cast<std::size_t>(e.high)];
    }
    if (!options_.suppress_ghosts) {
      TakeAllPairs();
      return;
    }
    const auto eligible = [&](std::int32_t r, int degree) {
      return IsFree(r) && s_.degree[static_cast<std::size_t>(r)] == degree &&
             s_.claimed[static_cast<std::size_t>(r)] == 0;
    };
    const auto take_pair = [&](std::int32_t a, std::int32_t b) {
      const std::array<int, 2> pair{a, b};
      std::optional<TriangulatedPoint> point = Triangulate(pair.data(), 2);
      if (point) Accept(*point);
    };
    // The free partner of `r` other than `not_this` (r has two).
    const auto other_partner = [&](std::int32_t r, std::int32_t not_this) {
      for (std::int32_t n = s_.neighbour_begin[static_cast<std::size_t>(r)];
           n < s_.neighbour_begin[static_cast<std::size_t>(r) + 1]; ++n) {
        const std::int32_t k = s_.neighbours[static_cast<std::size_t>(n)];
        if (k != not_this && IsFree(k)) return k;
      }
      return std::int32_t{-1};
    };
    for (const CorrespondenceScratch::Edge& e : s_.edges) {
      if (eligible(e.low, 1) && eligible(e.high, 1)) {
        take_pair(e.low, e.high);
        continue;
      }
      // A chain a - b - c - d of free pairs, a and d with no other partner:
      // two markers (a, b) and (c, d) explain all four rays, the crossing
      // (b, c) only two, and takes a chance crossing where the other takes
      // two (the chain appears where a camera that saw both markers is
      // missing from the set, say).
      if (!eligible(e.low, 2) || !eligible(e.high, 2)) continue;
      const std::int32_t a = other_partner(e.low, e.high);
      const std::int32_t d = other_partner(e.high, e.low);
      if (a < 0 || d < 0 || a == d || !eligible(a, 1) || !eligible(d, 1)) continue;
      take_pair(a, e.low);
      take_pair(e.high, d);
    }
  }

  void TakeAllPairs() {
    std::vector<TriangulatedPoint>& pairs = s_.candidates;
    pairs.clear();
    for (const CorrespondenceScratch::Edge& e : s_.edges) {
      if (!IsFree(e.low) || !IsFree(e.high)) continue;
      const std::array<int, 2> pair{e.low, e.high};
      std::optional<TriangulatedPoint> point = Triangulate(pair.data(), 2);
      if (point) pairs.push_back(*point);
    }
    s_.composite.assign(pairs.size(), 0);
    s_.order.clear();
    for (std::size_t c = 0; c < pairs.size(); ++c) s_.order.push_back(static_cast<std::int32_t>(c));
    std::sort(s_.order.begin(), s_.order.end(),
              [&](std::int32_t a, std::int32_t b) { return order_(b, a); });
    for (const std::int32_t index : s_.order) {
      const TriangulatedPoint& p = pairs[static_cast<std::size_t>(index)];
      if (IsFree(p.rays[0]) && IsFree(p.rays[1])) Accept(p);
    }
  }

  const RigRays& rig_;
  std::span<const RayObservation> rays_;
  std::span<std::uint8_t> used_;
  const TriangulationOptions& options_;
  std::vector<TriangulatedPoint>& out_;
  CorrespondenceScratch& s_;
  const std::size_t out_begin_;
  const int num_cameras_;
  const int min_rays_;
  const int min_gathered_;
  const double gate2_;
  double outlier_px_ = kMinOutlierPx;
  CandidateOrder order_;
};

}  // namespace

void FindMarkers(const RigRays& rig, std::span<const RayObservation> rays,
                 std::span<std::uint8_t> used, const TriangulationOptions& options,
                 std::vector<TriangulatedPoint>& out, CorrespondenceScratch& scratch) {
  if (used.size() != rays.size()) return;
  Correspondence(rig, rays, used, options, out, scratch).Run();
}

}  // namespace mocap::reconstruct
