#include "mocap/reconstruct/tracker.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <random>
#include <set>
#include <vector>

#include "mocap/testing/allocation_counter.h"
#include "mocap/testing/performer_scene.h"

namespace mocap::reconstruct {
namespace {

testing::PerformerScene MakeScene(double start_s, double seconds, bool free_running = false,
                                  std::uint32_t seed = 1) {
  testing::PerformerSceneOptions options;
  options.start_s = start_s;
  options.seconds = seconds;
  options.noise_px = 0.1;
  options.free_running = free_running;
  options.seed = seed;
  auto scene = testing::MakePerformerScene(options);
  EXPECT_TRUE(scene.ok()) << scene.status();
  return std::move(scene).value();
}

MarkerTracker MakeTracker(const calib::Rig& rig, const TrackerOptions& options = {}) {
  auto tracker = MarkerTracker::Create(rig, options);
  EXPECT_TRUE(tracker.ok()) << tracker.status();
  return std::move(tracker).value();
}

// Removes marker `m`'s blob from the views of frame `f`, all but the first
// `keep` that see it.
void HideMarker(testing::PerformerScene& scene, std::size_t f, int m, int keep) {
  calib::BlobFrame& frame = scene.frames[f];
  int kept = 0;
  for (std::size_t v = 0; v < frame.views.size(); ++v) {
    std::vector<int>& markers = scene.blob_marker[f][v];
    for (std::size_t b = 0; b < markers.size(); ++b) {
      if (markers[b] != m) continue;
      if (kept++ < keep) break;
      markers.erase(markers.begin() + static_cast<std::ptrdiff_t>(b));
      frame.views[v].blobs_px.erase(frame.views[v].blobs_px.begin() +
                                    static_cast<std::ptrdiff_t>(b));
      --scene.cameras_seeing[f][static_cast<std::size_t>(m)];
      break;
    }
  }
}

// What a run over a scene gives, judged against the truth: each point is
// matched to the nearest true marker of its frame.
struct RunFigures {
  std::int64_t frames = 0;
  std::int64_t seen_by_two = 0;    // marker samples with >= 2 cameras
  std::int64_t reconstructed = 0;  // of those, with a measured point
  std::int64_t measured_points = 0;
  std::int64_t single_ray_points = 0;
  // Measured points more than 10 mm from every marker: not a marker (the
  // performer's markers are several centimetres apart; an error this large
  // is a wrong grouping of rays, never noise).
  std::int64_t ghosts = 0;
  std::int64_t over_5mm = 0;          // measured points 5 to 10 mm off (noise tails)
  std::int64_t duplicates = 0;        // two points on one marker in a frame
  std::int64_t switched_tracks = 0;   // tracks whose points lie on several markers
  std::int64_t far_single_ray = 0;    // single-ray points more than 20 mm off
  std::int64_t tracks = 0;            // tracks started (first points seen)
  std::int64_t necessary_tracks = 0;  // see TrackScene
  std::int64_t ids_not_increasing = 0;
  double sum2_m2 = 0.0;  // measured points' squared 3-D error
  double single_sum2_m2 = 0.0;
  double velocity_sum2 = 0.0;  // (m/s)^2, against the truth's central difference
  std::int64_t velocity_samples = 0;
  double seconds_per_frame = 0.0;

  double rate() const {
    return static_cast<double>(reconstructed) / static_cast<double>(seen_by_two);
  }
  double rms_mm() const { return 1e3 * std::sqrt(sum2_m2 / static_cast<double>(measured_points)); }
  double velocity_rms() const {
    return std::sqrt(velocity_sum2 / static_cast<double>(velocity_samples));
  }
};

RunFigures TrackScene(const testing::PerformerScene& scene, MarkerTracker& tracker) {
  RunFigures figures;
  const int num_markers = scene.truth.num_markers();
  std::vector<TrackedPoint> points;
  std::map<std::int64_t, std::set<int>> markers_of_track;
  std::int64_t last_new_id = -1;
  double busy_s = 0.0;
  for (std::size_t f = 0; f < scene.frames.size(); ++f) {
    const auto start = std::chrono::steady_clock::now();
    tracker.Process(scene.frames[f], scene.times_s[f], points);
    busy_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    ++figures.frames;
    const int row = static_cast<int>(f);
    std::vector<int> points_on(static_cast<std::size_t>(num_markers), 0);
    for (const TrackedPoint& p : points) {
      if (p.new_track) {
        ++figures.tracks;
        if (p.track_id <= last_new_id) ++figures.ids_not_increasing;
        last_new_id = p.track_id;
      }
      int nearest = -1;
      double nearest2 = std::numeric_limits<double>::infinity();
      for (int m = 0; m < num_markers; ++m) {
        const double d2 = (scene.truth.At(row, m) - p.position_in_world_m).squaredNorm();
        if (d2 < nearest2) {
          nearest2 = d2;
          nearest = m;
        }
      }
      if (p.source == SampleSource::kSingleRay) {
        EXPECT_EQ(p.ray_count, 1);
        EXPECT_EQ(p.residual_m, 0.0);
        ++figures.single_ray_points;
        figures.single_sum2_m2 += nearest2;
        if (nearest2 > 0.02 * 0.02) ++figures.far_single_ray;
        markers_of_track[p.track_id].insert(nearest);
        continue;
      }
      EXPECT_GE(p.ray_count, 2);
      ++figures.measured_points;
      if (nearest2 > 0.010 * 0.010) {
        ++figures.ghosts;
        continue;
      }
      if (nearest2 > 0.005 * 0.005) ++figures.over_5mm;
      figures.sum2_m2 += nearest2;
      markers_of_track[p.track_id].insert(nearest);
      if (points_on[static_cast<std::size_t>(nearest)]++ == 1) ++figures.duplicates;
      if (f > 0 && f + 1 < scene.frames.size() && !p.new_track) {
        const Eigen::Vector3d truth_velocity =
            (scene.truth.At(row + 1, nearest) - scene.truth.At(row - 1, nearest)) /
            (scene.times_s[f + 1] - scene.times_s[f - 1]);
        figures.velocity_sum2 += (p.velocity_m_per_s - truth_velocity).squaredNorm();
        ++figures.velocity_samples;
      }
    }
    for (int m = 0; m < num_markers; ++m) {
      if (scene.cameras_seeing[f][static_cast<std::size_t>(m)] < 2) continue;
      ++figures.seen_by_two;
      if (points_on[static_cast<std::size_t>(m)] > 0) ++figures.reconstructed;
    }
  }
  // Tracks a perfect tracker would need: a marker's track must end when no
  // camera sees it, or one camera for longer than single-ray continuation
  // lasts; each stretch seen by two cameras after such a gap starts one.
  const int max_single = TrackerOptions{}.max_single_ray_frames;
  for (int m = 0; m < num_markers; ++m) {
    bool in_track = false;
    int under_two = 0;
    for (std::size_t f = 0; f < scene.frames.size(); ++f) {
      const int seeing = scene.cameras_seeing[f][static_cast<std::size_t>(m)];
      if (seeing >= 2) {
        if (!in_track) ++figures.necessary_tracks;
        in_track = true;
        under_two = 0;
      } else if (seeing == 0 || ++under_two > max_single) {
        in_track = false;
      }
    }
  }
  for (const auto& [id, markers] : markers_of_track) {
    if (markers.size() > 1) ++figures.switched_tracks;
  }
  figures.seconds_per_frame = busy_s / static_cast<double>(figures.frames);
  return figures;
}

void Print(const char* what, const RunFigures& f) {
  std::printf(
      "  %s: %lld frames, RMS %.3f mm, reconstructed %.3f%% of %lld samples seen twice, "
      "%lld ghosts, %lld points 5-10 mm off, %lld duplicates, %lld tracks (%lld necessary), "
      "%lld switched, %lld single-ray points (RMS %.1f mm), velocity RMS %.3f m/s, "
      "%.0f us per frame\n",
      what, static_cast<long long>(f.frames), f.rms_mm(), 100.0 * f.rate(),
      static_cast<long long>(f.seen_by_two), static_cast<long long>(f.ghosts),
      static_cast<long long>(f.over_5mm), static_cast<long long>(f.duplicates),
      static_cast<long long>(f.tracks), static_cast<long long>(f.necessary_tracks),
      static_cast<long long>(f.switched_tracks), static_cast<long long>(f.single_ray_points),
      f.single_ray_points > 0
          ? 1e3 * std::sqrt(f.single_sum2_m2 / static_cast<double>(f.single_ray_points))
          : 0.0,
      f.velocity_rms(), 1e6 * f.seconds_per_frame);
}

// The figures every hardware-synchronised run must meet.
void ExpectGoodRun(const RunFigures& f) {
  EXPECT_EQ(f.ghosts, 0);
  EXPECT_EQ(f.duplicates, 0);
  EXPECT_EQ(f.switched_tracks, 0);
  EXPECT_EQ(f.far_single_ray, 0);
  EXPECT_EQ(f.ids_not_increasing, 0);
  EXPECT_GE(f.rate(), 0.995);
  // Six cameras 4.5 m out with f = 600-750 px: 0.1 px is ~0.5 mm across a
  // ray per camera, so the raw points' RMS is ~0.8 mm (the downstream
  // low-pass filter takes it under 0.5 mm).
  EXPECT_LT(f.rms_mm(), 1.0);
  EXPECT_LE(f.tracks, f.necessary_tracks + 2);
  EXPECT_LT(f.velocity_rms(), 0.2);
}

TEST(TrackerOptionsTest, ValidationNamesTheField) {
  EXPECT_TRUE(ValidateTrackerOptions({}).ok());
  TrackerOptions o;
  o.prediction_gate_m = -1.0;
  EXPECT_NE(ValidateTrackerOptions(o).message().find("prediction_gate_m"), std::string::npos);
  o = {};
  o.prediction_gate_m = std::numeric_limits<double>::infinity();
  EXPECT_NE(ValidateTrackerOptions(o).message().find("prediction_gate_m"), std::string::npos);
  o = {};
  o.max_single_ray_frames = -1;
  EXPECT_NE(ValidateTrackerOptions(o).message().find("max_single_ray_frames"), std::string::npos);
  o = {};
  o.max_speed_m_per_s = 0.0;
  EXPECT_NE(ValidateTrackerOptions(o).message().find("max_speed_m_per_s"), std::string::npos);
  o = {};
  o.triangulation.min_rays = 0;
  EXPECT_NE(ValidateTrackerOptions(o).message().find("min_rays"), std::string::npos);
  EXPECT_FALSE(MarkerTracker::Create(calib::Rig{}, {}).ok());
  const testing::PerformerScene scene = MakeScene(0.0, 0.05);
  EXPECT_FALSE(MarkerTracker::Create(scene.rig, o).ok());
}

// Arm swing, the fastest stretch of the routine (hands up to 7 m/s).
TEST(TrackerTest, ArmSwing) {
  const testing::PerformerScene scene = MakeScene(0.0, 2.0);
  MarkerTracker tracker = MakeTracker(scene.rig);
  const RunFigures f = TrackScene(scene, tracker);
  Print("arm swing, hardware sync", f);
  ExpectGoodRun(f);
  const TrackerStats& stats = tracker.stats();
  EXPECT_EQ(stats.frames, f.frames);
  EXPECT_EQ(stats.tracks_started, f.tracks);
  EXPECT_EQ(stats.points, f.measured_points + f.single_ray_points);
  EXPECT_EQ(stats.single_ray_points, f.single_ray_points);
  EXPECT_GT(stats.rays, 0);
  EXPECT_LT(stats.rays_unused, stats.rays / 10);
  EXPECT_LE(stats.tracks_ended, stats.tracks_started);
  EXPECT_EQ(stats.blobs_not_undistorted, 0);
}

TEST(TrackerTest, JumpingJacks) {
  const testing::PerformerScene scene = MakeScene(49.0, 2.0);
  MarkerTracker tracker = MakeTracker(scene.rig);
  const RunFigures f = TrackScene(scene, tracker);
  Print("jumping jacks, hardware sync", f);
  ExpectGoodRun(f);
}

// Free-running cameras expose up to a couple of milliseconds apart: at
// metres per second the rays of one marker miss each other by millimetres
// unless moved by the track's velocity.
TEST(TrackerTest, FreeRunningVelocityCompensation) {
  const testing::PerformerScene scene = MakeScene(49.0, 2.0, /*free_running=*/true, /*seed=*/3);
  MarkerTracker with = MakeTracker(scene.rig);
  TrackerOptions off;
  off.compensate_time_offsets = false;
  MarkerTracker without = MakeTracker(scene.rig, off);
  const RunFigures on_figures = TrackScene(scene, with);
  const RunFigures off_figures = TrackScene(scene, without);
  Print("jumping jacks, free-running, compensated", on_figures);
  Print("jumping jacks, free-running, not compensated", off_figures);
  EXPECT_EQ(on_figures.ghosts, 0);
  EXPECT_EQ(on_figures.switched_tracks, 0);
  EXPECT_GE(on_figures.rate(), 0.995);
  EXPECT_LT(on_figures.rms_mm(), 1.0);
  EXPECT_LT(on_figures.rms_mm(), 0.9 * off_figures.rms_mm());
}

// Frame sets that lack cameras (10% of views lost) leave rays whose partner
// is missing; the ghost rules and two-ray confirmation must hold.
// Drops one view in ten (a camera's frame lost from its set), keeping the
// scene's visibility truth in step.
void LoseViews(testing::PerformerScene& scene) {
  std::mt19937 rng(5);
  for (std::size_t f = 0; f < scene.frames.size(); ++f) {
    auto& views = scene.frames[f].views;
    for (std::size_t v = views.size(); v-- > 0;) {
      if (rng() % 10 != 0) continue;
      for (int m : scene.blob_marker[f][v]) --scene.cameras_seeing[f][static_cast<std::size_t>(m)];
      views.erase(views.begin() + static_cast<std::ptrdiff_t>(v));
      scene.blob_marker[f].erase(scene.blob_marker[f].begin() + static_cast<std::ptrdiff_t>(v));
    }
  }
}

TEST(TrackerTest, LostViewsMakeNoGhosts) {
  testing::PerformerScene scene = MakeScene(4.0, 4.0);
  LoseViews(scene);
  MarkerTracker tracker = MakeTracker(scene.rig);
  const RunFigures f = TrackScene(scene, tracker);
  Print("4 s, 10% of views lost", f);
  EXPECT_EQ(f.ghosts, 0);
  EXPECT_EQ(f.duplicates, 0);
  EXPECT_EQ(f.switched_tracks, 0);
  EXPECT_EQ(f.far_single_ray, 0);
  EXPECT_GE(f.rate(), 0.99);
  EXPECT_LE(f.tracks, f.necessary_tracks + f.necessary_tracks / 10);
}

// A marker seen by one camera for a few frames keeps its track from that
// ray; seen by one for longer than max_single_ray_frames, its track ends.
TEST(TrackerTest, SingleRayContinuation) {
  testing::PerformerScene scene = MakeScene(0.0, 1.0);
  // A marker every camera sees through frames 40 to 80.
  int marker = -1;
  for (int m = 0; m < scene.truth.num_markers() && marker < 0; ++m) {
    bool all = true;
    for (std::size_t f = 0; f < 80 && all; ++f)
      all = scene.cameras_seeing[f][static_cast<std::size_t>(m)] >= 4;
    if (all) marker = m;
  }
  ASSERT_GE(marker, 0);
  const int max_single = TrackerOptions{}.max_single_ray_frames;
  for (std::size_t f = 40; f < 40 + static_cast<std::size_t>(max_single) - 1; ++f) {
    HideMarker(scene, f, marker, 1);
  }
  for (std::size_t f = 60; f < 60 + static_cast<std::size_t>(max_single) + 4; ++f) {
    HideMarker(scene, f, marker, 1);
  }
  MarkerTracker tracker = MakeTracker(scene.rig);
  std::vector<TrackedPoint> points;
  std::vector<std::int64_t> id_at(scene.frames.size(), -1);
  std::vector<SampleSource> source_at(scene.frames.size(), SampleSource::kMissing);
  for (std::size_t f = 0; f < scene.frames.size(); ++f) {
    tracker.Process(scene.frames[f], scene.times_s[f], points);
    const Eigen::Vector3d truth = scene.truth.At(static_cast<int>(f), marker);
    for (const TrackedPoint& p : points) {
      if ((p.position_in_world_m - truth).norm() < 0.015) {
        id_at[f] = p.track_id;
        source_at[f] = p.source;
      }
    }
  }
  // The short gap: one track throughout, single-ray points in the gap.
  for (std::size_t f = 30; f < 55; ++f) EXPECT_EQ(id_at[f], id_at[30]) << "frame " << f;
  for (std::size_t f = 40; f < 40 + static_cast<std::size_t>(max_single) - 1; ++f) {
    EXPECT_EQ(source_at[f], SampleSource::kSingleRay) << "frame " << f;
  }
  EXPECT_EQ(source_at[39], SampleSource::kMeasured);
  EXPECT_EQ(source_at[50], SampleSource::kMeasured);
  // The long gap: single-ray points for max_single frames, then nothing,
  // then a new track once two cameras see the marker again.
  for (std::size_t f = 60; f < 60 + static_cast<std::size_t>(max_single); ++f) {
    EXPECT_EQ(source_at[f], SampleSource::kSingleRay) << "frame " << f;
    EXPECT_EQ(id_at[f], id_at[30]) << "frame " << f;
  }
  EXPECT_EQ(id_at[60 + static_cast<std::size_t>(max_single)], -1);
  const std::size_t back = 60 + static_cast<std::size_t>(max_single) + 4;
  EXPECT_GT(id_at[back], id_at[30]);
  EXPECT_EQ(source_at[back], SampleSource::kMeasured);
}

TEST(TrackerTest, TracksEndWithoutRaysAndIdsStayUnique) {
  const testing::PerformerScene scene = MakeScene(0.0, 0.3);
  MarkerTracker tracker = MakeTracker(scene.rig);
  std::vector<TrackedPoint> points;
  std::set<std::int64_t> ids;
  for (std::size_t f = 0; f < 20; ++f) tracker.Process(scene.frames[f], scene.times_s[f], points);
  for (const TrackedPoint& p : points) ids.insert(p.track_id);
  EXPECT_EQ(ids.size(), points.size());
  const std::int64_t started = tracker.stats().tracks_started;
  // An empty frame set ends every track.
  tracker.Process(calib::BlobFrame{}, scene.times_s[20], points);
  EXPECT_TRUE(points.empty());
  EXPECT_EQ(tracker.stats().tracks_ended, started);
  // A frame set with no instant is taken as one where nothing was seen.
  tracker.Process(scene.frames[21], std::nan(""), points);
  EXPECT_TRUE(points.empty());
  // Tracking restarts with new ids.
  tracker.Process(scene.frames[22], scene.times_s[22], points);
  ASSERT_FALSE(points.empty());
  for (const TrackedPoint& p : points) {
    EXPECT_TRUE(p.new_track);
    EXPECT_GE(p.track_id, started);
    EXPECT_EQ(p.velocity_m_per_s, Eigen::Vector3d::Zero());
  }
  // Time running backwards or frames of cameras not in the rig: no crash.
  calib::BlobFrame foreign = scene.frames[23];
  for (calib::CameraBlobs& view : foreign.views) view.camera += 10;
  tracker.Process(foreign, scene.times_s[23], points);
  EXPECT_TRUE(points.empty());
  tracker.Process(scene.frames[24], scene.times_s[10], points);
}

// The whole 58 s routine, hardware sync and free-running, all views and
// 10% lost: the figures quoted for the tracker. About 10 s, so not run by
// default (--gtest_also_run_disabled_tests).
TEST(TrackerTest, DISABLED_WholeRoutine) {
  for (const bool free_running : {false, true}) {
    testing::PerformerScene scene = MakeScene(0.0, 58.0, free_running, 3);
    MarkerTracker tracker = MakeTracker(scene.rig);
    const RunFigures all = TrackScene(scene, tracker);
    Print(free_running ? "whole routine, free-running" : "whole routine, hardware sync", all);
    LoseViews(scene);
    MarkerTracker lossy = MakeTracker(scene.rig);
    const RunFigures lost = TrackScene(scene, lossy);
    Print(free_running ? "whole routine, free-running, 10% of views lost"
                       : "whole routine, hardware sync, 10% of views lost",
          lost);
    EXPECT_EQ(all.ghosts, 0);
    EXPECT_EQ(lost.ghosts, 0);
  }
}

TEST(TrackerTest, NoAllocationInSteadyState) {
  if (!testing::AllocationCountingAvailable())
    GTEST_SKIP() << "allocations are not counted under sanitizers";
  const testing::PerformerScene scene = MakeScene(0.0, 1.0);
  MarkerTracker tracker = MakeTracker(scene.rig);
  std::vector<TrackedPoint> points;
  // Warm up: buffers grow to the scene's size.
  for (std::size_t f = 0; f < 60; ++f) tracker.Process(scene.frames[f], scene.times_s[f], points);
  const testing::ScopedAllocationCounter allocations;
  for (std::size_t f = 60; f < scene.frames.size(); ++f) {
    tracker.Process(scene.frames[f], scene.times_s[f], points);
  }
  // Allowed: a buffer growing past its warm-up size once or twice.
  EXPECT_LE(allocations.count(), 4);
}

}  // namespace
}  // namespace mocap::reconstruct
