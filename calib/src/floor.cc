#include "mocap/calib/floor.h"

#include <fmt/printf.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <optional>
#include <set>
#include <utility>

#include "mocap/calib/geometry.h"
#include "mocap/calib/rig_calibration.h"

namespace mocap::calib {
namespace {

// A marker cluster (one marker seen over the static take) must appear in at
// least this share of the frames that triangulated anything; rarer clusters
// are ghosts (chance near-intersections of rays of different markers) or
// something that moved through the volume.
constexpr double kMinFrameShare = 0.5;
// Per-frame points of one marker are pooled when closer than this many ray
// tolerances.
constexpr double kClusterRadiusTolerances = 2.0;
// The metric tolerance is meant for a rig of about this size (mean distance
// of the cameras from their centroid); a rig without metric scale gets the
// tolerance scaled by its own size over this one.
constexpr double kReferenceRigSize_m = 4.0;
// The marker identification considers this many candidate points beyond the
// L-frame's marker count (best supported first).
constexpr std::size_t kExtraCandidates = 4;
// Pairwise distances of an assignment must match the model's within this
// fraction (plus two ray tolerances) to be fitted at all: loose enough that a
// somewhat wrong L-frame file is still fitted and reported by its fit RMS.
constexpr double kAssignmentRelativeTolerance = 0.2;

struct FrameRay {
  WorldRay ray;
  int camera = 0;
};

// A marker triangulated in one frame: the point and the rays (indices into
// the frame's ray list, one per camera) it was triangulated from.
struct FramePoint {
  Eigen::Vector3d point = Eigen::Vector3d::Zero();
  std::vector<int> rays;  // sorted
  double rms = 0.0;       // RMS distance of its rays from the point, rig units
};

// Closest approach of two rays: the distance of the lines and the midpoint
// of the shortest segment; nullopt for (nearly) parallel rays or a closest
// point behind either camera.
std::optional<std::pair<double, Eigen::Vector3d>> ClosestApproach(const WorldRay& a,
                                                                  const WorldRay& b) {
  const Eigen::Vector3d da = a.direction.normalized();
  const Eigen::Vector3d db = b.direction.normalized();
  const Eigen::Vector3d w0 = a.origin_m - b.origin_m;
  const double cos_ab = da.dot(db);
  const double denom = 1.0 - cos_ab * cos_ab;
  if (!(denom > 1e-12)) return std::nullopt;
  const double d = da.dot(w0);
  const double e = db.dot(w0);
  const double ta = (cos_ab * e - d) / denom;
  const double tb = (e - cos_ab * d) / denom;
  if (!(ta > 0.0 && tb > 0.0)) return std::nullopt;
  const Eigen::Vector3d pa = a.origin_m + ta * da;
  const Eigen::Vector3d pb = b.origin_m + tb * db;
  return std::make_pair((pa - pb).norm(), Eigen::Vector3d(0.5 * (pa + pb)));
}

bool InFront(const WorldRay& ray, const Eigen::Vector3d& point) {
  return ray.direction.dot(point - ray.origin_m) > 0.0;
}

std::optional<Eigen::Vector3d> Triangulate(const std::vector<FrameRay>& rays,
                                           const std::vector<int>& members) {
  std::vector<WorldRay> world;
  world.reserve(members.size());
  for (int m : members) world.push_back(rays[static_cast<std::size_t>(m)].ray);
  return IntersectRays(world);
}

double RmsDistance(const std::vector<FrameRay>& rays, const std::vector<int>& members,
                   const Eigen::Vector3d& p) {
  double sum = 0.0;
  for (int m : members) {
    const double d = RayDistance(rays[static_cast<std::size_t>(m)].ray, p);
    sum += d * d;
  }
  return std::sqrt(sum / static_cast<double>(members.size()));
}

// The markers of one frame: every pair of rays from different cameras that
// passes within `tolerance` seeds a point, which then takes, one camera at a
// time, the nearest ray of a further camera passing within `tolerance` of it.
// Candidates with more rays (then lower residual) win; a ray belongs to one
// point at most, which suppresses duplicates and most ghosts.
// Grows a seed point: one camera at a time, the nearest ray of a further
// camera passing within `tolerance` joins and the point is re-triangulated.
void GrowCandidate(const std::vector<FrameRay>& rays,
                   const std::map<int, std::vector<int>>& rays_of_camera, double tolerance,
                   std::vector<int>& members, Eigen::Vector3d& point) {
  std::set<int> cameras;
  for (int m : members) cameras.insert(rays[static_cast<std::size_t>(m)].camera);
  while (true) {
    int best = -1;
    double best_distance = tolerance;
    for (const auto& [camera, list] : rays_of_camera) {
      if (cameras.count(camera)) continue;
      for (int r : list) {
        const WorldRay& ray = rays[static_cast<std::size_t>(r)].ray;
        const double d = RayDistance(ray, point);
        if (d <= best_distance && InFront(ray, point)) {
          best = r;
          best_distance = d;
        }
      }
    }
    if (best < 0) break;
    members.push_back(best);
    cameras.insert(rays[static_cast<std::size_t>(best)].camera);
    const auto p = Triangulate(rays, members);
    if (!p) {
      members.pop_back();
      break;
    }
    point = *p;
  }
}

// Whether every member ray still passes within `tolerance` of the point.
bool AllRaysNear(const std::vector<FrameRay>& rays, const std::vector<int>& members,
                 const Eigen::Vector3d& point, double tolerance) {
  bool consistent = true;
  for (int m : members) {
    if (RayDistance(rays[static_cast<std::size_t>(m)].ray, point) > tolerance) consistent = false;
  }
  return consistent;
}

// Best candidates first (more rays, then lower residual); a ray goes to one
// point at most.
std::vector<FramePoint> SelectDisjoint(std::vector<FramePoint> candidates, std::size_t ray_count) {
  std::sort(candidates.begin(), candidates.end(), [](const FramePoint& a, const FramePoint& b) {
    if (a.rays.size() != b.rays.size()) return a.rays.size() > b.rays.size();
    return a.rms < b.rms;
  });
  std::vector<bool> used(ray_count, false);
  std::vector<FramePoint> points;
  for (FramePoint& c : candidates) {
    bool free = true;
    for (int r : c.rays) free = free && !used[static_cast<std::size_t>(r)];
    if (!free) continue;
    for (int r : c.rays) used[static_cast<std::size_t>(r)] = true;
    points.push_back(std::move(c));
  }
  return points;
}

std::vector<FramePoint> TriangulateFrame(const std::vector<FrameRay>& rays, double tolerance,
                                         int min_cameras) {
  std::map<int, std::vector<int>> rays_of_camera;
  for (std::size_t i = 0; i < rays.size(); ++i) {
    rays_of_camera[rays[i].camera].push_back(static_cast<int>(i));
  }

  std::set<std::vector<int>> seen;
  std::vector<FramePoint> candidates;
  // Pairs already inside a grown candidate would mostly grow into it again:
  // skipping them keeps a marker seen by n cameras at one growth, not n^2/2.
  const std::size_t n = rays.size();
  std::vector<bool> covered(n * n, false);
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = i + 1; j < n; ++j) {
      if (rays[i].camera == rays[j].camera || covered[i * n + j]) continue;
      const auto approach = ClosestApproach(rays[i].ray, rays[j].ray);
      if (!approach || approach->first > tolerance) continue;
      std::vector<int> members = {static_cast<int>(i), static_cast<int>(j)};
      Eigen::Vector3d point = approach->second;
      GrowCandidate(rays, rays_of_camera, tolerance, members, point);
      if (static_cast<int>(members.size()) < min_cameras) continue;
      if (!AllRaysNear(rays, members, point, tolerance)) continue;
      std::sort(members.begin(), members.end());
      for (std::size_t a = 0; a < members.size(); ++a) {
        for (std::size_t b = a + 1; b < members.size(); ++b) {
          covered[static_cast<std::size_t>(members[a]) * n + static_cast<std::size_t>(members[b])] =
              true;
        }
      }
      if (!seen.insert(members).second) continue;
      FramePoint fp;
      fp.point = point;
      fp.rms = RmsDistance(rays, members, point);
      fp.rays = std::move(members);
      candidates.push_back(std::move(fp));
    }
  }
  return SelectDisjoint(std::move(candidates), rays.size());
}

// One marker over the take: its per-frame points and their rays.
struct Cluster {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  std::vector<std::int64_t> frames;
  std::vector<Eigen::Vector3d> points;
  std::vector<std::vector<WorldRay>> rays;  // per member
  std::size_t ray_count = 0;
  Eigen::Vector3d mean() const { return sum / static_cast<double>(points.size()); }
};

// The pooled position of a cluster: members far from the per-coordinate
// median dropped, then all remaining members' rays intersected at once.
Eigen::Vector3d PooledPoint(const Cluster& cluster, double tolerance) {
  Eigen::Vector3d median;
  for (int k = 0; k < 3; ++k) {
    std::vector<double> v;
    v.reserve(cluster.points.size());
    for (const Eigen::Vector3d& p : cluster.points) v.push_back(p[k]);
    std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
    median[k] = v[v.size() / 2];
  }
  std::vector<WorldRay> rays;
  for (std::size_t i = 0; i < cluster.points.size(); ++i) {
    if ((cluster.points[i] - median).norm() > tolerance) continue;
    rays.insert(rays.end(), cluster.rays[i].begin(), cluster.rays[i].end());
  }
  if (const auto p = IntersectRays(rays)) return *p;
  return median;
}

struct Assignment {
  std::vector<int> candidate_of_marker;
  Similarity lframe_from_old;
  double rms_m = std::numeric_limits<double>::infinity();
  bool search_exhausted = false;  // the best of the assignments visited within the bound
};

// Finds which candidate point is which L-frame marker: depth-first over
// injective assignments, pruned by pairwise distances, each complete one
// fitted by AlignPoints (model = L-frame frame); the lowest fit RMS wins.
class AssignmentSearch {
 public:
  AssignmentSearch(const std::vector<Eigen::Vector3d>& model,
                   const std::vector<Eigen::Vector3d>& points, bool with_scale,
                   double absolute_tolerance_m, long max_nodes)
      : model_(model),
        points_(points),
        with_scale_(with_scale),
        absolute_tolerance_m_(absolute_tolerance_m),
        max_nodes_(max_nodes),
        assign_(model.size(), -1),
        used_(points.size(), false) {}

  // nullopt when no assignment passes the distance pruning.
  std::optional<Assignment> Run() {
    Recurse(0, 1.0);
    if (best_.candidate_of_marker.empty()) return std::nullopt;
    best_.search_exhausted = exhausted();
    return best_;
  }
  bool exhausted() const { return nodes_ > max_nodes_; }

 private:
  void Recurse(std::size_t k, double scale) {
    if (++nodes_ > max_nodes_) return;
    if (k == model_.size()) {
      Evaluate();
      return;
    }
    for (std::size_t c = 0; c < points_.size(); ++c) {
      if (used_[c]) continue;
      double s = scale;
      if (with_scale_ && k == 1) {
        const double d = (points_[c] - points_[static_cast<std::size_t>(assign_[0])]).norm();
        if (!(d > 0.0)) continue;
        s = (model_[1] - model_[0]).norm() / d;
      }
      bool ok = true;
      for (std::size_t j = 0; j < k && ok; ++j) {
        const double model_d = (model_[k] - model_[j]).norm();
        const double point_d =
            s * (points_[c] - points_[static_cast<std::size_t>(assign_[j])]).norm();
        ok = std::abs(point_d - model_d) <=
             kAssignmentRelativeTolerance * model_d + absolute_tolerance_m_;
      }
      if (!ok) continue;
      used_[c] = true;
      assign_[k] = static_cast<int>(c);
      Recurse(k + 1, s);
      used_[c] = false;
      assign_[k] = -1;
    }
  }

  void Evaluate() {
    std::vector<Eigen::Vector3d> a;
    a.reserve(model_.size());
    for (int c : assign_) a.push_back(points_[static_cast<std::size_t>(c)]);
    const auto fit = AlignPoints(a, model_, with_scale_);
    if (!fit) return;
    double sum = 0.0;
    for (std::size_t i = 0; i < a.size(); ++i) sum += (fit->Apply(a[i]) - model_[i]).squaredNorm();
    const double rms = std::sqrt(sum / static_cast<double>(a.size()));
    if (rms < best_.rms_m) {
      best_.candidate_of_marker = assign_;
      best_.lframe_from_old = *fit;
      best_.rms_m = rms;
    }
  }

  const std::vector<Eigen::Vector3d>& model_;
  const std::vector<Eigen::Vector3d>& points_;
  bool with_scale_;
  double absolute_tolerance_m_;
  long max_nodes_;
  std::vector<int> assign_;
  std::vector<bool> used_;
  long nodes_ = 0;
  Assignment best_;
};

// "sim-0 4, sim-1 3, ...": the median number of blobs each camera saw per
// frame, for errors about markers not found.
std::string BlobsPerCamera(const Rig& rig, std::span<const BlobFrame> frames) {
  std::vector<std::vector<std::size_t>> counts(rig.cameras.size());
  for (const BlobFrame& frame : frames) {
    std::vector<std::size_t> in_frame(rig.cameras.size(), 0);
    for (const CameraBlobs& view : frame.views) {
      in_frame[static_cast<std::size_t>(view.camera)] += view.blobs_px.size();
    }
    for (std::size_t c = 0; c < counts.size(); ++c) counts[c].push_back(in_frame[c]);
  }
  std::string text;
  for (std::size_t c = 0; c < counts.size(); ++c) {
    std::vector<std::size_t>& v = counts[c];
    std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
    if (!text.empty()) text += ", ";
    text += rig.cameras[c].id.str() + " " + std::to_string(v[v.size() / 2]);
  }
  return text;
}

bool EndsWith(const std::string& s, std::string_view suffix) {
  return s.size() >= suffix.size() &&
         s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

Status CheckFloorInputs(const Rig& rig, std::span<const BlobFrame> frames,
                        const LFrameGeometry& lframe, const FloorOptions& options) {
  if (!(options.max_ray_distance_m > 0.0) || !std::isfinite(options.max_ray_distance_m)) {
    return InvalidArgumentError(fmt::sprintf("floor: max_ray_distance_m must be positive, got %g",
                                             options.max_ray_distance_m));
  }
  if (options.min_cameras_per_marker < 2) {
    return InvalidArgumentError(
        fmt::sprintf("floor: min_cameras_per_marker must be at least 2, got %d",
                     options.min_cameras_per_marker));
  }
  if (!(options.max_fit_rms_m > 0.0)) {
    return InvalidArgumentError(
        fmt::sprintf("floor: max_fit_rms_m must be positive, got %g", options.max_fit_rms_m));
  }
  if (options.max_search_nodes < 1) {
    return InvalidArgumentError(fmt::sprintf("floor: max_search_nodes must be at least 1, got %ld",
                                             options.max_search_nodes));
  }
  MOCAP_RETURN_IF_ERROR(ValidateLFrameGeometry(lframe));
  MOCAP_RETURN_IF_ERROR(ValidateRig(rig));
  if (rig.cameras.size() < 2) {
    return InvalidArgumentError(fmt::sprintf(
        "floor: the rig has %zu camera(s); the L-frame needs at least 2 to be triangulated",
        rig.cameras.size()));
  }
  if (frames.empty()) return InvalidArgumentError("floor: the L-frame take has no frames");
  const std::size_t camera_count = rig.cameras.size();
  for (const BlobFrame& frame : frames) {
    for (const CameraBlobs& view : frame.views) {
      if (view.camera < 0 || static_cast<std::size_t>(view.camera) >= camera_count) {
        return InvalidArgumentError(
            fmt::sprintf("floor: frame %lld: camera index %d is not one of the rig's %zu cameras",
                         static_cast<long long>(frame.frame), view.camera, camera_count));
      }
    }
  }

  return Status::Ok();
}

// Camera centres and world-from-camera rotations in the old world frame, and
// the ray tolerance in the rig's units.
struct RigRays {
  std::vector<Eigen::Vector3d> centres;
  std::vector<Eigen::Quaterniond> old_from_cam;
  double tolerance = 0.0;
};

Result<RigRays> MakeRigRays(const Rig& rig, const FloorOptions& options) {
  const std::size_t camera_count = rig.cameras.size();
  RigRays out;
  std::vector<Eigen::Vector3d>& centres = out.centres;
  std::vector<Eigen::Quaterniond>& old_from_cam = out.old_from_cam;
  centres.resize(camera_count);
  old_from_cam.resize(camera_count);
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (std::size_t c = 0; c < camera_count; ++c) {
    const RigidTransform old_from_cam_t = rig.cameras[c].cam_from_world.Inverse();
    centres[c] = old_from_cam_t.translation_m();
    old_from_cam[c] = old_from_cam_t.rotation();
    centroid += centres[c];
  }
  centroid /= static_cast<double>(camera_count);
  double rig_size = 0.0;
  for (const Eigen::Vector3d& c : centres) rig_size += (c - centroid).norm();
  rig_size /= static_cast<double>(camera_count);
  if (!(rig_size > 0.0)) {
    return InvalidArgumentError("floor: all cameras of the rig are at one place");
  }
  // Ray tolerance in the rig's units: metric rigs use the option as is; a rig
  // without metric scale gets it relative to its size (max_ray_distance_m for
  // a rig whose cameras are on average kReferenceRigSize_m from their centroid).
  out.tolerance = options.solve_scale ? options.max_ray_distance_m * rig_size / kReferenceRigSize_m
                                      : options.max_ray_distance_m;
  return out;
}

// The frame's blobs as rays in the old world frame.
std::vector<FrameRay> FrameRays(const Rig& rig, const BlobFrame& frame, const RigRays& rig_rays) {
  std::vector<FrameRay> rays;
  for (const CameraBlobs& view : frame.views) {
    const auto c = static_cast<std::size_t>(view.camera);
    for (const Eigen::Vector2d& blob : view.blobs_px) {
      if (!blob.allFinite()) continue;
      const auto ray_in_cam = rig.cameras[c].model.RayInCam(blob);
      if (!ray_in_cam) continue;
      FrameRay r;
      r.camera = view.camera;
      r.ray.origin_m = rig_rays.centres[c];
      r.ray.direction = (rig_rays.old_from_cam[c] * *ray_in_cam).normalized();
      rays.push_back(r);
    }
  }
  return rays;
}

// Adds the frame's points each to the nearest cluster within cluster_radius.
void AddToClusters(const std::vector<FramePoint>& points, const std::vector<FrameRay>& rays,
                   std::int64_t frame, double cluster_radius, std::vector<Cluster>& clusters) {
  for (const FramePoint& p : points) {
    Cluster* nearest = nullptr;
    double nearest_d = cluster_radius;
    for (Cluster& cluster : clusters) {
      const double d = (cluster.mean() - p.point).norm();
      if (d <= nearest_d) {
        nearest = &cluster;
        nearest_d = d;
      }
    }
    // A second point of the same frame near a cluster starts its own.
    if (nearest == nullptr || (!nearest->frames.empty() && nearest->frames.back() == frame)) {
      clusters.emplace_back();
      nearest = &clusters.back();
    }
    nearest->sum += p.point;
    nearest->frames.push_back(frame);
    nearest->points.push_back(p.point);
    std::vector<WorldRay> member_rays;
    for (int r : p.rays) member_rays.push_back(rays[static_cast<std::size_t>(r)].ray);
    nearest->ray_count += p.rays.size();
    nearest->rays.push_back(std::move(member_rays));
  }
}

// The clusters seen in enough frames, best supported first (most frames, then
// most rays), at most marker_count + kExtraCandidates of them.
Result<std::vector<const Cluster*>> KeepClusters(const std::vector<Cluster>& clusters,
                                                 std::int64_t frames_with_points, const Rig& rig,
                                                 std::span<const BlobFrame> frames,
                                                 std::size_t marker_count,
                                                 const FloorOptions& options) {
  std::vector<const Cluster*> kept;
  for (const Cluster& cluster : clusters) {
    if (static_cast<double>(cluster.frames.size()) >=
        kMinFrameShare * static_cast<double>(frames_with_points)) {
      kept.push_back(&cluster);
    }
  }
  if (kept.size() < marker_count) {
    return NotFoundError(fmt::sprintf(
        "floor: found %zu of the L-frame's %zu markers (seen by at least %d cameras in "
        "at least %.0f%% of the %zu frames; median blobs per frame by camera: %s): check "
        "that every marker is visible to %d cameras",
        kept.size(), marker_count, options.min_cameras_per_marker, 100.0 * kMinFrameShare,
        frames.size(), BlobsPerCamera(rig, frames).c_str(), options.min_cameras_per_marker));
  }
  // Best supported first: most frames, then most rays per frame.
  std::stable_sort(kept.begin(), kept.end(), [](const Cluster* a, const Cluster* b) {
    if (a->frames.size() != b->frames.size()) return a->frames.size() > b->frames.size();
    return a->ray_count > b->ray_count;
  });
  if (kept.size() > marker_count + kExtraCandidates) kept.resize(marker_count + kExtraCandidates);
  return kept;
}

// The L-frame's markers matched to candidate points, within options' RMS.
Result<Assignment> FitLFrame(const LFrameGeometry& lframe,
                             const std::vector<Eigen::Vector3d>& candidates,
                             const FloorOptions& options) {
  const std::size_t marker_count = lframe.markers_m.size();
  AssignmentSearch search(lframe.markers_m, candidates, options.solve_scale,
                          2.0 * options.max_ray_distance_m, options.max_search_nodes);
  const std::optional<Assignment> best = search.Run();
  if (!best) {
    if (search.exhausted()) {
      return NotConvergedError(fmt::sprintf(
          "floor: identifying the L-frame's %zu markers among %zu points took too long",
          marker_count, candidates.size()));
    }
    return FailedPreconditionError(fmt::sprintf(
        "floor: L-frame fit RMS above %.1f mm: no %zu of the %zu triangulated points match the "
        "distances of L-frame '%s' within %.0f%%: check the L-frame file (or whether the frame "
        "moved during the take)",
        1000.0 * options.max_fit_rms_m, marker_count, candidates.size(), lframe.name.c_str(),
        100.0 * kAssignmentRelativeTolerance));
  }
  if (!(best->rms_m <= options.max_fit_rms_m)) {
    return FailedPreconditionError(fmt::sprintf(
        "floor: L-frame fit RMS %.1f mm exceeds %.1f mm: check the L-frame file ('%s') "
        "or whether the frame moved during the take",
        1000.0 * best->rms_m, 1000.0 * options.max_fit_rms_m, lframe.name.c_str()));
  }

  return *best;
}

// Moves the rig's cameras into the L-frame's world (metric when scaled);
// fails when most cameras end up below the floor.
Status MoveCamerasToFloor(const Similarity& new_from_old, const LFrameGeometry& lframe, Rig& rig) {
  const std::size_t camera_count = rig.cameras.size();
  const RigidTransform old_from_new = new_from_old.rigid.Inverse();
  // x_new = R (s x_old) + t. A camera's frame takes metric units too:
  // x_cam = s (R_c x_old + t_c) = R_c (s x_old) + s t_c, and s x_old =
  // old_from_new(rigid) * x_new, so cam_from_new = (R_c, s t_c) * old_from_new.
  std::size_t above_floor = 0;
  for (RigCamera& camera : rig.cameras) {
    const RigidTransform cam_from_old_scaled(
        camera.cam_from_world.rotation(),
        new_from_old.scale * camera.cam_from_world.translation_m());
    camera.cam_from_world = cam_from_old_scaled * old_from_new;
    if (camera.cam_from_world.Inverse().translation_m().z() > 0.0) ++above_floor;
  }
  // The L-frame's z = x (long arm) x y (short arm) points up; cameras below
  // the floor mean the file's arms are swapped (its mirror image fits a flat
  // frame equally well).
  if (2 * above_floor <= camera_count) {
    return FailedPreconditionError(fmt::sprintf(
        "floor: %zu of the %zu cameras would be below the floor: the L-frame file ('%s') "
        "is probably mirrored (x must be the long arm, y the short arm, z = x cross y up)",
        camera_count - above_floor, camera_count, lframe.name.c_str()));
  }

  return Status::Ok();
}

// Marks the rig as floored (and scaled), its length figures in metres.
void RecordFloorInRig(const Similarity& new_from_old, const LFrameGeometry& lframe,
                      const FloorOptions& options, FloorResult& result) {
  result.rig.up_axis = Axis::kZ;
  if (options.solve_scale) {
    // Lengths measured in the old arbitrary units become metric.
    for (auto& [name, value] : result.rig.quality) {
      // Per-camera figures are "<figure>.<camera id>": the unit is the
      // figure's, whatever the camera's id ends with.
      const std::string figure = name.substr(0, name.find('.'));
      if (EndsWith(figure, "_mm") || EndsWith(figure, "_m")) value *= new_from_old.scale;
    }
    result.rig.quality["floor_scale"] = new_from_old.scale;
    result.rig.provenance["scale"] = "L-frame " + lframe.name;
    // The ray error is in millimetres now: the rig can be graded.
    const auto ray = result.rig.quality.find("mean_ray_error_mm");
    if (ray != result.rig.quality.end()) {
      result.rig.provenance["grade"] =
          std::string(CalibrationGradeName(GradeCalibration(ray->second, std::nullopt)));
    }
  }
  result.rig.provenance["floor"] =
      "L-frame " + lframe.name + ", " + std::to_string(result.frames_used) + " frames";
  result.rig.quality["floor_fit_rms_mm"] = 1000.0 * result.fit_rms_m;
}

}  // namespace

Result<FloorResult> CalibrateFloor(const Rig& rig, std::span<const BlobFrame> frames,
                                   const LFrameGeometry& lframe, const FloorOptions& options) {
  MOCAP_RETURN_IF_ERROR(CheckFloorInputs(rig, frames, lframe, options));
  MOCAP_ASSIGN_OR_RETURN(const RigRays rig_rays, MakeRigRays(rig, options));
  const double tolerance = rig_rays.tolerance;

  // Triangulate every frame and pool the points into clusters (the L-frame
  // lies still, so each marker is one cluster).
  std::vector<Cluster> clusters;
  std::int64_t frames_with_points = 0;
  const double cluster_radius = kClusterRadiusTolerances * tolerance;
  for (const BlobFrame& frame : frames) {
    const std::vector<FrameRay> rays = FrameRays(rig, frame, rig_rays);
    const std::vector<FramePoint> points =
        TriangulateFrame(rays, tolerance, options.min_cameras_per_marker);
    if (!points.empty()) ++frames_with_points;
    AddToClusters(points, rays, frame.frame, cluster_radius, clusters);
  }

  const std::size_t marker_count = lframe.markers_m.size();
  MOCAP_ASSIGN_OR_RETURN(
      const std::vector<const Cluster*> kept,
      KeepClusters(clusters, frames_with_points, rig, frames, marker_count, options));
  std::vector<Eigen::Vector3d> candidates;
  for (const Cluster* cluster : kept) candidates.push_back(PooledPoint(*cluster, tolerance));
  MOCAP_ASSIGN_OR_RETURN(const Assignment best, FitLFrame(lframe, candidates, options));

  const Similarity& new_from_old = best.lframe_from_old;
  FloorResult result;
  result.rig = rig;
  result.new_world_from_old_world = new_from_old.rigid;
  result.scale = new_from_old.scale;
  result.fit_rms_m = best.rms_m;
  result.termination =
      best.search_exhausted ? Termination::kIterationLimit : Termination::kConverged;
  std::set<std::int64_t> used_frames;
  for (std::size_t m = 0; m < marker_count; ++m) {
    const auto c = static_cast<std::size_t>(best.candidate_of_marker[m]);
    const Eigen::Vector3d p = new_from_old.Apply(candidates[c]);
    result.markers_in_world_m.push_back(p);
    result.marker_error_m.push_back((p - lframe.markers_m[m]).norm());
    used_frames.insert(kept[c]->frames.begin(), kept[c]->frames.end());
  }
  result.frames_used = static_cast<std::int64_t>(used_frames.size());
  MOCAP_RETURN_IF_ERROR(MoveCamerasToFloor(new_from_old, lframe, result.rig));
  RecordFloorInRig(new_from_old, lframe, options, result);
  return result;
}

}  // namespace mocap::calib
