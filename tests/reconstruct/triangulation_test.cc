#include "mocap/reconstruct/triangulation.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <random>
#include <set>
#include <vector>

#include "mocap/reconstruct/internal/correspondence_scratch.h"
#include "mocap/simulators/virtual_rig.h"
#include "mocap/testing/performer_scene.h"

namespace mocap::reconstruct {
namespace {

calib::Rig DefaultRig() {
  auto rig = simulators::MakeVirtualRig();
  EXPECT_TRUE(rig.ok()) << rig.status();
  return rig.value();
}

RigRays MakeRigRays(const calib::Rig& rig) {
  auto rays = RigRays::Create(rig);
  EXPECT_TRUE(rays.ok()) << rays.status();
  return std::move(rays).value();
}

// A frame set of one marker at `point_in_world_m` (seen at its own instant by
// each camera: point + velocity * offset), pixel noise `noise_px`.
calib::BlobFrame FrameOfPoint(const calib::Rig& rig, const Eigen::Vector3d& point_in_world_m,
                              double noise_px, std::mt19937& rng,
                              const Eigen::Vector3d& velocity_m_per_s = Eigen::Vector3d::Zero(),
                              const std::vector<double>& offsets_s = {}) {
  std::normal_distribution<double> noise(0.0, noise_px);
  calib::BlobFrame frame;
  for (std::size_t c = 0; c < rig.cameras.size(); ++c) {
    const double offset_s = offsets_s.empty() ? 0.0 : offsets_s[c];
    const Eigen::Vector3d seen = point_in_world_m + velocity_m_per_s * offset_s;
    const auto pixel = rig.cameras[c].model.Project(rig.cameras[c].cam_from_world * seen);
    if (!pixel || !rig.cameras[c].model.InImage(*pixel)) continue;
    calib::CameraBlobs view;
    view.camera = static_cast<int>(c);
    view.time_offset_s = offset_s;
    view.blobs_px.push_back(*pixel + Eigen::Vector2d(noise(rng), noise(rng)));
    frame.views.push_back(view);
  }
  return frame;
}

std::vector<int> AllRays(const std::vector<RayObservation>& rays) {
  std::vector<int> chosen(rays.size());
  for (std::size_t i = 0; i < rays.size(); ++i) chosen[i] = static_cast<int>(i);
  return chosen;
}

Eigen::Vector3d RandomPointInVolume(std::mt19937& rng) {
  std::uniform_real_distribution<double> xy(-1.5, 1.5);
  std::uniform_real_distribution<double> z(0.2, 2.0);
  return {xy(rng), xy(rng), z(rng)};
}

TEST(RigRaysTest, CreateRefusesBadRigs) {
  EXPECT_FALSE(RigRays::Create(calib::Rig{}).ok());
  simulators::VirtualRigOptions many;
  many.num_cameras = kMaxCameras + 1;
  many.circle_radius_m = 8.0;
  auto rig = simulators::MakeVirtualRig(many);
  ASSERT_TRUE(rig.ok()) << rig.status();
  const auto rays = RigRays::Create(rig.value());
  ASSERT_FALSE(rays.ok());
  EXPECT_NE(rays.status().message().find("at most"), std::string::npos) << rays.status();
}

TEST(RigRaysTest, RaysPassThroughTheProjectedPoint) {
  const calib::Rig rig = DefaultRig();
  const RigRays rig_rays = MakeRigRays(rig);
  std::mt19937 rng(7);
  std::vector<RayObservation> rays;
  for (int trial = 0; trial < 50; ++trial) {
    const Eigen::Vector3d point = RandomPointInVolume(rng);
    const calib::BlobFrame frame = FrameOfPoint(rig, point, 0.0, rng);
    EXPECT_EQ(rig_rays.Cast(frame, rays), 0);
    ASSERT_EQ(rays.size(), frame.views.size());
    for (std::size_t i = 0; i < rays.size(); ++i) {
      EXPECT_EQ(rays[i].camera, frame.views[i].camera);
      EXPECT_EQ(rays[i].blob, 0);
      EXPECT_NEAR(rays[i].ray.direction.norm(), 1.0, 1e-12);
      EXPECT_LT(calib::RayDistance(rays[i].ray, point), 1e-9);
      // Forward: the point lies ahead of the camera along the ray.
      EXPECT_GT(rays[i].ray.direction.dot(point - rays[i].ray.origin_m), 0.0);
    }
  }
}

TEST(RigRaysTest, CastSkipsForeignViewsAndBadBlobs) {
  const calib::Rig rig = DefaultRig();
  const RigRays rig_rays = MakeRigRays(rig);
  calib::BlobFrame frame;
  frame.views.push_back({0, {{640.0, 512.0}, {std::nan(""), 3.0}, {100.0, 100.0}}, 0.0});
  frame.views.push_back({17, {{640.0, 512.0}}, 0.0});  // no such camera
  frame.views.push_back({-1, {{640.0, 512.0}}, 0.0});
  frame.views.push_back({2, {{10.0, 20.0}}, 0.001});
  std::vector<RayObservation> rays(10);  // replaced, not appended to
  EXPECT_EQ(rig_rays.Cast(frame, rays), 1);
  ASSERT_EQ(rays.size(), 3u);
  EXPECT_EQ(rays[0].blob, 0);
  EXPECT_EQ(rays[1].blob, 2);
  EXPECT_EQ(rays[2].camera, 2);
  EXPECT_DOUBLE_EQ(rays[2].time_offset_s, 0.001);
  EXPECT_EQ(rays[2].pixel_px, Eigen::Vector2d(10.0, 20.0));
}

TEST(TriangulationOptionsTest, ValidationNamesTheField) {
  EXPECT_TRUE(ValidateTriangulationOptions({}).ok());
  const auto message_of = [](const TriangulationOptions& o) {
    return ValidateTriangulationOptions(o).message();
  };
  TriangulationOptions o;
  o.ray_gate_m = 0.0;
  EXPECT_NE(message_of(o).find("ray_gate_m"), std::string::npos);
  o = {};
  o.ray_gate_m = std::nan("");
  EXPECT_NE(message_of(o).find("ray_gate_m"), std::string::npos);
  o = {};
  o.min_rays = 1;
  EXPECT_NE(message_of(o).find("min_rays"), std::string::npos);
  o = {};
  o.refine_iterations = -1;
  EXPECT_NE(message_of(o).find("refine_iterations"), std::string::npos);
  o = {};
  o.min_ray_angle_deg = 90.0;
  EXPECT_NE(message_of(o).find("min_ray_angle_deg"), std::string::npos);
}

TEST(TriangulateRaysTest, ExactOnNoiselessRays) {
  const calib::Rig rig = DefaultRig();
  const RigRays rig_rays = MakeRigRays(rig);
  std::mt19937 rng(11);
  std::vector<RayObservation> rays;
  for (int trial = 0; trial < 200; ++trial) {
    const Eigen::Vector3d point = RandomPointInVolume(rng);
    rig_rays.Cast(FrameOfPoint(rig, point, 0.0, rng), rays);
    ASSERT_GE(rays.size(), 2u);
    const std::vector<int> chosen = AllRays(rays);
    const auto result = TriangulateRays(rig_rays, rays, chosen, {});
    ASSERT_TRUE(result.has_value());
    EXPECT_LT((result->position_in_world_m - point).norm(), 1e-9);
    EXPECT_LT(result->reprojection_rms_px, 1e-6);
    EXPECT_LT(result->residual_m, 1e-9);
    EXPECT_EQ(result->ray_count, static_cast<int>(rays.size()));
    std::uint32_t mask = 0;
    for (const RayObservation& r : rays) mask |= 1u << r.camera;
    EXPECT_EQ(result->camera_mask, mask);
    for (int i = 0; i < result->ray_count; ++i)
      EXPECT_EQ(result->rays[static_cast<std::size_t>(i)], i);
  }
}

// The refined point is the least-squares point in pixels: no other point,
// the linear one or a perturbed one, reprojects better.
TEST(TriangulateRaysTest, RefinementMinimisesPixelError) {
  const calib::Rig rig = DefaultRig();
  const RigRays rig_rays = MakeRigRays(rig);
  std::mt19937 rng(12);
  std::normal_distribution<double> jitter(0.0, 0.0005);
  std::vector<RayObservation> rays;
  // A gate wide enough that no ray is dropped: the cost below is over all.
  TriangulationOptions refine;
  refine.ray_gate_m = 1.0;
  TriangulationOptions linear = refine;
  linear.refine_iterations = 0;
  int strictly_better = 0;
  for (int trial = 0; trial < 200; ++trial) {
    const Eigen::Vector3d point = RandomPointInVolume(rng);
    rig_rays.Cast(FrameOfPoint(rig, point, 0.5, rng), rays);
    const std::vector<int> chosen = AllRays(rays);
    const auto refined = TriangulateRays(rig_rays, rays, chosen, refine);
    const auto unrefined = TriangulateRays(rig_rays, rays, chosen, linear);
    ASSERT_TRUE(refined && unrefined);
    ASSERT_EQ(refined->ray_count, static_cast<int>(rays.size()));
    EXPECT_LE(refined->reprojection_rms_px, unrefined->reprojection_rms_px + 1e-9);
    if (refined->reprojection_rms_px < unrefined->reprojection_rms_px - 1e-6) ++strictly_better;
    // Sum of squared pixel errors at a nearby point.
    const auto cost = [&](const Eigen::Vector3d& x) {
      double sum = 0.0;
      for (const RayObservation& r : rays) {
        const auto& cam = rig.cameras[static_cast<std::size_t>(r.camera)];
        sum += (*cam.model.Project(cam.cam_from_world * x) - r.pixel_px).squaredNorm();
      }
      return sum;
    };
    const double best = cost(refined->position_in_world_m);
    for (int k = 0; k < 5; ++k) {
      const Eigen::Vector3d nearby =
          refined->position_in_world_m + Eigen::Vector3d(jitter(rng), jitter(rng), jitter(rng));
      EXPECT_GE(cost(nearby), best - 1e-9);
    }
  }
  EXPECT_GT(strictly_better, 150);  // the linear point is not already optimal
}

TEST(TriangulateRaysTest, ErrorShrinksWithMoreRays) {
  const calib::Rig rig = DefaultRig();
  const RigRays rig_rays = MakeRigRays(rig);
  std::mt19937 rng(13);
  std::vector<RayObservation> rays;
  std::vector<double> sum2(7, 0.0);
  std::vector<int> n(7, 0);
  for (int trial = 0; trial < 400; ++trial) {
    std::uniform_real_distribution<double> small(-0.5, 0.5);
    const Eigen::Vector3d point(small(rng), small(rng), 1.0 + small(rng));  // seen by all six
    rig_rays.Cast(FrameOfPoint(rig, point, 0.5, rng), rays);
    ASSERT_EQ(rays.size(), 6u);
    for (int k = 2; k <= 6; ++k) {
      // Cameras spread round the circle: 0,3 / 0,2,4 / ... so that every
      // count has a good geometry.
      std::vector<int> chosen;
      for (int i = 0; i < k; ++i) chosen.push_back(i * 6 / k);
      const auto result = TriangulateRays(rig_rays, rays, chosen, {});
      ASSERT_TRUE(result.has_value());
      sum2[static_cast<std::size_t>(k)] += (result->position_in_world_m - point).squaredNorm();
      ++n[static_cast<std::size_t>(k)];
    }
  }
  std::vector<double> rms(7, 0.0);
  for (int k = 2; k <= 6; ++k) {
    rms[static_cast<std::size_t>(k)] =
        std::sqrt(sum2[static_cast<std::size_t>(k)] / n[static_cast<std::size_t>(k)]);
    std::printf("  %d rays: RMS error %.3f mm at 0.5 px noise\n", k,
                1e3 * rms[static_cast<std::size_t>(k)]);
  }
  for (int k = 3; k <= 6; ++k)
    EXPECT_LT(rms[static_cast<std::size_t>(k)], rms[static_cast<std::size_t>(k) - 1]);
  // Averaging: roughly 1/sqrt(rays) (the geometry changes too).
  EXPECT_LT(rms[6], 0.75 * rms[2]);
}

TEST(TriangulateRaysTest, DropsAnOutlierRay) {
  const calib::Rig rig = DefaultRig();
  const RigRays rig_rays = MakeRigRays(rig);
  std::mt19937 rng(14);
  std::vector<RayObservation> rays;
  for (int trial = 0; trial < 100; ++trial) {
    std::uniform_real_distribution<double> small(-0.5, 0.5);
    const Eigen::Vector3d point(small(rng), small(rng), 1.0 + small(rng));
    calib::BlobFrame frame = FrameOfPoint(rig, point, 0.1, rng);
    ASSERT_EQ(frame.views.size(), 6u);
    const int bad = trial % 6;
    frame.views[static_cast<std::size_t>(bad)].blobs_px[0] += Eigen::Vector2d(15.0, -10.0);
    rig_rays.Cast(frame, rays);
    const std::vector<int> chosen = AllRays(rays);
    const auto result = TriangulateRays(rig_rays, rays, chosen, {});
    ASSERT_TRUE(result.has_value());
    EXPECT_EQ(result->ray_count, 5);
    EXPECT_EQ(result->camera_mask & (1u << bad), 0u);
    EXPECT_LT((result->position_in_world_m - point).norm(), 0.002);
    EXPECT_LT(result->reprojection_rms_px, 0.5);
  }
  // Two rays that disagree: nothing to drop, no point.
  calib::BlobFrame frame = FrameOfPoint(rig, Eigen::Vector3d(0.0, 0.0, 1.0), 0.0, rng);
  frame.views[1].blobs_px[0] += Eigen::Vector2d(0.0, 30.0);
  rig_rays.Cast(frame, rays);
  const std::array<int, 2> pair{0, 1};
  EXPECT_FALSE(TriangulateRays(rig_rays, rays, pair, {}).has_value());
  // With min_rays 3, five good rays and one bad keep five; three rays with
  // one bad have nothing to spare.
  TriangulationOptions three;
  three.min_rays = 3;
  const std::array<int, 3> triple{0, 1, 2};
  EXPECT_FALSE(TriangulateRays(rig_rays, rays, triple, three).has_value());
}

TEST(TriangulateRaysTest, RejectsBadSelections) {
  const calib::Rig rig = DefaultRig();
  const RigRays rig_rays = MakeRigRays(rig);
  std::mt19937 rng(15);
  std::vector<RayObservation> rays;
  rig_rays.Cast(FrameOfPoint(rig, Eigen::Vector3d(0.1, 0.2, 1.0), 0.0, rng), rays);
  const std::array<int, 2> out_of_range{0, 99};
  EXPECT_FALSE(TriangulateRays(rig_rays, rays, out_of_range, {}).has_value());
  const std::array<int, 1> one{0};
  EXPECT_FALSE(TriangulateRays(rig_rays, rays, one, {}).has_value());
  EXPECT_FALSE(TriangulateRays(rig_rays, rays, {}, {}).has_value());
  // The same ray twice is parallel to itself.
  const std::array<int, 2> same{0, 0};
  EXPECT_FALSE(TriangulateRays(rig_rays, rays, same, {}).has_value());
  std::vector<RayObservation> foreign = rays;
  foreign[0].camera = 40;
  const std::array<int, 2> pair{0, 1};
  EXPECT_FALSE(TriangulateRays(rig_rays, foreign, pair, {}).has_value());
}

// Free-running cameras expose at different instants; with the marker's
// velocity each ray is moved back to the set's instant.
TEST(TriangulateRaysTest, VelocityCompensationRecoversAMovingPoint) {
  const calib::Rig rig = DefaultRig();
  const RigRays rig_rays = MakeRigRays(rig);
  std::mt19937 rng(16);
  std::uniform_real_distribution<double> offset(-0.004, 0.004);  // half a frame at 120 Hz
  std::uniform_real_distribution<double> speed(-4.0, 4.0);
  std::vector<RayObservation> rays;
  double without2 = 0.0;
  double with2 = 0.0;
  constexpr int kTrials = 100;
  for (int trial = 0; trial < kTrials; ++trial) {
    std::vector<double> offsets;
    for (int c = 0; c < 6; ++c) offsets.push_back(offset(rng));
    const Eigen::Vector3d velocity(speed(rng), speed(rng), speed(rng));
    const Eigen::Vector3d point = 0.3 * RandomPointInVolume(rng) + Eigen::Vector3d(0, 0, 0.8);
    rig_rays.Cast(FrameOfPoint(rig, point, 0.0, rng, velocity, offsets), rays);
    ASSERT_EQ(rays.size(), 6u);
    const std::vector<int> chosen = AllRays(rays);
    TriangulationOptions wide;  // without compensation the rays miss each other
    wide.ray_gate_m = 1.0;
    const auto plain = TriangulateRays(rig_rays, rays, chosen, wide);
    const auto compensated = TriangulateRays(rig_rays, rays, chosen, {}, &velocity);
    ASSERT_TRUE(plain && compensated);
    EXPECT_LT((compensated->position_in_world_m - point).norm(), 1e-8);
    EXPECT_EQ(compensated->ray_count, 6);
    without2 += (plain->position_in_world_m - point).squaredNorm();
    with2 += (compensated->position_in_world_m - point).squaredNorm();
  }
  EXPECT_GT(std::sqrt(without2 / kTrials), 0.002);  // the skew matters at these speeds
  EXPECT_LT(std::sqrt(with2 / kTrials), 1e-8);
}

// ---------------------------------------------------------------------------
// Correspondence on simulated performer frames.

class FindMarkersTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    testing::PerformerSceneOptions options;
    options.start_s = 1.0;  // arm swing, hands at up to 7 m/s
    options.seconds = 2.0;
    options.noise_px = 0.1;
    auto scene = testing::MakePerformerScene(options);
    ASSERT_TRUE(scene.ok()) << scene.status();
    scene_ = new testing::PerformerScene(std::move(scene).value());
  }
  static void TearDownTestSuite() {
    delete scene_;
    scene_ = nullptr;
  }

  // The true marker of a ray of frame `f`.
  static int TrueMarker(int f, const RayObservation& ray) {
    const calib::BlobFrame& frame = scene_->frames[static_cast<std::size_t>(f)];
    for (std::size_t v = 0; v < frame.views.size(); ++v) {
      if (frame.views[v].camera == ray.camera) {
        return scene_
            ->blob_marker[static_cast<std::size_t>(f)][v][static_cast<std::size_t>(ray.blob)];
      }
    }
    return -1;
  }

  struct FrameCheck {
    int seen_by_two = 0;  // markers with >= 2 cameras
    int found = 0;        // of those, reconstructed
    int mixed = 0;        // points whose rays belong to several markers
    // Of those, two-ray points whose rays are each their marker's only ray
    // in the frame set: a crossing no single frame can tell from a marker.
    int lone_crossings = 0;
    int duplicates = 0;  // markers reconstructed twice
    int far = 0;         // points > 5 mm from their marker
    double sum2 = 0.0;   // squared 3-D error of the points
    int points = 0;
  };

  static FrameCheck Check(int f, const std::vector<RayObservation>& rays,
                          const std::vector<TriangulatedPoint>& points) {
    FrameCheck check;
    const int num_markers = scene_->truth.num_markers();
    std::vector<int> times_found(static_cast<std::size_t>(num_markers), 0);
    std::map<int, int> rays_of_marker;
    for (const RayObservation& ray : rays) ++rays_of_marker[TrueMarker(f, ray)];
    for (const TriangulatedPoint& p : points) {
      std::set<int> markers;
      for (int i = 0; i < p.ray_count; ++i) {
        markers.insert(
            TrueMarker(f, rays[static_cast<std::size_t>(p.rays[static_cast<std::size_t>(i)])]));
      }
      if (markers.size() != 1) {
        ++check.mixed;
        if (p.ray_count == 2 && std::all_of(markers.begin(), markers.end(),
                                            [&](int m) { return rays_of_marker[m] == 1; })) {
          ++check.lone_crossings;
        }
        continue;
      }
      const int m = *markers.begin();
      ++times_found[static_cast<std::size_t>(m)];
      const double error = (p.position_in_world_m - scene_->truth.At(f, m)).norm();
      if (error > 0.005) ++check.far;
      check.sum2 += error * error;
      ++check.points;
    }
    for (int m = 0; m < num_markers; ++m) {
      if (times_found[static_cast<std::size_t>(m)] > 1) ++check.duplicates;
      if (scene_->cameras_seeing[static_cast<std::size_t>(f)][static_cast<std::size_t>(m)] >= 2) {
        ++check.seen_by_two;
        if (times_found[static_cast<std::size_t>(m)] > 0) ++check.found;
      }
    }
    return check;
  }

  static testing::PerformerScene* scene_;
};

testing::PerformerScene* FindMarkersTest::scene_ = nullptr;

TEST_F(FindMarkersTest, OneFrameGroupsRaysExactly) {
  const RigRays rig_rays = MakeRigRays(scene_->rig);
  std::vector<RayObservation> rays;
  rig_rays.Cast(scene_->frames[0], rays);
  std::vector<std::uint8_t> used(rays.size(), 0);
  std::vector<TriangulatedPoint> points;
  CorrespondenceScratch scratch;
  FindMarkers(rig_rays, rays, used, {}, points, scratch);
  const FrameCheck check = Check(0, rays, points);
  EXPECT_EQ(check.mixed, 0);
  EXPECT_EQ(check.duplicates, 0);
  EXPECT_EQ(check.far, 0);
  EXPECT_GE(check.found, check.seen_by_two - 1);
  EXPECT_GT(check.seen_by_two, 30);
  // Every ray of a point is marked used, and no other.
  std::vector<std::uint8_t> expected(rays.size(), 0);
  for (const TriangulatedPoint& p : points) {
    for (int i = 0; i < p.ray_count; ++i)
      expected[static_cast<std::size_t>(p.rays[static_cast<std::size_t>(i)])] = 1;
  }
  EXPECT_EQ(used, expected);
}

TEST_F(FindMarkersTest, RaysAlreadyUsedAreLeftAlone) {
  const RigRays rig_rays = MakeRigRays(scene_->rig);
  std::vector<RayObservation> rays;
  rig_rays.Cast(scene_->frames[5], rays);
  std::vector<std::uint8_t> used(rays.size(), 0);
  for (std::size_t i = 0; i < used.size(); i += 2) used[i] = 1;
  const std::vector<std::uint8_t> before = used;
  std::vector<TriangulatedPoint> points(1);  // appended to
  CorrespondenceScratch scratch;
  FindMarkers(rig_rays, rays, used, {}, points, scratch);
  ASSERT_GE(points.size(), 2u);
  for (std::size_t k = 1; k < points.size(); ++k) {
    for (int i = 0; i < points[k].ray_count; ++i) {
      EXPECT_EQ(before[static_cast<std::size_t>(points[k].rays[static_cast<std::size_t>(i)])], 0);
    }
  }
  // A mismatched flag span does nothing.
  std::vector<std::uint8_t> short_flags(3, 0);
  const std::size_t size = points.size();
  FindMarkers(rig_rays, rays, short_flags, {}, points, scratch);
  EXPECT_EQ(points.size(), size);
}

// Every frame of a second of the routine: exact grouping, no ghosts, nearly
// every marker seen twice found, sub-millimetre error.
TEST_F(FindMarkersTest, PropertyOverManyFrames) {
  const RigRays rig_rays = MakeRigRays(scene_->rig);
  std::vector<RayObservation> rays;
  std::vector<std::uint8_t> used;
  std::vector<TriangulatedPoint> points;
  CorrespondenceScratch scratch;
  FrameCheck total;
  TriangulationOptions no_suppression;
  no_suppression.suppress_ghosts = false;
  int mixed_without_suppression = 0;
  int found_without_suppression = 0;
  for (int f = 0; f < static_cast<int>(scene_->frames.size()); ++f) {
    rig_rays.Cast(scene_->frames[static_cast<std::size_t>(f)], rays);
    used.assign(rays.size(), 0);
    points.clear();
    FindMarkers(rig_rays, rays, used, {}, points, scratch);
    const FrameCheck check = Check(f, rays, points);
    total.seen_by_two += check.seen_by_two;
    total.found += check.found;
    total.mixed += check.mixed;
    total.lone_crossings += check.lone_crossings;
    total.duplicates += check.duplicates;
    total.far += check.far;
    total.sum2 += check.sum2;
    total.points += check.points;

    used.assign(rays.size(), 0);
    points.clear();
    FindMarkers(rig_rays, rays, used, no_suppression, points, scratch);
    const FrameCheck loose = Check(f, rays, points);
    mixed_without_suppression += loose.mixed;
    found_without_suppression += loose.found;
  }
  const double rate = static_cast<double>(total.found) / total.seen_by_two;
  const double rms_mm = 1e3 * std::sqrt(total.sum2 / total.points);
  std::printf(
      "  %zu frames: found %.2f%% of %d marker samples seen twice, RMS %.3f mm, "
      "%d mixed (%d lone crossings), %d duplicates; without ghost suppression %.2f%% "
      "found, %d mixed\n",
      scene_->frames.size(), 100.0 * rate, total.seen_by_two, rms_mm, total.mixed,
      total.lone_crossings, total.duplicates, 100.0 * found_without_suppression / total.seen_by_two,
      mixed_without_suppression);
  // Lone crossings (two markers each seen by one camera, their rays within
  // the gate) cannot be told from a marker in one frame: rare, and left to
  // the tracker's two-ray confirmation (see MissingCameraMakesNoGhosts).
  EXPECT_EQ(total.mixed - total.lone_crossings, 0);
  EXPECT_LE(total.lone_crossings, total.seen_by_two / 2000);
  EXPECT_EQ(total.duplicates, 0);
  EXPECT_EQ(total.far, 0);
  EXPECT_GT(rate, 0.995);
  // The pixel-noise bound of this rig: 0.1 px is ~0.5 mm across a ray per
  // camera (f = 600-750 px at 3-6 m), ~0.8 mm in 3-D from the usual 3-5 rays.
  EXPECT_LT(rms_mm, 1.0);
}

// A frame set without one camera: markers that camera saw are left with
// rays whose partner is missing, the setting for chance two-ray crossings.
TEST_F(FindMarkersTest, MissingCameraMakesNoGhosts) {
  const RigRays rig_rays = MakeRigRays(scene_->rig);
  std::vector<RayObservation> rays;
  std::vector<std::uint8_t> used;
  std::vector<TriangulatedPoint> points;
  CorrespondenceScratch scratch;
  int mixed = 0;
  int lone_crossings = 0;
  int found = 0;
  int seen_by_two = 0;
  for (int f = 0; f < static_cast<int>(scene_->frames.size()); ++f) {
    calib::BlobFrame frame = scene_->frames[static_cast<std::size_t>(f)];
    const int missing = f % 6;
    std::erase_if(frame.views, [&](const calib::CameraBlobs& v) { return v.camera == missing; });
    rig_rays.Cast(frame, rays);
    used.assign(rays.size(), 0);
    points.clear();
    FindMarkers(rig_rays, rays, used, {}, points, scratch);
    // Check() looks the blobs up in the full frame set: same cameras and
    // blob indices for the views kept.
    const FrameCheck check = Check(f, rays, points);
    mixed += check.mixed;
    lone_crossings += check.lone_crossings;
    found += check.found;
    for (int m = 0; m < scene_->truth.num_markers(); ++m) {
      int cameras = 0;
      for (std::size_t v = 0; v < scene_->frames[static_cast<std::size_t>(f)].views.size(); ++v) {
        if (scene_->frames[static_cast<std::size_t>(f)].views[v].camera == missing) continue;
        const auto& markers = scene_->blob_marker[static_cast<std::size_t>(f)][v];
        cameras += static_cast<int>(std::count(markers.begin(), markers.end(), m));
      }
      if (cameras >= 2) ++seen_by_two;
    }
    EXPECT_EQ(check.far, 0);
    EXPECT_EQ(check.duplicates, 0);
  }
  std::printf(
      "  one camera missing: found %.2f%% of %d marker samples seen twice, %d mixed "
      "(%d of them lone crossings)\n",
      100.0 * found / seen_by_two, seen_by_two, mixed, lone_crossings);
  // Ghosts a frame can expose are refused. Two rays that are each the only
  // ray of their marker (its other views in the dropped camera) and cross
  // within the gate look exactly like a two-ray marker; they are left rare
  // here and to the tracker, which outputs a two-ray track only once
  // confirmed (tracker_test: no ghosts with views dropped).
  EXPECT_EQ(mixed - lone_crossings, 0);
  EXPECT_LE(lone_crossings, seen_by_two / 1000);
  EXPECT_GT(static_cast<double>(found) / seen_by_two, 0.97);
}

}  // namespace
}  // namespace mocap::reconstruct
