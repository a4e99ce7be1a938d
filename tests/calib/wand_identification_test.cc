#include "mocap/calib/wand_identification.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <optional>
#include <random>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "mocap/calib/camera_model.h"

namespace mocap::calib {
namespace {

// A camera at the world origin looking along +z (so camera frame = world),
// with a little barrel distortion, so wand images bend slightly.
CameraModel TestCamera() {
  Distortion d;
  d.k1 = -0.03;
  d.k2 = 0.005;
  return CameraModel(1280, 1024, {1100.0, 1100.0, 639.5, 511.5}, d);
}

WandGeometry Wand3() {
  WandGeometry wand;
  wand.marker_positions_m = {0.0, 0.2, 0.5};
  return wand;
}

Eigen::Vector3d RandomDirection(std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::Vector3d d;
  do {
    d = Eigen::Vector3d(n(rng), n(rng), n(rng));
  } while (d.norm() < 1e-6);
  return d.normalized();
}

// One view of the wand: its true pixels (wand order) and the image length.
struct WandView {
  std::vector<Eigen::Vector2d> truth_px;
  double length_px = 0.0;
};

// Projects the wand with its centre at `centre` and axis `direction`, with
// Gaussian pixel noise; nullopt unless every marker is in the image.
std::optional<WandView> Project(const CameraModel& camera, const WandGeometry& wand,
                                const Eigen::Vector3d& centre, const Eigen::Vector3d& direction,
                                double noise_px, std::mt19937& rng) {
  std::normal_distribution<double> noise(0.0, noise_px);
  WandView view;
  for (const double x : wand.marker_positions_m) {
    const auto pixel = camera.Project(centre + (x - 0.5 * wand.length_m()) * direction);
    if (!pixel || !camera.InImage(*pixel)) return std::nullopt;
    view.truth_px.push_back(*pixel + Eigen::Vector2d(noise(rng), noise(rng)));
  }
  view.length_px = (view.truth_px.back() - view.truth_px.front()).norm();
  return view;
}

// A wand centre 2-5 m in front of the camera, anywhere in the image.
Eigen::Vector3d RandomCentre(const CameraModel& camera, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const double depth_m = 2.0 + 3.0 * u(rng);
  const Eigen::Vector2d pixel(60 + u(rng) * (camera.width_px() - 120),
                              60 + u(rng) * (camera.height_px() - 120));
  const Eigen::Vector3d ray = *camera.RayInCam(pixel);
  return ray * (depth_m / ray.z());
}

struct Tally {
  int views = 0;
  int good = 0;             // views not too foreshortened
  int good_identified = 0;  // ... identified in the right order
  int identified = 0;       // all views
  int wrong = 0;            // identified, but not the true markers in wand order
};

// Identifies each view on its own (one frame per view, blobs shuffled with
// the true ones among them) and compares with the truth.
Tally Check(const std::vector<WandView>& views,
            const std::vector<std::vector<Eigen::Vector2d>>& extra, const WandGeometry& wand,
            double good_length_px, std::mt19937& rng,
            const WandIdentificationOptions& options = {}) {
  std::vector<BlobFrame> frames;
  for (std::size_t v = 0; v < views.size(); ++v) {
    BlobFrame frame;
    frame.frame = static_cast<std::int64_t>(v);
    CameraBlobs blobs;
    blobs.camera = 0;
    blobs.blobs_px = views[v].truth_px;
    if (!extra.empty())
      blobs.blobs_px.insert(blobs.blobs_px.end(), extra[v].begin(), extra[v].end());
    std::shuffle(blobs.blobs_px.begin(), blobs.blobs_px.end(), rng);
    frame.views.push_back(blobs);
    frames.push_back(frame);
  }
  const WandIdentification result = IdentifyWand(frames, 1, wand, options);
  const std::size_t n = wand.marker_positions_m.size();
  EXPECT_EQ(result.observations.size() % n, 0u);
  std::vector<int> outcome(views.size(), 0);  // 0 not identified, 1 right, -1 wrong
  for (std::size_t i = 0; i + n <= result.observations.size(); i += n) {
    const auto v = static_cast<std::size_t>(result.observations[i].frame);
    bool right = true;
    for (std::size_t m = 0; m < n; ++m) {
      const MarkerObservation& o = result.observations[i + m];
      EXPECT_EQ(o.frame, static_cast<std::int64_t>(v));
      EXPECT_EQ(o.marker, static_cast<int>(m));
      right = right && o.pixel_px == views[v].truth_px[m];
    }
    outcome[v] = right ? 1 : -1;
  }
  Tally tally;
  tally.views = static_cast<int>(views.size());
  for (std::size_t v = 0; v < views.size(); ++v) {
    tally.identified += outcome[v] != 0;
    tally.wrong += outcome[v] < 0;
    if (views[v].length_px >= good_length_px) {
      ++tally.good;
      tally.good_identified += outcome[v] > 0;
    }
  }
  const WandIdentificationStats& s = result.cameras.at(0);
  EXPECT_EQ(s.frames, tally.views);
  EXPECT_EQ(s.identified, tally.identified);
  EXPECT_EQ(s.identified + s.too_few + s.no_wand + s.ambiguous + s.too_many, s.frames);
  return tally;
}

std::vector<WandView> RandomViews(const WandGeometry& wand, int count, double noise_px,
                                  std::mt19937& rng) {
  const CameraModel camera = TestCamera();
  std::vector<WandView> views;
  while (static_cast<int>(views.size()) < count) {
    auto view =
        Project(camera, wand, RandomCentre(camera, rng), RandomDirection(rng), noise_px, rng);
    if (view) views.push_back(*view);
  }
  return views;
}

// Views whose image is at least twice the minimum length are "not too
// foreshortened": the wand then spans 20+ px.
constexpr double kGoodLengthPx = 20.0;

TEST(WandIdentificationTest, FindsTheWandInRandomPoses) {
  std::mt19937 rng(11);
  const WandGeometry wand = Wand3();
  const std::vector<WandView> views = RandomViews(wand, 4000, 0.1, rng);
  const Tally t = Check(views, {}, wand, kGoodLengthPx, rng);
  std::printf(
      "3 markers: %d views, %d not foreshortened, %.2f%% of those identified, %d identified "
      "in all, %d wrong\n",
      t.views, t.good, 100.0 * t.good_identified / t.good, t.identified, t.wrong);
  EXPECT_GT(t.good, 3000);
  EXPECT_GE(t.good_identified, 0.99 * t.good);
  EXPECT_EQ(t.wrong, 0);
}

TEST(WandIdentificationTest, FourMarkerWand) {
  std::mt19937 rng(12);
  WandGeometry wand;
  wand.marker_positions_m = {0.0, 0.12, 0.32, 0.6};
  ASSERT_TRUE(ValidateWandGeometry(wand).ok());
  const std::vector<WandView> views = RandomViews(wand, 3000, 0.1, rng);
  const Tally t = Check(views, {}, wand, kGoodLengthPx, rng);
  std::printf("4 markers: %d not foreshortened, %.2f%% identified, %d wrong\n", t.good,
              100.0 * t.good_identified / t.good, t.wrong);
  EXPECT_GE(t.good_identified, 0.99 * t.good);
  EXPECT_EQ(t.wrong, 0);
}

TEST(WandIdentificationTest, ReflectionsGiveAmbiguityNeverAWrongWand) {
  std::mt19937 rng(13);
  const WandGeometry wand = Wand3();
  const std::vector<WandView> views = RandomViews(wand, 3000, 0.1, rng);
  std::uniform_real_distribution<double> x(0.0, 1279.0);
  std::uniform_real_distribution<double> y(0.0, 1023.0);
  std::uniform_int_distribution<int> count(1, 5);
  std::vector<std::vector<Eigen::Vector2d>> extra(views.size());
  for (auto& blobs : extra) {
    for (int k = count(rng); k > 0; --k) blobs.emplace_back(x(rng), y(rng));
  }
  // Also reflections right on the wand's line, the hardest case.
  for (std::size_t v = 0; v < views.size(); v += 10) {
    const Eigen::Vector2d a = views[v].truth_px.front();
    const Eigen::Vector2d b = views[v].truth_px.back();
    extra[v].push_back(a + (b - a) * 0.75);
  }
  const Tally t = Check(views, extra, wand, kGoodLengthPx, rng);
  std::printf("with reflections: %.2f%% of %d identified, %d wrong\n",
              100.0 * t.good_identified / t.good, t.good, t.wrong);
  EXPECT_EQ(t.wrong, 0);
  // 1-5 reflections anywhere (and every tenth view one on the wand's line)
  // make some views ambiguous; most still give the wand.
  EXPECT_GE(t.good_identified, 0.7 * t.good);
}

TEST(WandIdentificationTest, ForeshortenedWandIsRejectedNotMisidentified) {
  std::mt19937 rng(14);
  const CameraModel camera = TestCamera();
  const WandGeometry wand = Wand3();
  std::uniform_real_distribution<double> angle(0.0, 15.0 * M_PI / 180.0);
  std::uniform_real_distribution<double> turn(0.0, 2.0 * M_PI);
  std::vector<WandView> views;
  std::vector<double> angles;
  while (views.size() < 2000) {
    const Eigen::Vector3d centre = RandomCentre(camera, rng);
    // Tilt the line of sight by a small angle about a random perpendicular.
    const Eigen::Vector3d sight = centre.normalized();
    const Eigen::Vector3d perpendicular = sight.unitOrthogonal();
    const Eigen::Vector3d axis = Eigen::AngleAxisd(turn(rng), sight) * perpendicular;
    const double a = angle(rng);
    const Eigen::Vector3d direction =
        Eigen::AngleAxisd(a, axis) * sight * (views.size() % 2 ? 1.0 : -1.0);
    auto view = Project(camera, wand, centre, direction, 0.1, rng);
    if (!view) continue;
    views.push_back(*view);
    angles.push_back(a);
  }
  std::vector<BlobFrame> frames;
  for (std::size_t v = 0; v < views.size(); ++v) {
    frames.push_back({static_cast<std::int64_t>(v), {{0, views[v].truth_px}}});
  }
  const WandIdentification result = IdentifyWand(frames, 1, wand);
  for (std::size_t i = 0; i < result.observations.size(); i += 3) {
    const auto v = static_cast<std::size_t>(result.observations[i].frame);
    for (std::size_t m = 0; m < 3; ++m) {
      ASSERT_EQ(result.observations[i + m].pixel_px, views[v].truth_px[m])
          << "view " << v << " at " << angles[v] * 180 / M_PI << " degrees from the line of sight";
    }
    EXPECT_GE(views[v].length_px, 10.0);
  }
  // Nearly end-on (under 1 degree: a few pixels long) is never accepted.
  int end_on = 0;
  for (std::size_t v = 0; v < views.size(); ++v) {
    if (angles[v] < M_PI / 180.0) {
      ++end_on;
      for (std::size_t i = 0; i < result.observations.size(); i += 3) {
        EXPECT_NE(result.observations[i].frame, static_cast<std::int64_t>(v));
      }
    }
  }
  EXPECT_GT(end_on, 50);
  EXPECT_GT(result.cameras[0].no_wand, end_on);
  std::printf("within 15 degrees of the line of sight: %lld of %zu identified (all right)\n",
              static_cast<long long>(result.cameras[0].identified), views.size());
}

TEST(WandIdentificationTest, CountsEachOutcomePerCamera) {
  const WandGeometry wand = Wand3();
  // A clean horizontal wand image: 200 px then 300 px.
  const std::vector<Eigen::Vector2d> wand_px = {{100, 500}, {300, 500}, {600, 500}};
  std::vector<Eigen::Vector2d> reversed(wand_px.rbegin(), wand_px.rend());
  std::vector<Eigen::Vector2d> two_wands = wand_px;
  for (const auto& p : wand_px) two_wands.push_back(p + Eigen::Vector2d(0, 200));
  std::vector<Eigen::Vector2d> many = wand_px;
  for (int k = 0; k < 10; ++k) many.emplace_back(50 + 37 * k, 900 - 61 * k % 400);
  // Equal spacings fit both orientations about equally.
  const std::vector<Eigen::Vector2d> equal = {{100, 100}, {350, 100}, {600, 100}};
  const std::vector<Eigen::Vector2d> triangle = {{100, 100}, {300, 300}, {600, 100}};
  std::vector<BlobFrame> frames = {
      {0, {{0, wand_px}, {1, reversed}, {2, {{1, 1}, {2, 2}}}}},
      {1, {{0, two_wands}, {1, many}, {2, equal}}},
      {2, {{2, triangle}}},
  };
  const WandIdentification result = IdentifyWand(frames, 4, wand);
  ASSERT_EQ(result.cameras.size(), 4u);
  EXPECT_EQ(result.cameras[0].frames, 2);
  EXPECT_EQ(result.cameras[0].identified, 1);
  EXPECT_EQ(result.cameras[0].ambiguous, 1);
  EXPECT_EQ(result.cameras[1].identified, 1);
  EXPECT_EQ(result.cameras[1].too_many, 1);
  EXPECT_EQ(result.cameras[2].frames, 3);
  EXPECT_EQ(result.cameras[2].too_few, 1);
  EXPECT_EQ(result.cameras[2].ambiguous, 1);
  EXPECT_EQ(result.cameras[2].no_wand, 1);
  EXPECT_EQ(result.cameras[3].frames, 0);
  ASSERT_EQ(result.observations.size(), 6u);
  for (int m = 0; m < 3; ++m) {
    // Camera 1 saw the wand the other way round: still reported in wand order.
    EXPECT_EQ(result.observations[static_cast<std::size_t>(m)].pixel_px,
              wand_px[static_cast<std::size_t>(m)]);
    EXPECT_EQ(result.observations[static_cast<std::size_t>(m + 3)].camera, 1);
    EXPECT_EQ(result.observations[static_cast<std::size_t>(m + 3)].pixel_px,
              wand_px[static_cast<std::size_t>(m)]);
    EXPECT_EQ(result.observations[static_cast<std::size_t>(m)].marker, m);
  }
  // A larger max_blobs takes the crowded view (and finds the wand in it).
  WandIdentificationOptions options;
  options.max_blobs = 16;
  const WandIdentification crowded = IdentifyWand(frames, 4, wand, options);
  EXPECT_EQ(crowded.cameras[1].too_many, 0);
}

}  // namespace
}  // namespace mocap::calib
