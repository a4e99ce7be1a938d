#include "mocap/simulators/rigid_props.h"

#include <fmt/format.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numbers>
#include <optional>
#include <random>
#include <utility>

#include "mocap/core/csv.h"

namespace mocap::simulators {
namespace {

// Knots of the flight paths, one a second; a drone moves about one chord
// (speed * period) per knot.
constexpr double kKnotPeriodS = 1.0;
// Every this many knots two props pass one above the other.
constexpr int kPassEveryKnots = 5;
// Knots stay this far inside the flight volume: a uniform Catmull-Rom
// spline overshoots its knots by at most 1/8 of a chord.
constexpr double kWallMarginM = 0.15;
// Outside the passes props try to keep this far apart at knots, and this
// far between them; anywhere, they are never closer than kMinSeparationM.
constexpr double kFreeKnotClearanceM = 0.6;
constexpr double kFreeSegmentClearanceM = 0.4;
constexpr double kMinSeparationM = 0.15;
constexpr int kCandidates = 48;
constexpr int kAttempts = 20;
constexpr double kArmRadiusM = 0.012;
constexpr double kDeg = std::numbers::pi / 180.0;

using Knots = std::vector<std::vector<Eigen::Vector3d>>;  // [prop][knot]

// Uniform in [0, 1) from the generator's raw output, so the paths are the
// same with every standard library (std::uniform_real_distribution is not).
double Uniform01(std::mt19937& rng) { return static_cast<double>(rng()) / 4294967296.0; }
double Uniform(std::mt19937& rng, double lo, double hi) { return lo + (hi - lo) * Uniform01(rng); }

Eigen::Vector3d Mm(double x, double y, double z) { return Eigen::Vector3d(x, y, z) * 1e-3; }

// The drones' size: markers out to 240 mm from the centre (RMS 140 mm), as
// on the arms and legs of a 450 mm-class quadcopter. Orientation accuracy
// goes with the markers' spread (docs/rigid-bodies.md).
constexpr double kDroneScale = 1.4;
Eigen::Vector3d DroneMm(double x, double y, double z) {
  return Mm(kDroneScale * x, kDroneScale * y, z);
}

// Hand-made layouts (mm before scaling, body frame: origin between the
// arms, z up, markers 20-40 mm above the arms), chosen so that within a
// body no two marker distances are within 14 mm and no triangle of one body
// matches a triangle of another to 18 mm in every side: nothing a tracker
// could confuse.
std::vector<RigidPropDefinition> DroneLayouts() {
  return {
      {"drone1",
       {DroneMm(-44, -38, 30), DroneMm(-100, -13, 35), DroneMm(28, -71, 35),
        DroneMm(118, 124, 35)}},
      {"drone2",
       {DroneMm(-36, -63, 25), DroneMm(-54, -117, 20), DroneMm(-79, 121, 20), DroneMm(77, -36, 30),
        DroneMm(92, 95, 40)}},
      {"drone3",
       {DroneMm(-7, 19, 20), DroneMm(-69, -118, 40), DroneMm(23, 101, 25), DroneMm(52, -4, 25)}},
  };
}

// The twins: one layout (as distinct from the drones as they are from each
// other), twin2's marker 1 moved 7.8 mm.
std::vector<RigidPropDefinition> TwinLayouts() {
  return {
      {"twin1", {Mm(51, -20, 35), Mm(36, 24, 30), Mm(26, -80, 35), Mm(-112, 77, 25)}},
      {"twin2", {Mm(51, -20, 35), Mm(42, 19, 30), Mm(26, -80, 35), Mm(-112, 77, 25)}},
  };
}

Eigen::Vector3d CatmullRom(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1,
                           const Eigen::Vector3d& p2, const Eigen::Vector3d& p3, double u) {
  const double u2 = u * u;
  const double u3 = u2 * u;
  return 0.5 * ((2.0 * p1) + (-p0 + p2) * u + (2.0 * p0 - 5.0 * p1 + 4.0 * p2 - p3) * u2 +
                (-p0 + 3.0 * p1 - 3.0 * p2 + p3) * u3);
}

// The centre on the segment from knot k to k + 1 (needs knots k-1..k+2).
Eigen::Vector3d OnSegment(const std::vector<Eigen::Vector3d>& knots, int k, double u) {
  const auto i = static_cast<std::size_t>(k);
  return CatmullRom(knots[i - 1], knots[i], knots[i + 1], knots[i + 2], u);
}

// Knot i is at time (i - 1) * period: knot 0 only shapes the first segment.
Eigen::Vector3d CentreAt(const std::vector<Eigen::Vector3d>& knots, double time_s) {
  const double x = time_s / kKnotPeriodS;
  const int k =
      std::clamp(static_cast<int>(std::floor(x)) + 1, 1, static_cast<int>(knots.size()) - 3);
  return OnSegment(knots, k, std::clamp(x - (k - 1), 0.0, 1.0));
}

struct Box {
  Eigen::Vector3d low;
  Eigen::Vector3d high;
  bool Contains(const Eigen::Vector3d& p) const {
    return (p.array() >= low.array()).all() && (p.array() <= high.array()).all();
  }
  Eigen::Vector3d Clamp(const Eigen::Vector3d& p) const { return p.cwiseMax(low).cwiseMin(high); }
  Box Shrunk(const Eigen::Vector3d& by) const { return {low + by, high - by}; }
};

Box FlightBox(const RigidPropsOptions& options) {
  const Eigen::Vector3d& size = options.flight_size_m;
  return {{-0.5 * size.x(), -0.5 * size.y(), options.flight_floor_m},
          {0.5 * size.x(), 0.5 * size.y(), options.flight_floor_m + size.z()}};
}

// Two props passing at knot `meet`: `upper` above `lower`, each flying
// straight through its point from knot meet-1 to meet+1.
struct Pass {
  int meet = 0;
  int upper = 0;
  int lower = 0;
  Eigen::Vector3d upper_at_m, lower_at_m;  // at knot `meet`
  Eigen::Vector3d upper_dir, lower_dir;    // horizontal unit directions
};

// The pairs in the order they meet: each pair in turn, seeded.
std::vector<std::pair<int, int>> PassPairs(int props, std::mt19937& rng) {
  std::vector<std::pair<int, int>> pairs;
  if (props == 3) return {{0, 1}, {1, 2}, {2, 0}};
  for (int a = 0; a < props; ++a) {
    for (int b = a + 1; b < props; ++b) pairs.emplace_back(a, b);
  }
  for (std::size_t i = pairs.size(); i > 1; --i) {
    std::swap(pairs[i - 1], pairs[static_cast<std::size_t>(rng() % i)]);
  }
  // The last two (the twins) meet first: the hardest pass to tell apart.
  const auto twins = std::find(pairs.begin(), pairs.end(), std::pair(props - 2, props - 1));
  std::rotate(pairs.begin(), twins, twins + 1);
  return pairs;
}

// Where two props meet, planned from where they are at the knot before
// the approach (knot meet-3): at their midpoint (jittered across their line),
// head on, 0.18-0.22 m one above the other and up to 0.06 m aside.
Pass PlanPass(const Knots& knots, int a, int b, int meet, const Box& box, std::mt19937& rng) {
  Pass pass;
  pass.meet = meet;
  const bool a_up = Uniform01(rng) < 0.5;
  pass.upper = a_up ? a : b;
  pass.lower = a_up ? b : a;
  const Eigen::Vector3d& from_a =
      knots[static_cast<std::size_t>(a)][static_cast<std::size_t>(meet - 3)];
  const Eigen::Vector3d& from_b =
      knots[static_cast<std::size_t>(b)][static_cast<std::size_t>(meet - 3)];
  Eigen::Vector3d dir(from_b.x() - from_a.x(), from_b.y() - from_a.y(), 0.0);
  if (dir.norm() < 1e-3) dir = Eigen::Vector3d(1.0, 0.0, 0.0);
  dir.normalize();
  const Eigen::Vector3d across(-dir.y(), dir.x(), 0.0);
  const double vertical_m = Uniform(rng, 0.18, 0.22);
  const double aside_m = Uniform(rng, 0.0, 0.06);
  const Box meet_box = box.Shrunk(Eigen::Vector3d(0.0, 0.0, 0.5 * vertical_m));
  const Eigen::Vector3d mid =
      meet_box.Clamp(0.5 * (from_a + from_b) + Uniform(rng, -0.2, 0.2) * across);
  const Eigen::Vector3d half(0.0, 0.0, 0.5 * vertical_m);
  pass.upper_at_m = mid + half + 0.5 * aside_m * across;
  pass.lower_at_m = mid - half - 0.5 * aside_m * across;
  // a flies toward b's side, b toward a's, a little off head-on.
  const double turn = Uniform(rng, -0.6, 0.6);
  const Eigen::Vector3d dir_b = -(Eigen::AngleAxisd(turn, Eigen::Vector3d::UnitZ()) * dir);
  pass.upper_dir = a_up ? dir : dir_b;
  pass.lower_dir = a_up ? dir_b : dir;
  return pass;
}

// A passing prop's knot: approach (meet-2), entry (meet-1), the pass, exit.
Eigen::Vector3d PassKnot(const Pass& pass, bool upper, const Eigen::Vector3d& before, int knot,
                         double chord_m, const Box& box, std::mt19937& rng) {
  const Eigen::Vector3d& at = upper ? pass.upper_at_m : pass.lower_at_m;
  const Eigen::Vector3d& dir = upper ? pass.upper_dir : pass.lower_dir;
  const int offset = knot - pass.meet;
  if (offset == 0) return at;
  if (offset == 1) return box.Clamp(at + chord_m * dir);
  const Eigen::Vector3d entry = box.Clamp(at - chord_m * dir);
  if (offset == -1) return entry;
  // Approach: half way to the entry at the pass's height, so that the
  // props stay level (and apart by the planned height) while passing.
  Eigen::Vector3d approach = 0.5 * (before + entry);
  approach.z() = at.z();
  approach += Eigen::Vector3d(Uniform(rng, -0.1, 0.1), Uniform(rng, -0.1, 0.1), 0.0);
  return box.Clamp(approach);
}

// Least distance between the segments k..k+1 of two props (both knots up
// to k+2 placed), at steps + 1 equal times.
double SegmentDistance(const Knots& knots, int a, int b, int k, int steps) {
  double least = 1e9;
  for (int i = 0; i <= steps; ++i) {
    const double u = static_cast<double>(i) / steps;
    least = std::min(least, (OnSegment(knots[static_cast<std::size_t>(a)], k, u) -
                             OnSegment(knots[static_cast<std::size_t>(b)], k, u))
                                .norm());
  }
  return least;
}

// Plans every prop's knots, knot by knot: the props passing now where the
// pass puts them, the others on free flight clear of all placed before. A
// knot whose newly fixed segment brings two props too close is placed
// again, and when that keeps failing the knot before it too.
class PathPlanner {
 public:
  PathPlanner(int props, int num_knots, double chord_m, const Box& box, std::mt19937& rng)
      : knots_(static_cast<std::size_t>(props),
               std::vector<Eigen::Vector3d>(static_cast<std::size_t>(num_knots))),
        heading_(static_cast<std::size_t>(props)),
        num_knots_(num_knots),
        chord_m_(chord_m),
        box_(box),
        rng_(rng) {
    for (double& h : heading_) h = Uniform(rng_, -std::numbers::pi, std::numbers::pi);
    pairs_ = PassPairs(props, rng_);
  }

  Knots Run() {
    std::vector<int> tries(static_cast<std::size_t>(num_knots_), 0);
    int budget = 64 * num_knots_;
    for (int k = 0; k < num_knots_; ++k) {
      PlaceKnot(k);
      if (SegmentClear(k) || --budget <= 0) continue;
      if (++tries[static_cast<std::size_t>(k)] < 8) {
        --k;  // again
      } else {
        tries[static_cast<std::size_t>(k)] = 0;
        k = std::max(-1, k - 2);  // the knot before, then on
      }
    }
    return std::move(knots_);
  }

 private:
  // The pass whose window (approach to exit) holds knot k, if any.
  std::optional<int> PassOf(int k) const {
    if (k < 1 || (k - 1) % kPassEveryKnots > 3) return std::nullopt;
    const int e = (k - 1) / kPassEveryKnots;
    if (MeetOf(e) + 1 >= num_knots_) return std::nullopt;
    return e;
  }
  static int MeetOf(int e) { return 3 + kPassEveryKnots * e; }
  const std::pair<int, int>& PairOf(int e) const {
    return pairs_[static_cast<std::size_t>(e) % pairs_.size()];
  }

  Eigen::Vector3d& At(int prop, int k) {
    return knots_[static_cast<std::size_t>(prop)][static_cast<std::size_t>(k)];
  }

  void PlaceKnot(int k) {
    std::vector<int> placed;
    if (const std::optional<int> e = PassOf(k)) {
      const auto& [a, b] = PairOf(*e);
      if (plans_.size() <= static_cast<std::size_t>(*e))
        plans_.resize(static_cast<std::size_t>(*e) + 1);
      Pass& pass = plans_[static_cast<std::size_t>(*e)];
      if (k == MeetOf(*e) - 2) pass = PlanPass(knots_, a, b, MeetOf(*e), box_, rng_);
      for (const int p : {pass.upper, pass.lower}) {
        At(p, k) = PassKnot(pass, p == pass.upper, At(p, k - 1), k, chord_m_, box_, rng_);
        placed.push_back(p);
      }
    }
    for (int p = 0; p < static_cast<int>(knots_.size()); ++p) {
      if (std::find(placed.begin(), placed.end(), p) != placed.end()) continue;
      PlaceFreeKnot(p, k, placed);
      placed.push_back(p);
    }
  }

  // Whether props a and b pass each other on the segment from knot j.
  bool PassingOn(int a, int b, int j) const {
    const std::optional<int> e = PassOf(j);
    if (!e || (j != MeetOf(*e) - 1 && j != MeetOf(*e))) return false;
    const auto& [p, q] = PairOf(*e);
    return (a == p && b == q) || (a == q && b == p);
  }

  // >= 0 when prop's knot k keeps clear of the props placed at k.
  double Clearance(int prop, int k, const std::vector<int>& placed) {
    double score = 1e9;
    for (int other : placed) {
      score = std::min(score, (At(prop, k) - At(other, k)).norm() - kFreeKnotClearanceM);
      if (k < 3) continue;
      const double least_m =
          PassingOn(prop, other, k - 2) ? kMinSeparationM + 0.01 : kFreeSegmentClearanceM;
      score = std::min(score, SegmentDistance(knots_, prop, other, k - 2, 16) - least_m);
    }
    return score;
  }

  // A free prop's knot: a chord on from its last knot, turning up to 60 deg
  // from its heading (any way once that keeps failing), inside the box and
  // clear of the props already placed; the clearest candidate if none is.
  void PlaceFreeKnot(int prop, int k, const std::vector<int>& placed) {
    const Eigen::Vector3d from =
        k > 0 ? At(prop, k - 1) : Eigen::Vector3d(0.5 * (box_.low + box_.high));
    double& heading = heading_[static_cast<std::size_t>(prop)];
    Eigen::Vector3d best = from;  // hover when nothing fits
    double best_score = -1e18;
    double best_heading = heading;
    for (int c = 0; c < kCandidates && best_score < 0.0; ++c) {
      const double turn = (c < kCandidates / 2 ? 60.0 : 180.0) * kDeg * Uniform(rng_, -1.0, 1.0);
      const double climb = Uniform(rng_, -0.4, 0.4);
      const Eigen::Vector3d step(std::cos(heading + turn) * std::cos(climb),
                                 std::sin(heading + turn) * std::cos(climb), std::sin(climb));
      const Eigen::Vector3d anywhere(Uniform01(rng_), Uniform01(rng_), Uniform01(rng_));
      const Eigen::Vector3d candidate =
          k == 0 ? Eigen::Vector3d(box_.low + anywhere.cwiseProduct(box_.high - box_.low))
                 : Eigen::Vector3d(from + chord_m_ * step);
      if (!box_.Contains(candidate)) continue;
      At(prop, k) = candidate;
      const double score = Clearance(prop, k, placed);
      if (score > best_score) {
        best_score = score;
        best = candidate;
        best_heading = heading + turn;
      }
    }
    At(prop, k) = best;
    heading = best_heading;
  }

  // The segment from knot k-2, fixed now, keeps every pair apart.
  bool SegmentClear(int k) const {
    if (k < 3) return true;
    const int props = static_cast<int>(knots_.size());
    for (int a = 0; a < props; ++a) {
      for (int b = 0; b < a; ++b) {
        if (SegmentDistance(knots_, a, b, k - 2, 128) < kMinSeparationM + 0.002) return false;
      }
    }
    return true;
  }

  Knots knots_;
  std::vector<double> heading_;
  int num_knots_;
  double chord_m_;
  Box box_;
  std::mt19937& rng_;
  std::vector<std::pair<int, int>> pairs_;
  std::vector<Pass> plans_;  // by pass, each planned at its approach knot
};

// Turning about the vertical (a full circle every 8-12 s, either way, with
// a wobble) and rolling and pitching (up to 17 deg each, 24 together).
struct Attitude {
  double yaw0 = 0.0, yaw_rate = 0.0, wobble_rate = 0.0, wobble_phase = 0.0;
  double roll_amplitude = 0.0, roll_rate = 0.0, roll_phase = 0.0;
  double pitch_amplitude = 0.0, pitch_rate = 0.0, pitch_phase = 0.0;

  static Attitude Random(std::mt19937& rng) {
    const double two_pi = 2.0 * std::numbers::pi;
    Attitude a;
    a.yaw0 = Uniform(rng, 0.0, two_pi);
    a.yaw_rate = (Uniform01(rng) < 0.5 ? -1.0 : 1.0) * two_pi / Uniform(rng, 8.0, 12.0);
    a.wobble_rate = Uniform(rng, 0.5, 1.5);
    a.wobble_phase = Uniform(rng, 0.0, two_pi);
    a.roll_amplitude = Uniform(rng, 12.0, 17.0) * kDeg;
    a.roll_rate = Uniform(rng, 0.6, 1.4);
    a.roll_phase = Uniform(rng, 0.0, two_pi);
    a.pitch_amplitude = Uniform(rng, 12.0, 17.0) * kDeg;
    a.pitch_rate = Uniform(rng, 0.6, 1.4);
    a.pitch_phase = Uniform(rng, 0.0, two_pi);
    return a;
  }
  Eigen::Quaterniond At(double t) const {
    const double yaw = yaw0 + yaw_rate * t + 0.3 * std::sin(wobble_rate * t + wobble_phase);
    const double roll = roll_amplitude * std::sin(roll_rate * t + roll_phase);
    const double pitch = pitch_amplitude * std::sin(pitch_rate * t + pitch_phase);
    return Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
           Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
           Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX());
  }
};

// The poses at every sample, sample-major.
std::vector<RigidTransform> SamplePoses(const Knots& knots, const std::vector<Attitude>& attitudes,
                                        int num_samples, double rate_hz) {
  std::vector<RigidTransform> poses;
  poses.reserve(static_cast<std::size_t>(num_samples) * knots.size());
  for (int s = 0; s < num_samples; ++s) {
    const double t = s / rate_hz;
    for (std::size_t p = 0; p < knots.size(); ++p) {
      poses.emplace_back(attitudes[p].At(t), CentreAt(knots[p], t));
    }
  }
  return poses;
}

// Centres inside the flight volume and apart by kMinSeparationM throughout.
bool PathsFit(const RigidPropsTruth& truth, const Box& box) {
  const int props = truth.num_props();
  for (int s = 0; s < truth.num_samples; ++s) {
    for (int a = 0; a < props; ++a) {
      const Eigen::Vector3d& at = truth.PoseAtSample(s, a).translation_m();
      if (!box.Contains(at)) return false;
      for (int b = 0; b < a; ++b) {
        if ((at - truth.PoseAtSample(s, b).translation_m()).norm() < kMinSeparationM) return false;
      }
    }
  }
  return true;
}

// Poses of `props` that fit the volume and keep apart (a fresh path from
// the generator's state when one does not).
Result<RigidPropsTruth> FlyProps(const RigidPropsOptions& options,
                                 std::vector<RigidPropDefinition> props) {
  std::mt19937 rng(options.seed);
  RigidPropsTruth truth;
  truth.props = std::move(props);
  truth.sample_rate_hz = options.sample_rate_hz;
  truth.num_samples = static_cast<int>(std::ceil(options.duration_s * options.sample_rate_hz)) + 1;
  const Box box = FlightBox(options);
  const Box knot_box = box.Shrunk(Eigen::Vector3d::Constant(kWallMarginM));
  const int num_knots =
      static_cast<int>(std::floor(truth.num_samples / options.sample_rate_hz / kKnotPeriodS)) + 4;
  // Chords a little longer than speed * period, as turns and passes make the
  // path shorter than its chords; in a small volume the props fly slower, a
  // chord fitting across it.
  const Eigen::Vector3d knot_span = knot_box.high - knot_box.low;
  const double chord_m = std::min(1.15 * options.speed_m_per_s * kKnotPeriodS,
                                  0.6 * std::min(knot_span.x(), knot_span.y()));
  for (int attempt = 0; attempt < kAttempts; ++attempt) {
    const Knots knots = PathPlanner(truth.num_props(), num_knots, chord_m, knot_box, rng).Run();
    std::vector<Attitude> attitudes;
    for (int p = 0; p < truth.num_props(); ++p) attitudes.push_back(Attitude::Random(rng));
    truth.world_from_prop =
        SamplePoses(knots, attitudes, truth.num_samples, options.sample_rate_hz);
    if (PathsFit(truth, box)) return truth;
  }
  return InternalError(
      fmt::format("rigid props: no flight paths keep the props {} m apart in {} tries (seed {})",
                  kMinSeparationM, kAttempts, options.seed));
}

// Two arms crossing under the markers, as long as the layout is wide.
std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> ArmsInBody(
    const RigidPropDefinition& prop) {
  double reach_m = 0.0;
  for (const Eigen::Vector3d& m : prop.markers_in_body_m)
    reach_m = std::max(reach_m, m.head<2>().norm());
  const double c = reach_m * std::cos(std::numbers::pi / 4.0);
  return {{Eigen::Vector3d(c, c, 0.0), Eigen::Vector3d(-c, -c, 0.0)},
          {Eigen::Vector3d(-c, c, 0.0), Eigen::Vector3d(c, -c, 0.0)}};
}

SceneTrack MakeTrack(const RigidPropsTruth& truth, double marker_diameter_m) {
  SceneTrack track;
  track.kind = "props";
  std::vector<std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>>> arms;
  for (const RigidPropDefinition& prop : truth.props) {
    for (std::size_t k = 0; k < prop.markers_in_body_m.size(); ++k) {
      track.marker_names.push_back(prop.name + "-" + std::to_string(k));
      track.marker_diameter_m.push_back(marker_diameter_m);
    }
    arms.push_back(ArmsInBody(prop));
    track.num_capsules += static_cast<int>(arms.back().size());
  }
  track.sample_rate_hz = truth.sample_rate_hz;
  track.num_samples = truth.num_samples;
  track.marker_in_world_m.reserve(static_cast<std::size_t>(track.num_samples) *
                                  track.marker_names.size());
  track.capsules.reserve(static_cast<std::size_t>(track.num_samples) *
                         static_cast<std::size_t>(track.num_capsules));
  for (int s = 0; s < truth.num_samples; ++s) {
    for (int p = 0; p < truth.num_props(); ++p) {
      const RigidTransform& world_from_prop = truth.PoseAtSample(s, p);
      for (const Eigen::Vector3d& m : truth.props[static_cast<std::size_t>(p)].markers_in_body_m) {
        track.marker_in_world_m.push_back(world_from_prop * m);
      }
      for (const auto& [a, b] : arms[static_cast<std::size_t>(p)]) {
        track.capsules.push_back({world_from_prop * a, world_from_prop * b, kArmRadiusM});
      }
    }
  }
  return track;
}

}  // namespace

Status ValidateRigidPropsOptions(const RigidPropsOptions& options) {
  if (!(options.duration_s > 0.0 && options.duration_s <= 3600.0)) {
    return InvalidArgumentError("rigid props: duration_s must be in (0, 3600] s");
  }
  if (!(options.sample_rate_hz >= 1.0 && options.sample_rate_hz <= 10000.0)) {
    return InvalidArgumentError("rigid props: sample_rate_hz must be in [1, 10000] Hz");
  }
  const Eigen::Vector3d& size = options.flight_size_m;
  if (!(size.allFinite() && size.x() >= 1.5 && size.y() >= 1.5 && size.z() >= 0.6 &&
        size.maxCoeff() <= 100.0)) {
    return InvalidArgumentError(
        "rigid props: flight_size_m must be at least 1.5 x 1.5 x 0.6 m (and at most 100 m)");
  }
  if (!(options.flight_floor_m >= 0.0 && options.flight_floor_m <= 100.0)) {
    return InvalidArgumentError("rigid props: flight_floor_m must be in [0, 100] m");
  }
  if (!(options.speed_m_per_s >= 0.2 && options.speed_m_per_s <= 2.0)) {
    return InvalidArgumentError("rigid props: speed_m_per_s must be in [0.2, 2] m/s");
  }
  if (!(options.marker_diameter_m > 0.0 && options.marker_diameter_m <= 0.03)) {
    return InvalidArgumentError("rigid props: marker_diameter_m must be in (0, 0.03] m");
  }
  return Status::Ok();
}

RigidTransform RigidPropsTruth::PoseAt(double time_s, int prop) const {
  MOCAP_CHECK(num_samples >= 1 && prop >= 0 && prop < num_props(),
              "PoseAt: prop " + std::to_string(prop) + " of " + std::to_string(num_props()) + ", " +
                  std::to_string(num_samples) + " samples");
  if (num_samples == 1 || !(sample_rate_hz > 0.0)) return PoseAtSample(0, prop);
  const double x = std::clamp((time_s - first_time_s) * sample_rate_hz, 0.0,
                              static_cast<double>(num_samples - 1));
  const int s0 = std::min(static_cast<int>(std::floor(x)), num_samples - 2);
  const double w = x - s0;
  const RigidTransform& a = PoseAtSample(s0, prop);
  const RigidTransform& b = PoseAtSample(s0 + 1, prop);
  return {a.rotation().slerp(w, b.rotation()),
          (1.0 - w) * a.translation_m() + w * b.translation_m()};
}

Result<RigidPropsScene> MakeRigidPropsScene(const RigidPropsOptions& options) {
  MOCAP_RETURN_IF_ERROR(ValidateRigidPropsOptions(options));
  std::vector<RigidPropDefinition> props = DroneLayouts();
  if (options.twins) {
    for (RigidPropDefinition& twin : TwinLayouts()) props.push_back(std::move(twin));
  }
  RigidPropsScene scene;
  MOCAP_ASSIGN_OR_RETURN(scene.truth, FlyProps(options, std::move(props)));
  scene.track = MakeTrack(scene.truth, options.marker_diameter_m);
  MOCAP_RETURN_IF_ERROR(ValidateSceneTrack(scene.track));
  return scene;
}

std::string FormatRigidPropsTruth(const RigidPropsTruth& truth) {
  std::string text = "sample,time_s,prop,x_m,y_m,z_m,qw,qx,qy,qz\n";
  for (int s = 0; s < truth.num_samples; ++s) {
    for (int p = 0; p < truth.num_props(); ++p) {
      const RigidTransform& pose = truth.PoseAtSample(s, p);
      const Eigen::Quaterniond& q = pose.rotation();
      const Eigen::Vector3d& t = pose.translation_m();
      text += fmt::format("{},{:.9f},{},{:.6f},{:.6f},{:.6f},{:.9f},{:.9f},{:.9f},{:.9f}\n", s,
                          truth.first_time_s + (s > 0 ? s / truth.sample_rate_hz : 0.0),
                          truth.props[static_cast<std::size_t>(p)].name, t.x(), t.y(), t.z(), q.w(),
                          q.x(), q.y(), q.z());
    }
  }
  return text;
}

namespace {

// One row of props_truth.csv.
struct TruthRow {
  long long sample = 0;
  double time_s = 0.0;
  int prop = 0;
  RigidTransform world_from_prop;
  int line = 0;
};

struct TruthColumns {
  int sample, time, prop, x, y, z, qw, qx, qy, qz;
};

Result<TruthColumns> FindTruthColumns(const CsvReader& csv) {
  TruthColumns c{};
  const std::pair<const char*, int*> names[] = {
      {"sample", &c.sample}, {"time_s", &c.time}, {"prop", &c.prop}, {"x_m", &c.x}, {"y_m", &c.y},
      {"z_m", &c.z},         {"qw", &c.qw},       {"qx", &c.qx},     {"qy", &c.qy}, {"qz", &c.qz}};
  for (const auto& [name, column] : names) {
    MOCAP_ASSIGN_OR_RETURN(*column, csv.Column(name));
  }
  return c;
}

// The current row; a new prop name is appended to `names`.
Result<TruthRow> ParseTruthRow(const CsvReader& csv, const TruthColumns& c,
                               std::vector<std::string>& names) {
  TruthRow row;
  row.line = csv.line_number();
  MOCAP_ASSIGN_OR_RETURN(row.sample, csv.Int(c.sample));
  if (row.sample < 0) return csv.Error("sample must be >= 0");
  MOCAP_ASSIGN_OR_RETURN(row.time_s, csv.Double(c.time));
  MOCAP_ASSIGN_OR_RETURN(const std::string_view name, csv.Field(c.prop));
  if (name.empty()) return csv.Error("empty prop name");
  const auto found = std::find(names.begin(), names.end(), name);
  row.prop = static_cast<int>(found - names.begin());
  if (found == names.end()) names.emplace_back(name);
  double v[7];
  const int columns[7] = {c.x, c.y, c.z, c.qw, c.qx, c.qy, c.qz};
  for (int i = 0; i < 7; ++i) {
    MOCAP_ASSIGN_OR_RETURN(v[i], csv.Double(columns[i]));
  }
  const Eigen::Quaterniond q(v[3], v[4], v[5], v[6]);
  if (std::abs(q.norm() - 1.0) > 1e-4) {
    return csv.Error(
        fmt::format("quaternion ({}, {}, {}, {}) is not of unit length", v[3], v[4], v[5], v[6]));
  }
  row.world_from_prop = RigidTransform(q, Eigen::Vector3d(v[0], v[1], v[2]));
  return row;
}

// The rows in place: every sample 0..N-1 has one row per prop, and its
// time is sample / rate for one rate.
Result<RigidPropsTruth> AssembleTruth(const std::vector<TruthRow>& rows,
                                      std::vector<std::string> names, const std::string& file) {
  if (rows.empty()) return ParseError(file, 0, "no rows");
  long long last = 0;
  const TruthRow* last_row = &rows.front();
  for (const TruthRow& row : rows) {
    if (row.sample > last) last_row = &row;
    last = std::max(last, row.sample);
  }
  const std::size_t props = names.size();
  if (static_cast<unsigned long long>(last) >= rows.size() ||
      static_cast<std::size_t>(last + 1) * props != rows.size()) {
    return ParseError(
        file, 0,
        fmt::format(
            "{} rows for {} props and samples 0 to {}: expected one row per sample and prop",
            rows.size(), props, last));
  }
  RigidPropsTruth truth;
  for (std::string& name : names) truth.props.push_back({std::move(name), {}});
  truth.num_samples = static_cast<int>(last + 1);
  for (const TruthRow& row : rows) {
    if (row.sample == 0) truth.first_time_s = row.time_s;
  }
  truth.sample_rate_hz =
      last > 0 ? static_cast<double>(last) / (last_row->time_s - truth.first_time_s) : 0.0;
  if (last > 0 && !(truth.sample_rate_hz > 0.0 && std::isfinite(truth.sample_rate_hz))) {
    return ParseError(file, last_row->line, "time_s must grow with the sample");
  }
  truth.world_from_prop.resize(rows.size());
  std::vector<int> line_of(rows.size(), 0);
  for (const TruthRow& row : rows) {
    const double expected_s =
        truth.first_time_s + (last > 0 ? row.sample / truth.sample_rate_hz : 0.0);
    if (std::abs(row.time_s - expected_s) > 1e-6) {
      return ParseError(file, row.line,
                        fmt::format("time_s {} is not sample {} at {} Hz (expected {:.9f})",
                                    row.time_s, row.sample, truth.sample_rate_hz, expected_s));
    }
    const auto i =
        static_cast<std::size_t>(row.sample) * props + static_cast<std::size_t>(row.prop);
    if (line_of[i] != 0) {
      return ParseError(
          file, row.line,
          fmt::format("second row for sample {} and prop {} (first at line {})", row.sample,
                      truth.props[static_cast<std::size_t>(row.prop)].name, line_of[i]));
    }
    line_of[i] = row.line;
    truth.world_from_prop[i] = row.world_from_prop;
  }
  return truth;
}

Result<RigidPropsTruth> ReadTruthRows(CsvReader csv) {
  MOCAP_ASSIGN_OR_RETURN(const TruthColumns columns, FindTruthColumns(csv));
  std::vector<TruthRow> rows;
  std::vector<std::string> names;
  while (csv.Next()) {
    MOCAP_ASSIGN_OR_RETURN(TruthRow row, ParseTruthRow(csv, columns, names));
    rows.push_back(std::move(row));
  }
  return AssembleTruth(rows, std::move(names), csv.file_name());
}

}  // namespace

Result<RigidPropsTruth> ReadRigidPropsTruth(const std::filesystem::path& csv) {
  MOCAP_ASSIGN_OR_RETURN(CsvReader reader, CsvReader::Open(csv));
  return ReadTruthRows(std::move(reader));
}

Result<RigidPropsTruth> ParseRigidPropsTruth(std::string text, std::string file_name) {
  MOCAP_ASSIGN_OR_RETURN(CsvReader reader,
                         CsvReader::FromText(std::move(text), std::move(file_name)));
  return ReadTruthRows(std::move(reader));
}

RigidPropsTruth ResampleRigidPropsTruth(const RigidPropsTruth& truth, double rate_hz,
                                        double first_time_s) {
  MOCAP_CHECK(rate_hz > 0.0 && truth.num_samples >= 1,
              "ResampleRigidPropsTruth: empty truth or rate <= 0");
  RigidPropsTruth out;
  out.props = truth.props;
  out.sample_rate_hz = rate_hz;
  out.first_time_s = first_time_s;
  const double end_s =
      truth.first_time_s +
      (truth.num_samples > 1 ? (truth.num_samples - 1) / truth.sample_rate_hz : 0.0);
  out.num_samples =
      std::max(1, static_cast<int>(std::floor((end_s - first_time_s) * rate_hz + 1e-9)) + 1);
  out.world_from_prop.reserve(static_cast<std::size_t>(out.num_samples) * truth.props.size());
  for (int s = 0; s < out.num_samples; ++s) {
    for (int p = 0; p < truth.num_props(); ++p)
      out.world_from_prop.push_back(truth.PoseAt(first_time_s + s / rate_hz, p));
  }
  return out;
}

}  // namespace mocap::simulators
