#include "mocap/reconstruct/rigid_body_tracker.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <tuple>

#include "rigid_body_internal.h"

namespace mocap::reconstruct {
namespace {

// Nodes one body's signature search may visit, and all of a frame set's
// searches together: a lost body costs bounded time (rigid_body_benchmark).
constexpr long kSearchNodeBudget = 50000;
constexpr long kFrameSearchNodes = 200000;

// A constant-velocity Kalman filter for three independent axes with the
// same dynamics and noise, so the three share one 2x2 covariance.
struct AxisFilter {
  Eigen::Matrix2d covariance = Eigen::Matrix2d::Identity();

  void Predict(double dt, double noise_density) {
    Eigen::Matrix2d f;
    f << 1.0, dt, 0.0, 1.0;
    Eigen::Matrix2d q;
    q << dt * dt * dt / 3.0, dt * dt / 2.0, dt * dt / 2.0, dt;
    covariance = f * covariance * f.transpose() + noise_density * noise_density * q;
  }
  // The gains for value and rate; the covariance updated.
  Eigen::Vector2d Update(double measurement_variance) {
    const double s = covariance(0, 0) + measurement_variance;
    const Eigen::Vector2d gain = covariance.col(0) / s;
    Eigen::Matrix2d i_kh = Eigen::Matrix2d::Identity();
    i_kh.col(0) -= gain;
    covariance = i_kh * covariance;
    return gain;
  }
};

Eigen::Quaterniond Exp(const Eigen::Vector3d& rotation_vector) {
  const double angle = rotation_vector.norm();
  if (angle < 1e-12) return Eigen::Quaterniond::Identity();
  return Eigen::Quaterniond(Eigen::AngleAxisd(angle, rotation_vector / angle));
}

Eigen::Vector3d Log(const Eigen::Quaterniond& q) {
  Eigen::AngleAxisd aa(q.w() < 0 ? Eigen::Quaterniond(-q.coeffs()) : q);
  return aa.angle() * aa.axis();
}

struct Match {
  int marker = -1;
  int point = -1;
};

}  // namespace

const char* RigidBodyStateName(RigidBodyState state) {
  switch (state) {
    case RigidBodyState::kLost:
      return "lost";
    case RigidBodyState::kTracked:
      return "tracked";
    case RigidBodyState::kTwoMarkers:
      return "two_markers";
    case RigidBodyState::kPredicted:
      return "predicted";
  }
  return "lost";
}

Status ValidateRigidBodyTrackerOptions(const RigidBodyTrackerOptions& o) {
  const auto positive = [](double v) { return std::isfinite(v) && v > 0.0; };
  if (!positive(o.prediction_gate_m) || o.prediction_gate_m > 0.5) {
    return InvalidArgumentError("rigid bodies: prediction_gate_m must be in (0, 0.5] m");
  }
  if (!positive(o.distance_tolerance_m) || o.distance_tolerance_m > 0.1) {
    return InvalidArgumentError("rigid bodies: distance_tolerance_m must be in (0, 0.1] m");
  }
  if (!positive(o.max_residual_m) || o.max_residual_m > 0.1 || !positive(o.max_marker_error_m) ||
      o.max_marker_error_m > 0.1) {
    return InvalidArgumentError(
        "rigid bodies: max_residual_m and max_marker_error_m must be in (0, 0.1] m");
  }
  if (!positive(o.manoeuvre_m) || !positive(o.manoeuvre_rad)) {
    return InvalidArgumentError("rigid bodies: manoeuvre_m and manoeuvre_rad must be positive");
  }
  if (o.min_identify_markers < 3 || o.min_identify_markers > 32) {
    return InvalidArgumentError("rigid bodies: min_identify_markers must be in [3, 32]");
  }
  if (o.max_predicted_frames < 0 || o.max_predicted_frames > 1000) {
    return InvalidArgumentError("rigid bodies: max_predicted_frames must be in [0, 1000]");
  }
  if (!positive(o.acceleration_noise_m_per_s2) ||
      !positive(o.angular_acceleration_noise_rad_per_s2) || !positive(o.position_noise_m) ||
      !positive(o.orientation_noise_rad)) {
    return InvalidArgumentError("rigid bodies: the filter's noise levels must be positive");
  }
  return Status::Ok();
}

struct RigidBodyTracker::Impl {
  struct Body {
    RigidBodyDefinition definition;
    Eigen::MatrixXd distances_m;  // marker to marker
    double radius_m = 0.0;        // the furthest marker from the body's origin
    // Marker triples whose triangle another triple (this body's or
    // another's) also fits: 3 markers of such a triple identify nothing.
    std::vector<std::array<int, 3>> ambiguous_triples;
    // The filter's state.
    RigidBodyState state = RigidBodyState::kLost;
    double time_s = 0.0;
    double dt_s = 0.0;  // from the last frame
    Eigen::Vector3d position_m = Eigen::Vector3d::Zero();
    Eigen::Vector3d velocity_m_per_s = Eigen::Vector3d::Zero();
    Eigen::Quaterniond orientation = Eigen::Quaterniond::Identity();
    Eigen::Vector3d angular_velocity_rad_per_s = Eigen::Vector3d::Zero();
    AxisFilter position_filter, orientation_filter;
    int predicted_frames = 0;
    std::vector<std::int64_t> track_of_marker;
    std::vector<Match> matches;  // this frame's
    bool measured = false;       // this frame's: raw and rms are set
    RigidTransform raw;
    double rms_m = 0.0;
  };

  RigidBodySet set;
  RigidBodyTrackerOptions options;
  RigidBodyStats stats;
  std::vector<Body> bodies;
  // This frame's.
  std::span<const TrackedPoint> points;
  std::vector<bool> claimed;
  std::vector<std::tuple<double, int, int, int>> candidates;  // cost, body, marker, point
  std::vector<Eigen::Vector3d> model_scratch, seen_scratch;
  std::vector<double> weight_scratch;
  long frame_search_nodes = 0;  // this frame set's search budget left

  void FindAmbiguousTriples();
  void Predict(Body& body, double time_s) const;
  void MatchTracked();
  bool FitMatches(Body& body, RigidTransform* fit, double* rms);
  bool TwoMarkerPose(Body& body, RigidTransform* pose) const;
  void Update(Body& body);
  bool Reacquire(Body& body);
  void Identify(double time_s);
  bool SearchBody(int b, std::size_t min_markers, std::vector<Match>* best, double* best_rms);
  void Measure(Body& body, const RigidTransform& fit, double variance_scale);
  void Start(Body& body, const RigidTransform& fit, double time_s);
  void Output(const Body& body, const RigidTransform* raw, double rms, RigidBodyPose& pose) const;
};

namespace {

// Depth-first search of one body's markers among the free points: each
// marker takes a point whose distances to the points already taken match
// the body's, or is missing (at most n - 3 missing).
class SignatureSearch {
 public:
  SignatureSearch(const Eigen::MatrixXd& distances, std::span<const TrackedPoint> points,
                  const std::vector<bool>& claimed, double tolerance, long* frame_nodes_left)
      : distances_(distances),
        points_(points),
        claimed_(claimed),
        tolerance_(tolerance),
        frame_nodes_left_(frame_nodes_left) {
    const int n = static_cast<int>(distances.rows());
    map_.assign(static_cast<std::size_t>(n), -1);
    used_.assign(points.size(), false);
    max_missing_ = n - 3;
  }
  // Calls `found(map)` for each complete assignment.
  template <typename Found>
  void Run(Found&& found) {
    Search(0, 0, found);
  }

 private:
  template <typename Found>
  void Search(int marker, int missing, Found& found) {
    if (++nodes_ > kSearchNodeBudget || --*frame_nodes_left_ < 0) return;
    if (marker == static_cast<int>(map_.size())) {
      found(map_);
      return;
    }
    for (std::size_t p = 0; p < points_.size(); ++p) {
      if (claimed_[p] || used_[p] || !Consistent(marker, p)) continue;
      map_[static_cast<std::size_t>(marker)] = static_cast<int>(p);
      used_[p] = true;
      Search(marker + 1, missing, found);
      used_[p] = false;
    }
    map_[static_cast<std::size_t>(marker)] = -1;
    if (missing < max_missing_) Search(marker + 1, missing + 1, found);
  }
  bool Consistent(int marker, std::size_t p) const {
    for (int k = 0; k < marker; ++k) {
      const int q = map_[static_cast<std::size_t>(k)];
      if (q < 0) continue;
      const double d = (points_[p].position_in_world_m -
                        points_[static_cast<std::size_t>(q)].position_in_world_m)
                           .norm();
      if (std::abs(d - distances_(marker, k)) > tolerance_) return false;
    }
    return true;
  }

  const Eigen::MatrixXd& distances_;
  std::span<const TrackedPoint> points_;
  const std::vector<bool>& claimed_;
  double tolerance_;
  long* frame_nodes_left_;
  std::vector<int> map_;
  std::vector<bool> used_;
  int max_missing_ = 0;
  long nodes_ = 0;
};

std::array<double, 3> SortedSides(const Eigen::MatrixXd& d, int i, int j, int k) {
  std::array<double, 3> s{d(i, j), d(j, k), d(i, k)};
  std::sort(s.begin(), s.end());
  return s;
}

}  // namespace

void RigidBodyTracker::Impl::FindAmbiguousTriples() {
  struct Triple {
    int body;
    std::array<int, 3> markers;
    std::array<double, 3> sides;
  };
  std::vector<Triple> triples;
  for (int b = 0; b < static_cast<int>(bodies.size()); ++b) {
    const int n = static_cast<int>(bodies[b].definition.markers_in_body_m.size());
    for (int i = 0; i < n; ++i)
      for (int j = i + 1; j < n; ++j)
        for (int k = j + 1; k < n; ++k)
          triples.push_back({b, {i, j, k}, SortedSides(bodies[b].distances_m, i, j, k)});
  }
  // Sorted by the shortest side, a triple's look-alikes are its neighbours
  // within the tolerance: no comparison of every pair.
  const double tol = 2.0 * options.distance_tolerance_m;
  std::sort(triples.begin(), triples.end(),
            [](const Triple& a, const Triple& b) { return a.sides[0] < b.sides[0]; });
  std::vector<bool> ambiguous(triples.size(), false);
  for (std::size_t t = 0; t < triples.size(); ++t) {
    for (std::size_t u = t + 1;
         u < triples.size() && triples[u].sides[0] - triples[t].sides[0] < tol; ++u) {
      if (std::abs(triples[t].sides[1] - triples[u].sides[1]) < tol &&
          std::abs(triples[t].sides[2] - triples[u].sides[2]) < tol) {
        ambiguous[t] = ambiguous[u] = true;
      }
    }
  }
  for (std::size_t t = 0; t < triples.size(); ++t) {
    if (ambiguous[t]) {
      bodies[static_cast<std::size_t>(triples[t].body)].ambiguous_triples.push_back(
          triples[t].markers);
    }
  }
}

void RigidBodyTracker::Impl::Predict(Body& body, double time_s) const {
  const double dt = std::max(0.0, time_s - body.time_s);
  body.time_s = time_s;
  body.dt_s = dt;
  body.position_m += body.velocity_m_per_s * dt;
  body.orientation = (Exp(body.angular_velocity_rad_per_s * dt) * body.orientation).normalized();
  body.position_filter.Predict(dt, options.acceleration_noise_m_per_s2);
  body.orientation_filter.Predict(dt, options.angular_acceleration_noise_rad_per_s2);
}

// Every tracked body's markers take the points nearest their predicted
// places (a marker's own track first), nearest pairs first, each point to
// one body marker only.
void RigidBodyTracker::Impl::MatchTracked() {
  candidates.clear();
  const double gate = options.prediction_gate_m;
  for (int b = 0; b < static_cast<int>(bodies.size()); ++b) {
    Body& body = bodies[static_cast<std::size_t>(b)];
    body.matches.clear();
    if (body.state == RigidBodyState::kLost) continue;
    const RigidTransform predicted(body.orientation, body.position_m);
    const auto& markers = body.definition.markers_in_body_m;
    for (int m = 0; m < static_cast<int>(markers.size()); ++m) {
      const Eigen::Vector3d at = predicted * markers[static_cast<std::size_t>(m)];
      for (int p = 0; p < static_cast<int>(points.size()); ++p) {
        if (claimed[static_cast<std::size_t>(p)]) continue;
        const double d = (points[static_cast<std::size_t>(p)].position_in_world_m - at).norm();
        const bool own_track = points[static_cast<std::size_t>(p)].track_id ==
                               body.track_of_marker[static_cast<std::size_t>(m)];
        if (d > (own_track ? 2.0 * gate : gate)) continue;
        candidates.emplace_back(own_track ? 0.25 * d : d, b, m, p);
      }
    }
  }
  std::sort(candidates.begin(), candidates.end());
  std::vector<std::vector<bool>> marker_taken(bodies.size());
  for (std::size_t b = 0; b < bodies.size(); ++b) {
    marker_taken[b].assign(bodies[b].definition.markers_in_body_m.size(), false);
  }
  for (const auto& [cost, b, m, p] : candidates) {
    (void)cost;
    if (claimed[static_cast<std::size_t>(p)] ||
        marker_taken[static_cast<std::size_t>(b)][static_cast<std::size_t>(m)]) {
      continue;
    }
    claimed[static_cast<std::size_t>(p)] = true;
    marker_taken[static_cast<std::size_t>(b)][static_cast<std::size_t>(m)] = true;
    bodies[static_cast<std::size_t>(b)].matches.push_back({m, p});
  }
}

// The rigid fit of the body's matches; the worst marker is dropped while
// the residual is too high and 3 remain. False (and the matches dropped
// from the fit released) when no fit of 3 or more is good.
bool RigidBodyTracker::Impl::FitMatches(Body& body, RigidTransform* fit, double* rms) {
  if (body.matches.size() < 3) return false;
  for (;;) {
    model_scratch.clear();
    seen_scratch.clear();
    weight_scratch.clear();
    for (const Match& match : body.matches) {
      const TrackedPoint& point = points[static_cast<std::size_t>(match.point)];
      model_scratch.push_back(
          body.definition.markers_in_body_m[static_cast<std::size_t>(match.marker)]);
      seen_scratch.push_back(point.position_in_world_m);
      // A marker seen by more cameras is better placed.
      weight_scratch.push_back(std::max(1, point.ray_count));
    }
    *rms = internal::FitRms(model_scratch, seen_scratch, fit, weight_scratch);
    std::size_t worst = 0;
    double worst_d = -1.0;
    for (std::size_t i = 0; i < body.matches.size(); ++i) {
      const double d = ((*fit) * model_scratch[i] - seen_scratch[i]).norm();
      if (d > worst_d) {
        worst_d = d;
        worst = i;
      }
    }
    if (worst_d <= options.max_marker_error_m) return *rms <= options.max_residual_m;
    // Three markers cannot say which of them is wrong: the fit is refused.
    if (body.matches.size() == 3) break;
    claimed[static_cast<std::size_t>(body.matches[worst].point)] = false;
    body.matches.erase(body.matches.begin() + static_cast<std::ptrdiff_t>(worst));
  }
  ++stats.refused_fits;
  return false;
}

// Two markers: the prediction turned (the least rotation) so its two
// markers point along the seen pair, and moved onto their midpoint.
bool RigidBodyTracker::Impl::TwoMarkerPose(Body& body, RigidTransform* pose) const {
  if (body.matches.size() != 2) return false;
  const auto& markers = body.definition.markers_in_body_m;
  const Eigen::Vector3d& ma = markers[static_cast<std::size_t>(body.matches[0].marker)];
  const Eigen::Vector3d& mb = markers[static_cast<std::size_t>(body.matches[1].marker)];
  const Eigen::Vector3d& oa =
      points[static_cast<std::size_t>(body.matches[0].point)].position_in_world_m;
  const Eigen::Vector3d& ob =
      points[static_cast<std::size_t>(body.matches[1].point)].position_in_world_m;
  if (std::abs((oa - ob).norm() - (ma - mb).norm()) > options.distance_tolerance_m) return false;
  const Eigen::Quaterniond predicted = body.orientation;
  const Eigen::Quaterniond turn =
      Eigen::Quaterniond::FromTwoVectors(predicted * (mb - ma), ob - oa);
  const Eigen::Quaterniond rotation = (turn * predicted).normalized();
  *pose = RigidTransform(rotation, 0.5 * (oa + ob) - rotation * (0.5 * (ma + mb)));
  return true;
}

void RigidBodyTracker::Impl::Start(Body& body, const RigidTransform& fit, double time_s) {
  body.time_s = time_s;
  body.position_m = fit.translation_m();
  body.orientation = fit.rotation();
  body.velocity_m_per_s.setZero();
  for (const Match& match : body.matches) {
    body.velocity_m_per_s += points[static_cast<std::size_t>(match.point)].velocity_m_per_s;
  }
  body.velocity_m_per_s /= static_cast<double>(std::max<std::size_t>(1, body.matches.size()));
  body.angular_velocity_rad_per_s.setZero();
  const double p2 = options.position_noise_m * options.position_noise_m;
  const double r2 = options.orientation_noise_rad * options.orientation_noise_rad;
  body.position_filter.covariance << p2, 0.0, 0.0, 1.0;      // (1 m/s)^2: velocity unknown
  body.orientation_filter.covariance << r2, 0.0, 0.0, 10.0;  // about (3 rad/s)^2
  body.predicted_frames = 0;
  body.state = RigidBodyState::kTracked;
}

void RigidBodyTracker::Impl::Measure(Body& body, const RigidTransform& fit, double variance_scale) {
  const double p2 = options.position_noise_m * options.position_noise_m * variance_scale;
  const double r2 = options.orientation_noise_rad * options.orientation_noise_rad * variance_scale;
  const Eigen::Vector3d position_innovation = fit.translation_m() - body.position_m;
  const Eigen::Vector3d turn = Log(fit.rotation() * body.orientation.conjugate());
  // A fit far from the prediction (a manoeuvre, or a prediction that drifted
  // while the body was seen by 2 markers or none): the filter starts again
  // from the fit instead of lagging. Only a body fitted in the frame set
  // before, an interval ago, gets the rate the jump implies; one coming
  // back from a drifted prediction keeps its rates, made uncertain.
  const bool continuous =
      body.state == RigidBodyState::kTracked && body.predicted_frames == 0 && body.dt_s > 1e-4;
  const double rate_from_jump = continuous ? 1.0 / body.dt_s : 0.0;
  body.predicted_frames = 0;
  if (position_innovation.norm() > options.manoeuvre_m) {
    body.position_m = fit.translation_m();
    body.velocity_m_per_s += position_innovation * rate_from_jump;
    body.position_filter.covariance << p2, 0.0, 0.0,
        std::max(1.0, body.position_filter.covariance(1, 1));
  } else {
    const Eigen::Vector2d kp = body.position_filter.Update(p2);
    body.position_m += kp[0] * position_innovation;
    body.velocity_m_per_s += kp[1] * position_innovation;
  }
  if (turn.norm() > options.manoeuvre_rad) {
    body.orientation = fit.rotation();
    body.angular_velocity_rad_per_s += turn * rate_from_jump;
    body.orientation_filter.covariance << r2, 0.0, 0.0,
        std::max(10.0, body.orientation_filter.covariance(1, 1));
  } else {
    const Eigen::Vector2d kr = body.orientation_filter.Update(r2);
    body.orientation = (Exp(kr[0] * turn) * body.orientation).normalized();
    body.angular_velocity_rad_per_s += kr[1] * turn;
  }
}

// A tracked body's fit this frame: 3 or more markers near the prediction;
// else its signature among the free markers near it (the prediction may
// have drifted while it was hidden); else 2 markers (measured with less
// weight); else the prediction, for a few frames.
void RigidBodyTracker::Impl::Update(Body& body) {
  body.rms_m = 0.0;
  if (FitMatches(body, &body.raw, &body.rms_m) || Reacquire(body)) {
    Measure(body, body.raw, 1.0);
    body.state = RigidBodyState::kTracked;
    body.measured = true;
  } else if (TwoMarkerPose(body, &body.raw)) {
    Measure(body, body.raw, 9.0);
    body.state = RigidBodyState::kTwoMarkers;
    body.measured = true;
  } else {
    for (const Match& match : body.matches) claimed[static_cast<std::size_t>(match.point)] = false;
    body.matches.clear();
    body.state = ++body.predicted_frames > options.max_predicted_frames
                     ? RigidBodyState::kLost
                     : RigidBodyState::kPredicted;
    if (body.state == RigidBodyState::kLost) ++stats.losses;
  }
}

bool RigidBodyTracker::Impl::Reacquire(Body& body) {
  if (body.matches.size() >= body.definition.markers_in_body_m.size()) return false;
  const std::vector<Match> gated = body.matches;
  for (const Match& match : gated) claimed[static_cast<std::size_t>(match.point)] = false;
  // Only points within reach of the prediction take part.
  const std::vector<bool> before = claimed;
  const double reach = body.radius_m + 0.05;
  for (std::size_t p = 0; p < points.size(); ++p) {
    if ((points[p].position_in_world_m - body.position_m).norm() > reach) claimed[p] = true;
  }
  std::vector<Match> found;
  double rms = 0.0;
  const bool ok = SearchBody(static_cast<int>(&body - bodies.data()), 3, &found, &rms) &&
                  found.size() > std::max<std::size_t>(2, gated.size());
  claimed = before;
  body.matches = ok ? found : gated;
  for (const Match& match : body.matches) claimed[static_cast<std::size_t>(match.point)] = true;
  return ok && FitMatches(body, &body.raw, &body.rms_m);
}

bool RigidBodyTracker::Impl::SearchBody(int b, std::size_t min_markers, std::vector<Match>* best,
                                        double* best_rms) {
  const Body& body = bodies[static_cast<std::size_t>(b)];
  std::size_t best_count = 0;
  *best_rms = std::numeric_limits<double>::infinity();
  SignatureSearch search(body.distances_m, points, claimed, options.distance_tolerance_m,
                         &frame_search_nodes);
  search.Run([&](const std::vector<int>& map) {
    std::vector<Match> matches;
    for (int m = 0; m < static_cast<int>(map.size()); ++m) {
      if (map[static_cast<std::size_t>(m)] >= 0)
        matches.push_back({m, map[static_cast<std::size_t>(m)]});
    }
    if (matches.size() < min_markers || matches.size() < best_count) return;
    if (matches.size() == 3) {
      const std::array<int, 3> triple{matches[0].marker, matches[1].marker, matches[2].marker};
      if (std::find(body.ambiguous_triples.begin(), body.ambiguous_triples.end(), triple) !=
          body.ambiguous_triples.end()) {
        return;
      }
    }
    model_scratch.clear();
    seen_scratch.clear();
    for (const Match& match : matches) {
      model_scratch.push_back(
          body.definition.markers_in_body_m[static_cast<std::size_t>(match.marker)]);
      seen_scratch.push_back(points[static_cast<std::size_t>(match.point)].position_in_world_m);
    }
    const double rms = internal::FitRms(model_scratch, seen_scratch, nullptr);
    if (rms > options.max_residual_m) return;
    if (matches.size() > best_count || rms < *best_rms) {
      best_count = matches.size();
      *best_rms = rms;
      *best = std::move(matches);
    }
  });
  return best_count >= min_markers;
}

// Lost bodies among the free points, the best-found first (most markers,
// then the smallest residual), each taking its points out of the search;
// a body whose candidate lost a point to another is searched again. The
// searches share a budget per frame set (frame_search_nodes).
void RigidBodyTracker::Impl::Identify(double time_s) {
  struct Candidate {
    int body;
    std::vector<Match> matches;
    double rms = 0.0;
    bool found = false;
  };
  std::vector<Candidate> lost;
  for (int b = 0; b < static_cast<int>(bodies.size()); ++b) {
    if (bodies[static_cast<std::size_t>(b)].state == RigidBodyState::kLost)
      lost.push_back({b, {}, 0.0, false});
  }
  const auto search = [&](Candidate& c) {
    const std::size_t markers =
        bodies[static_cast<std::size_t>(c.body)].definition.markers_in_body_m.size();
    const std::size_t needed = std::min<std::size_t>(
        markers, static_cast<std::size_t>(std::max(3, options.min_identify_markers)));
    c.matches.clear();
    c.found = SearchBody(c.body, needed, &c.matches, &c.rms);
  };
  for (Candidate& c : lost) search(c);
  for (;;) {
    Candidate* best = nullptr;
    for (Candidate& c : lost) {
      if (!c.found) continue;
      if (best == nullptr || c.matches.size() > best->matches.size() ||
          (c.matches.size() == best->matches.size() && c.rms < best->rms)) {
        best = &c;
      }
    }
    if (best == nullptr) return;
    Body& body = bodies[static_cast<std::size_t>(best->body)];
    body.matches = std::move(best->matches);
    best->found = false;  // tried: found now, or not at all this frame set
    for (const Match& match : body.matches) claimed[static_cast<std::size_t>(match.point)] = true;
    if (!FitMatches(body, &body.raw, &body.rms_m)) {
      for (const Match& match : body.matches)
        claimed[static_cast<std::size_t>(match.point)] = false;
      body.matches.clear();
      continue;
    }
    body.measured = true;
    Start(body, body.raw, time_s);
    ++stats.identifications;
    for (Candidate& c : lost) {
      const bool stolen = std::any_of(c.matches.begin(), c.matches.end(), [&](const Match& m) {
        return claimed[static_cast<std::size_t>(m.point)];
      });
      if (c.found && stolen) search(c);
    }
  }
}

void RigidBodyTracker::Impl::Output(const Body& body, const RigidTransform* raw, double rms,
                                    RigidBodyPose& pose) const {
  pose.state = body.state;
  pose.world_from_body = RigidTransform(body.orientation, body.position_m);
  if (raw != nullptr) pose.world_from_body_raw = *raw;
  pose.velocity_m_per_s = body.velocity_m_per_s;
  pose.residual_m = rms;
  pose.markers_used = static_cast<int>(body.matches.size());
  pose.point_of_marker.assign(body.definition.markers_in_body_m.size(), -1);
  for (const Match& match : body.matches) {
    pose.point_of_marker[static_cast<std::size_t>(match.marker)] = match.point;
  }
}

Result<RigidBodyTracker> RigidBodyTracker::Create(RigidBodySet set,
                                                  const RigidBodyTrackerOptions& options) {
  MOCAP_RETURN_IF_ERROR(ValidateRigidBodies(set));
  MOCAP_RETURN_IF_ERROR(ValidateRigidBodyTrackerOptions(options));
  auto impl = std::make_unique<Impl>();
  impl->options = options;
  for (const RigidBodyDefinition& definition : set.bodies) {
    Impl::Body& body = impl->bodies.emplace_back();
    body.definition = definition;
    const int n = static_cast<int>(definition.markers_in_body_m.size());
    body.distances_m.resize(n, n);
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j)
        body.distances_m(i, j) = (definition.markers_in_body_m[static_cast<std::size_t>(i)] -
                                  definition.markers_in_body_m[static_cast<std::size_t>(j)])
                                     .norm();
    body.track_of_marker.assign(static_cast<std::size_t>(n), -1);
    for (const Eigen::Vector3d& m : definition.markers_in_body_m) {
      body.radius_m = std::max(body.radius_m, m.norm());
    }
  }
  impl->set = std::move(set);
  impl->FindAmbiguousTriples();
  return RigidBodyTracker(std::move(impl));
}

RigidBodyTracker::RigidBodyTracker(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
RigidBodyTracker::RigidBodyTracker(RigidBodyTracker&&) noexcept = default;
RigidBodyTracker& RigidBodyTracker::operator=(RigidBodyTracker&&) noexcept = default;
RigidBodyTracker::~RigidBodyTracker() = default;

const RigidBodySet& RigidBodyTracker::bodies() const { return impl_->set; }
const RigidBodyStats& RigidBodyTracker::stats() const { return impl_->stats; }

void RigidBodyTracker::Reset() {
  for (Impl::Body& body : impl_->bodies) {
    body.state = RigidBodyState::kLost;
    std::fill(body.track_of_marker.begin(), body.track_of_marker.end(), -1);
  }
}

void RigidBodyTracker::Process(std::span<const TrackedPoint> points,
                               const std::vector<bool>& exclude, double time_s,
                               std::vector<RigidBodyPose>& poses) {
  Impl& s = *impl_;
  ++s.stats.frames;
  s.points = points;
  s.claimed.assign(points.size(), false);
  s.frame_search_nodes = kFrameSearchNodes;
  for (std::size_t p = 0; p < points.size() && p < exclude.size(); ++p) s.claimed[p] = exclude[p];
  for (Impl::Body& body : s.bodies) {
    if (body.state != RigidBodyState::kLost) s.Predict(body, time_s);
  }
  s.MatchTracked();
  for (Impl::Body& body : s.bodies) {
    body.measured = false;
    if (body.state != RigidBodyState::kLost) s.Update(body);
  }
  s.Identify(time_s);
  poses.resize(s.bodies.size());
  for (std::size_t b = 0; b < s.bodies.size(); ++b) {
    Impl::Body& body = s.bodies[b];
    for (const Match& match : body.matches) {
      body.track_of_marker[static_cast<std::size_t>(match.marker)] =
          points[static_cast<std::size_t>(match.point)].track_id;
    }
    s.Output(body, body.measured ? &body.raw : nullptr, body.rms_m, poses[b]);
  }
}

}  // namespace mocap::reconstruct
