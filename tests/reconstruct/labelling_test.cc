#include "mocap/reconstruct/labelling.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <map>
#include <memory>
#include <random>
#include <set>
#include <tuple>

#include "mocap/testing/allocation_counter.h"
#include "mocap/testing/performer_scene.h"
#include "mocap/testing/validation.h"

namespace mocap::reconstruct {
namespace {

using mocap::testing::PerformerScene;

// Scenes are costly to simulate (from the routine's start): one 4 s scene
// per stretch, shared; streams take the frames they need.
const PerformerScene& Scene(double start_s) {
  return mocap::testing::SharedPerformerScene(start_s, 4.0);
}

// A tracker's output built from the scene's truth (the tracker itself is
// not under test): a marker is tracked while at least two cameras see it,
// with a new track id after every gap.
struct StreamOptions {
  int frames = -1;          // of the scene's (-1: all)
  double noise_m = 0.0003;  // per axis
  int forced_breaks = 0;    // extra track breaks (new id, no gap) at random frames
  int swaps = 0;            // tracks of two nearby markers exchange their markers
  int spurious = 0;         // points far from the body, each a short track
  // Frames [dropout_start, dropout_start + dropout_frames) see no markers.
  int dropout_start = -1;
  int dropout_frames = 0;
  // Markers (names) lost together for lost_frames frames from lost_start.
  std::vector<std::string> lost;
  int lost_start = -1;
  int lost_frames = 0;
  std::uint32_t seed = 7;
};

struct Swap {
  int frame;
  int a, b;                       // markers
  std::int64_t track_a, track_b;  // the tracks: after the swap, track_a shows b
};

struct Stream {
  MarkerSet set;
  std::vector<std::vector<TrackedPoint>> frames;
  std::vector<std::vector<int>> truth;  // per point: the true marker, -1 spurious
  std::vector<Swap> swaps;
};

Stream MakeStream(const PerformerScene& scene, const StreamOptions& o) {
  Stream stream;
  stream.set = scene.marker_set;
  const int n = scene.marker_set.num_markers();
  const int frames =
      o.frames < 0 ? scene.truth.num_frames : std::min(o.frames, scene.truth.num_frames);
  std::mt19937 rng(o.seed);
  std::normal_distribution<double> noise(0.0, o.noise_m);
  std::uniform_int_distribution<int> pick_frame(0, frames - 1);
  std::uniform_int_distribution<int> pick_marker(0, n - 1);
  const auto seen = [&](int f, int m) {
    if (f >= o.dropout_start && f < o.dropout_start + o.dropout_frames) return false;
    if (f >= o.lost_start && f < o.lost_start + o.lost_frames &&
        std::find(o.lost.begin(), o.lost.end(), scene.marker_set.markers[m].name) != o.lost.end()) {
      return false;
    }
    return scene.cameras_seeing[f][m] >= 2;
  };
  std::set<std::pair<int, int>> breaks;
  for (int i = 0; i < o.forced_breaks; ++i) breaks.insert({pick_frame(rng), pick_marker(rng)});
  // Swaps where two markers of different segments pass closest (as a
  // tracker swaps markers that come close), a second apart at least.
  std::map<int, std::pair<int, int>> swap_at;
  if (o.swaps > 0) {
    std::vector<std::tuple<double, int, int, int>> close;  // distance, frame, a, b
    for (int f = 60; f < frames - 60; f += 2) {
      for (int a = 0; a < n; ++a) {
        for (int b = a + 1; b < n; ++b) {
          if (scene.marker_set.markers[a].segment == scene.marker_set.markers[b].segment) continue;
          if (!seen(f - 1, a) || !seen(f - 1, b) || !seen(f, a) || !seen(f, b)) continue;
          close.emplace_back((scene.truth.At(f, a) - scene.truth.At(f, b)).norm(), f, a, b);
        }
      }
    }
    std::sort(close.begin(), close.end());
    for (const auto& [d, f, a, b] : close) {
      if (static_cast<int>(swap_at.size()) >= o.swaps) break;
      bool apart = true;  // in time, and another pair
      for (const auto& [g, ab] : swap_at) {
        apart = apart && std::abs(g - f) > 120 && ab != std::make_pair(a, b);
      }
      if (apart) swap_at[f] = {a, b};
    }
  }
  struct Spurious {
    int start, end;
    Eigen::Vector3d p;
    std::int64_t id;
  };
  std::vector<Spurious> spurious;
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  for (int i = 0; i < o.spurious; ++i) {
    const int start = pick_frame(rng);
    // A reflection 2.5 m out from the volume centre (the performer stays
    // within a metre of it), lasting a quarter to half a second.
    const double angle = 3.14159 * uni(rng);
    spurious.push_back(
        {start, std::min(frames, start + 30 + (start % 30)),
         Eigen::Vector3d(2.5 * std::cos(angle), 2.5 * std::sin(angle), 1.0 + uni(rng)), -1});
  }
  std::vector<std::int64_t> track(static_cast<std::size_t>(n), -1);
  std::int64_t next_id = 0;
  for (int f = 0; f < frames; ++f) {
    if (auto it = swap_at.find(f); it != swap_at.end()) {
      const auto [a, b] = it->second;
      if (track[a] >= 0 && track[b] >= 0) {
        stream.swaps.push_back({f, a, b, track[a], track[b]});
        std::swap(track[a], track[b]);
      }
    }
    std::vector<TrackedPoint> points;
    std::vector<int> truth;
    for (int m = 0; m < n; ++m) {
      if (!seen(f, m)) {
        track[m] = -1;
        continue;
      }
      const bool fresh = track[m] < 0 || breaks.count({f, m}) > 0;
      if (fresh) track[m] = next_id++;
      TrackedPoint p;
      p.track_id = track[m];
      p.position_in_world_m =
          scene.truth.At(f, m) + Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
      p.ray_count = scene.cameras_seeing[f][m];
      p.new_track = fresh;
      points.push_back(p);
      truth.push_back(m);
    }
    for (Spurious& s : spurious) {
      if (f < s.start || f >= s.end) continue;
      TrackedPoint p;
      p.new_track = s.id < 0;
      if (s.id < 0) s.id = next_id++;
      p.track_id = s.id;
      p.position_in_world_m = s.p + Eigen::Vector3d(0.0, 0.0, 0.001 * (f - s.start));
      points.push_back(p);
      truth.push_back(-1);
    }
    // The tracker's output order is its own.
    std::vector<std::size_t> order(points.size());
    for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
    std::shuffle(order.begin(), order.end(), rng);
    std::vector<TrackedPoint> shuffled;
    std::vector<int> shuffled_truth;
    for (const std::size_t i : order) {
      shuffled.push_back(points[i]);
      shuffled_truth.push_back(truth[i]);
    }
    stream.frames.push_back(std::move(shuffled));
    stream.truth.push_back(std::move(shuffled_truth));
  }
  return stream;
}

struct Score {
  std::int64_t initial_frame = -1;
  std::int64_t points = 0;  // marker points after the initial labelling
  std::int64_t correct = 0;
  std::int64_t wrong = 0;  // over the whole stream
  std::int64_t spurious_labelled = 0;
  std::int64_t duplicate_labels = 0;  // a label on two points of one frame
  // With each track's final label (TrackLabel) given to its unlabelled
  // points where free, as offline reconstruction does.
  std::int64_t correct_offline = 0;
  // The same, leaving out the points of tracks involved in injected swaps.
  std::int64_t points_unswapped = 0;
  std::int64_t correct_offline_unswapped = 0;
  double mean_update_ms = 0.0;
  double initial_ms = 0.0;               // the Update that did the first labelling
  std::vector<std::vector<int>> labels;  // per frame and point
  LabellingStats stats;
  std::map<std::int64_t, int> swapped_track_label;  // TrackLabel of swapped tracks

  double Online() const { return static_cast<double>(correct) / std::max<std::int64_t>(1, points); }
  double Offline() const {
    return static_cast<double>(correct_offline) / std::max<std::int64_t>(1, points);
  }
  double OfflineUnswapped() const {
    return static_cast<double>(correct_offline_unswapped) /
           std::max<std::int64_t>(1, points_unswapped);
  }
};

Score Label(const Stream& stream, const LabellingOptions& options = {}) {
  auto labeller = Labeller::Create(stream.set, options);
  EXPECT_TRUE(labeller.ok()) << labeller.status();
  Score score;
  std::vector<int> labels;
  double total_ms = 0.0;
  int timed = 0;
  for (std::size_t f = 0; f < stream.frames.size(); ++f) {
    const auto t0 = std::chrono::steady_clock::now();
    labeller->Update(static_cast<std::int64_t>(f), stream.frames[f], labels);
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    EXPECT_EQ(labels.size(), stream.frames[f].size());
    const std::int64_t initial = labeller->stats().initial_labelling_frame;
    const bool after = initial >= 0 && static_cast<std::int64_t>(f) > initial;
    if (initial == static_cast<std::int64_t>(f)) score.initial_ms = ms;
    if (after) {
      total_ms += ms;
      ++timed;
    }
    std::set<int> used;
    for (std::size_t p = 0; p < labels.size(); ++p) {
      if (labels[p] >= 0 && !used.insert(labels[p]).second) ++score.duplicate_labels;
      const int truth = stream.truth[f][p];
      if (truth < 0) {
        score.spurious_labelled += labels[p] >= 0;
        continue;
      }
      if (labels[p] >= 0 && labels[p] != truth) {
        ++score.wrong;
        ADD_FAILURE() << "frame " << f << ": " << stream.set.markers[truth].name << " labelled "
                      << stream.set.markers[labels[p]].name;
      }
      if (!after) continue;
      ++score.points;
      score.correct += labels[p] == truth;
    }
    score.labels.push_back(labels);
  }
  score.initial_frame = labeller->stats().initial_labelling_frame;
  score.mean_update_ms = timed > 0 ? total_ms / timed : 0.0;
  score.stats = labeller->stats();
  std::set<std::int64_t> swapped;
  for (const Swap& s : stream.swaps) swapped.insert({s.track_a, s.track_b});
  for (const std::int64_t track : swapped)
    score.swapped_track_label[track] = labeller->TrackLabel(track);
  for (std::size_t f = 0; f < stream.frames.size(); ++f) {
    if (score.initial_frame < 0 || static_cast<std::int64_t>(f) <= score.initial_frame) continue;
    std::set<int> used(score.labels[f].begin(), score.labels[f].end());
    for (std::size_t p = 0; p < stream.frames[f].size(); ++p) {
      const int truth = stream.truth[f][p];
      int label = score.labels[f][p];
      if (label < 0) {
        const int later = labeller->TrackLabel(stream.frames[f][p].track_id);
        if (later >= 0 && used.insert(later).second) label = later;
      }
      if (truth >= 0 && label >= 0 && label != truth) {
        ADD_FAILURE() << "offline, frame " << f << ": " << stream.set.markers[truth].name
                      << " labelled " << stream.set.markers[label].name;
      }
      if (truth < 0) continue;
      score.correct_offline += label == truth;
      if (swapped.count(stream.frames[f][p].track_id) == 0) {
        ++score.points_unswapped;
        score.correct_offline_unswapped += label == truth;
      }
    }
  }
  return score;
}

void Report(const std::string& what, const Score& s) {
  std::printf(
      "[ figures  ] %s: first labelling at frame %lld (%.1f ms); after it %lld marker points, "
      "labelled correctly %.3f%% online, %.3f%% offline (%.3f%% outside swapped tracks); %lld "
      "wrong; %lld labels given, %lld withdrawn; Update mean %.4f ms\n",
      what.c_str(), static_cast<long long>(s.initial_frame), s.initial_ms,
      static_cast<long long>(s.points), 100.0 * s.Online(), 100.0 * s.Offline(),
      100.0 * s.OfflineUnswapped(), static_cast<long long>(s.wrong),
      static_cast<long long>(s.stats.labels_given),
      static_cast<long long>(s.stats.labels_withdrawn), s.mean_update_ms);
}

// The true marker of `track` at frame f, -1 if not in the frame.
int TrueMarker(const Stream& stream, std::size_t f, std::int64_t track, int* label_out,
               const Score& score) {
  for (std::size_t p = 0; p < stream.frames[f].size(); ++p) {
    if (stream.frames[f][p].track_id == track) {
      *label_out = score.labels[f][p];
      return stream.truth[f][p];
    }
  }
  return -1;
}

TEST(Labelling, OptionsAreValidated) {
  using Spoil = testing::SpoiledField<LabellingOptions>;
  testing::ExpectErrorsNameFields(
      LabellingOptions{}, ValidateLabellingOptions,
      {
          Spoil{"rigid_tolerance_m", [](LabellingOptions& o) { o.rigid_tolerance_m = 0.0; }},
          Spoil{"rigid_tolerance_m",
                [](LabellingOptions& o) {
                  o.rigid_tolerance_m = std::numeric_limits<double>::infinity();
                }},
          Spoil{"joint_tolerance_m", [](LabellingOptions& o) { o.joint_tolerance_m = -0.001; }},
          Spoil{"start_fraction", [](LabellingOptions& o) { o.start_fraction = 1.5; }},
          Spoil{"start_fraction", [](LabellingOptions& o) { o.start_fraction = 0.0; }},
          Spoil{"confirm_frames", [](LabellingOptions& o) { o.confirm_frames = 0; }},
          Spoil{"unlabel_after_frames", [](LabellingOptions& o) { o.unlabel_after_frames = 0; }},
      });
  LabellingOptions o;
  o.rigid_tolerance_m = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(Labeller::Create(Scene(2.0).marker_set, o).ok());
  MarkerSet empty = Scene(2.0).marker_set;
  empty.markers.clear();
  EXPECT_FALSE(Labeller::Create(empty, {}).ok());
}

// Stretches of the routine, each starting in motion (arm swing, arm circles,
// jumping jacks) or standing (0 s), with noise, track breaks, swaps and
// spurious points.
class LabellingStretch : public ::testing::TestWithParam<double> {};

TEST_P(LabellingStretch, LabelsAlmostEverythingAndNeverWrongly) {
  const double start_s = GetParam();
  StreamOptions options;
  options.forced_breaks = 20;
  options.swaps = 2;
  options.spurious = 4;
  const Stream stream = MakeStream(Scene(start_s), options);
  const Score score = Label(stream);
  Report("start " + std::to_string(static_cast<int>(start_s)) + " s", score);
  // Labelled from the first window (31 frames) on, moving or not.
  EXPECT_GE(score.initial_frame, 0);
  EXPECT_LE(score.initial_frame, 60);
  EXPECT_EQ(score.wrong, 0);
  EXPECT_EQ(score.spurious_labelled, 0);
  EXPECT_EQ(score.duplicate_labels, 0);
  // Online, a new track waits confirm_frames - 1 frames for its label; a
  // doubted one until confirmed.
  EXPECT_GE(score.Online(), 0.99);
  // Offline (labels carried back along their tracks): all but the points
  // of tracks only a frame or two long, and the tracks that swapped.
  EXPECT_GE(score.Offline(), 0.998);
  EXPECT_GE(score.OfflineUnswapped(), 0.999);
  // Each swap: both tracks lose their labels (at once: no wrong label in
  // between, checked above), a track still there 30 frames on has its new
  // marker's label, and neither track's label is handed back offline (each
  // carried two markers).
  ASSERT_EQ(static_cast<int>(stream.swaps.size()), options.swaps);
  EXPECT_GE(score.stats.labels_withdrawn, options.swaps);
  for (const Swap& s : stream.swaps) {
    SCOPED_TRACE("swap of " + stream.set.markers[s.a].name + " and " +
                 stream.set.markers[s.b].name + " at frame " + std::to_string(s.frame));
    for (const std::int64_t track : {s.track_a, s.track_b}) {
      const std::size_t later = static_cast<std::size_t>(s.frame + 30);
      int label = -1;
      const int truth =
          later < stream.frames.size() ? TrueMarker(stream, later, track, &label, score) : -1;
      if (truth >= 0) {
        EXPECT_EQ(label, truth) << "track " << track;
      }
      EXPECT_EQ(score.swapped_track_label.at(track), -1) << "track " << track;
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Routine, LabellingStretch, ::testing::Values(0.0, 2.0, 20.0, 46.0));

// Both forearms and hands lost together: the two forearm triplets are
// mirror images (same distances), so which is left comes from the joints.
TEST(Labelling, ForearmsBackTogetherKeepTheirSides) {
  StreamOptions options;
  options.lost = {"LFRM", "LWRA", "LWRB", "LFIN", "RFRM", "RWRA", "RWRB", "RFIN"};
  options.lost_start = 150;
  options.lost_frames = 12;
  options.frames = 240;
  const Stream stream = MakeStream(Scene(46.0), options);
  const Score score = Label(stream);
  Report("forearms lost in jumping jacks", score);
  EXPECT_EQ(score.wrong, 0);
  // Relabelled within a few frames of coming back.
  for (const std::string& name : options.lost) {
    const int m = stream.set.FindMarker(name);
    int back = -1, labelled = -1;
    for (std::size_t f = 162; f < stream.frames.size(); ++f) {
      for (std::size_t p = 0; p < stream.frames[f].size(); ++p) {
        if (stream.truth[f][p] != m) continue;
        if (back < 0) back = static_cast<int>(f);
        if (labelled < 0 && score.labels[f][p] == m) labelled = static_cast<int>(f);
      }
    }
    ASSERT_GE(back, 0) << name;
    EXPECT_GE(labelled, back) << name;
    EXPECT_LE(labelled - back, 10) << name;
  }
}

// Every camera blinded for a tenth of a second: all tracks end, no label
// survives, and the labelling starts again from the constraint search.
TEST(Labelling, RecoversFromLosingEveryTrack) {
  StreamOptions options;
  options.dropout_start = 100;
  options.dropout_frames = 12;
  options.frames = 240;
  const Stream stream = MakeStream(Scene(20.0), options);
  const Score score = Label(stream);
  EXPECT_EQ(score.wrong, 0);
  // A second after the dropout nearly every point is labelled again.
  std::int64_t points = 0, labelled = 0;
  for (std::size_t f = 112 + 60; f < stream.frames.size(); ++f) {
    for (std::size_t p = 0; p < stream.frames[f].size(); ++p) {
      ++points;
      labelled += score.labels[f][p] == stream.truth[f][p];
    }
  }
  EXPECT_GE(static_cast<double>(labelled) / points, 0.99);
}

// Many spurious points at once, far from the body and close together: none
// is labelled, and they do not keep the body from being labelled.
TEST(Labelling, SpuriousPointsAreNeverLabelled) {
  StreamOptions options;
  options.spurious = 40;
  options.frames = 240;
  const Stream stream = MakeStream(Scene(2.0), options);
  const Score score = Label(stream);
  EXPECT_EQ(score.spurious_labelled, 0);
  EXPECT_EQ(score.wrong, 0);
  EXPECT_GE(score.Online(), 0.99);
}

// Points without a position, a track twice in one frame, empty frames,
// ids far from the dense range: no crash, no wrong label, one label per
// point at most.
TEST(Labelling, OddInputIsSurvived) {
  StreamOptions options;
  options.frames = 120;
  Stream stream = MakeStream(Scene(2.0), options);
  std::mt19937 rng(3);
  for (std::size_t f = 0; f < stream.frames.size(); ++f) {
    auto& points = stream.frames[f];
    auto& truth = stream.truth[f];
    if (f % 50 == 7) {
      points.clear();
      truth.clear();
      continue;
    }
    for (TrackedPoint& p : points) p.track_id += 1'000'000'000'000LL;  // sparse ids
    if (f % 10 == 3 && !points.empty()) {
      points[rng() % points.size()].position_in_world_m.x() =
          std::numeric_limits<double>::quiet_NaN();
    }
    if (f % 13 == 5 && points.size() > 1) {
      TrackedPoint copy = points[0];
      copy.position_in_world_m.y() += 0.3;
      points.push_back(copy);
      truth.push_back(-1);  // the second copy of a track is not that marker
    }
  }
  auto labeller = Labeller::Create(stream.set, {});
  ASSERT_TRUE(labeller.ok());
  std::vector<int> labels;
  std::int64_t labelled = 0;
  for (std::size_t f = 0; f < stream.frames.size(); ++f) {
    labeller->Update(static_cast<std::int64_t>(f), stream.frames[f], labels);
    ASSERT_EQ(labels.size(), stream.frames[f].size());
    std::set<int> used;
    for (std::size_t p = 0; p < labels.size(); ++p) {
      if (labels[p] < 0) continue;
      ++labelled;
      EXPECT_TRUE(used.insert(labels[p]).second) << "frame " << f;
      EXPECT_TRUE(stream.frames[f][p].position_in_world_m.allFinite()) << "frame " << f;
      EXPECT_EQ(labels[p], stream.truth[f][p]) << "frame " << f;
    }
  }
  EXPECT_GT(labelled, 0);
}

TEST(Labelling, TrackLabelIsTheLabelLastHeld) {
  StreamOptions options;
  options.frames = 120;
  const Stream stream = MakeStream(Scene(2.0), options);
  auto labeller = Labeller::Create(stream.set, {});
  ASSERT_TRUE(labeller.ok());
  std::vector<int> labels;
  std::map<std::int64_t, int> last;
  for (std::size_t f = 0; f < stream.frames.size(); ++f) {
    labeller->Update(static_cast<std::int64_t>(f), stream.frames[f], labels);
    for (std::size_t p = 0; p < labels.size(); ++p) {
      if (labels[p] >= 0) last[stream.frames[f][p].track_id] = labels[p];
    }
  }
  ASSERT_FALSE(last.empty());
  for (const auto& [track, label] : last) EXPECT_EQ(labeller->TrackLabel(track), label);
  EXPECT_EQ(labeller->TrackLabel(1'000'000'000), -1);
  EXPECT_EQ(labeller->TrackLabel(-5), -1);
  EXPECT_EQ(labeller->stats().frames, static_cast<std::int64_t>(stream.frames.size()));
}

// After the first labelling, Update allocates nothing (tracks come and go)
// and takes a few tens of microseconds for 40 points.
TEST(Labelling, UpdateDoesNotAllocateInSteadyState) {
  StreamOptions options;
  options.forced_breaks = 10;
  options.spurious = 2;
  options.frames = 240;
  const Stream stream = MakeStream(Scene(46.0), options);
  auto labeller = Labeller::Create(stream.set, {});
  ASSERT_TRUE(labeller.ok());
  std::vector<int> labels;
  labels.reserve(256);
  std::size_t f = 0;
  for (; f < stream.frames.size() && labeller->stats().initial_labelling_frame < 0; ++f) {
    labeller->Update(static_cast<std::int64_t>(f), stream.frames[f], labels);
  }
  ASSERT_LT(f, stream.frames.size());
  double total_ms = 0.0;
  const std::size_t first = f;
  const mocap::testing::ScopedAllocationCounter allocations;
  for (; f < stream.frames.size(); ++f) {
    const auto t0 = std::chrono::steady_clock::now();
    labeller->Update(static_cast<std::int64_t>(f), stream.frames[f], labels);
    total_ms +=
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  }
  if (mocap::testing::AllocationCountingAvailable()) {
    EXPECT_EQ(allocations.count(), 0);
  }
  std::printf("[ figures  ] Update after the first labelling: %.4f ms a frame (%zu frames)\n",
              total_ms / static_cast<double>(f - first), f - first);
}

}  // namespace
}  // namespace mocap::reconstruct
