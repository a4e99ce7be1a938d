#include "mocap/simulators/scene_setup.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>

#include "mocap/simulators/props.h"
#include "mocap/simulators/virtual_rig.h"

namespace mocap::simulators {
namespace {

using ::testing::HasSubstr;

// A motion whose root moves 1 cm along x per frame and whose other segments
// keep their base pose; frame f's root is at x = 0.01 f.
Motion SlidingMotion(int frames) {
  const Skeleton skeleton = MakeDefaultSkeleton();
  Motion motion(skeleton, frames, 100.0);
  motion.set_up_axis(Axis::kZ);
  for (int f = 0; f < frames; ++f) {
    for (int s = 0; s < skeleton.size(); ++s) {
      RigidTransform pose = skeleton.segment(SegmentIndex(s)).parent_from_segment_base;
      if (!skeleton.segment(SegmentIndex(s)).parent.valid()) {
        pose = RigidTransform(pose.rotation(), Eigen::Vector3d(0.01 * f, 0.0, 1.0));
      }
      motion.set_parent_from_segment(FrameIndex(f), SegmentIndex(s), pose);
      motion.set_present(FrameIndex(f), SegmentIndex(s), true);
    }
  }
  return motion;
}

TEST(ParseNoiseLevelTest, PresetsAndReadNoise) {
  auto none = ParseNoiseLevel("none", "--noise");
  ASSERT_TRUE(none.ok()) << none.status();
  EXPECT_FALSE(none->enabled);
  auto high = ParseNoiseLevel("high", "--noise");
  ASSERT_TRUE(high.ok());
  EXPECT_DOUBLE_EQ(high->read_noise_dn, 2.5);
  EXPECT_DOUBLE_EQ(high->black_level_dn, 6.0);
  auto low = ParseNoiseLevel("low", "--noise");
  ASSERT_TRUE(low.ok());
  EXPECT_DOUBLE_EQ(low->read_noise_dn, 0.4);
  auto fallback = ParseNoiseLevel("default", "--noise");
  ASSERT_TRUE(fallback.ok());
  EXPECT_DOUBLE_EQ(fallback->read_noise_dn, NoiseOptions{}.read_noise_dn);
  auto number = ParseNoiseLevel("3.5", "--noise");
  ASSERT_TRUE(number.ok());
  EXPECT_TRUE(number->enabled);
  EXPECT_DOUBLE_EQ(number->read_noise_dn, 3.5);
}

TEST(ParseNoiseLevelTest, ErrorsNameTheFieldAndTheText) {
  for (const char* bad : {"loud", "-1", "51", "nan", ""}) {
    auto parsed = ParseNoiseLevel(bad, "noise_level");
    ASSERT_FALSE(parsed.ok()) << bad;
    EXPECT_EQ(parsed.status().code(), ErrorCode::kInvalidArgument);
    EXPECT_THAT(parsed.status().message(), HasSubstr("noise_level: expected none, low"));
    EXPECT_THAT(parsed.status().message(), HasSubstr("got '" + std::string(bad) + "'"));
  }
}

TEST(ParseImageSizeTest, WidthByHeight) {
  VirtualRigOptions options;
  ASSERT_TRUE(ParseImageSize("640x480", "--resolution", &options).ok());
  EXPECT_EQ(options.width_px, 640);
  EXPECT_EQ(options.height_px, 480);
  const Status bad = ParseImageSize("640*480", "--resolution", &options);
  ASSERT_FALSE(bad.ok());
  EXPECT_THAT(bad.message(), HasSubstr("--resolution: expected WIDTHxHEIGHT"));
  EXPECT_THAT(bad.message(), HasSubstr("'640*480'"));
  EXPECT_EQ(options.width_px, 640);  // untouched on error
}

TEST(TruncateMotionTest, KeepsTheFirstFramesAndTheirPoses) {
  const Motion motion = SlidingMotion(10);
  const Motion cut = TruncateMotion(motion, 4);
  EXPECT_EQ(cut.num_frames(), 4);
  EXPECT_EQ(cut.frame_rate_hz(), motion.frame_rate_hz());
  EXPECT_EQ(cut.up_axis(), motion.up_axis());
  for (int f = 0; f < 4; ++f) {
    EXPECT_NEAR(cut.parent_from_segment(FrameIndex(f), SegmentIndex(0)).translation_m().x(),
                0.01 * f, 1e-12);
    EXPECT_TRUE(cut.present(FrameIndex(f), SegmentIndex(0)));
  }
}

TEST(ClipLabelsTest, CutsAtTheEndAndDropsEmptyLabels) {
  const std::vector<analysis::LabelInterval> labels = {
      {{0, 5}, "squat"}, {{5, 12}, "lunge"}, {{12, 20}, "jump"}};
  const auto clipped = ClipLabels(labels, 10);
  ASSERT_EQ(clipped.size(), 2u);
  EXPECT_EQ(clipped[0].name, "squat");
  EXPECT_EQ(clipped[0].frames, (analysis::FrameRange{0, 5}));
  EXPECT_EQ(clipped[1].name, "lunge");
  EXPECT_EQ(clipped[1].frames, (analysis::FrameRange{5, 10}));
  EXPECT_TRUE(ClipLabels(labels, 0).empty());
}

TEST(MotionInWorldTest, MovesRootsOnlyAndSetsZUp) {
  Motion motion = SlidingMotion(3);
  motion.set_up_axis(Axis::kY);
  const RigidTransform world_from_motion(Eigen::Quaterniond::Identity(),
                                         Eigen::Vector3d(1.0, 2.0, 3.0));
  const Motion moved = MotionInWorld(motion, world_from_motion);
  EXPECT_EQ(moved.up_axis(), Axis::kZ);
  for (int f = 0; f < 3; ++f) {
    const Eigen::Vector3d root =
        moved.parent_from_segment(FrameIndex(f), SegmentIndex(0)).translation_m();
    EXPECT_NEAR(root.x(), 1.0 + 0.01 * f, 1e-12);
    EXPECT_NEAR(root.z(), 4.0, 1e-12);
    // A child keeps its pose relative to its parent.
    EXPECT_TRUE(
        moved.parent_from_segment(FrameIndex(f), SegmentIndex(1))
            .translation_m()
            .isApprox(motion.parent_from_segment(FrameIndex(f), SegmentIndex(1)).translation_m()));
  }
}

TEST(FramesCoveringTest, IncludesTheFrameAtTheEnd) {
  EXPECT_EQ(FramesCovering(1.0, 100.0, 1000), 101);
  EXPECT_EQ(FramesCovering(0.005, 100.0, 1000), 2);
  EXPECT_EQ(FramesCovering(5.0, 100.0, 50), 50);
}

TEST(BuildSceneTest, PropsWithTheirDefaultLengths) {
  SceneRequest wand;
  wand.kind = "wand";
  auto made = BuildScene(wand);
  ASSERT_TRUE(made.ok()) << made.status();
  EXPECT_NEAR(made->track.duration_s(), 20.0, 0.1);
  EXPECT_EQ(made->truth.description, "wand waved through the volume");
  EXPECT_FALSE(made->truth.wand_marker_positions_m.empty());

  SceneRequest marker;
  marker.kind = "marker";
  marker.seconds = 2.0;
  made = BuildScene(marker);
  ASSERT_TRUE(made.ok()) << made.status();
  EXPECT_NEAR(made->track.duration_s(), 2.0, 0.1);
  EXPECT_EQ(made->truth.description, "one marker waved through the volume");
  EXPECT_TRUE(made->truth.wand_marker_positions_m.empty());

  SceneRequest lframe;
  lframe.kind = "lframe";
  made = BuildScene(lframe);
  ASSERT_TRUE(made.ok()) << made.status();
  EXPECT_NEAR(made->track.duration_s(), 1.0, 0.1);
  ASSERT_TRUE(made->truth.world_from_lframe.has_value());
  EXPECT_EQ(made->truth.lframe_markers_in_lframe_m.size(), 4u);
  EXPECT_GT(made->truth.lframe_marker_lift_m, 0.0);
}

TEST(BuildSceneTest, PerformerMotionCutToLengthWithItsMarkerSetFile) {
  SceneRequest request;
  request.kind = "performer";
  request.seconds = 0.1;
  request.motion = SlidingMotion(50);
  request.motion_name = "slide.htr";
  int calls = 0;
  request.format_marker_set = [&calls](const Performer& performer, Axis up_axis) {
    ++calls;
    EXPECT_EQ(up_axis, Axis::kZ);
    return Result<std::string>(std::to_string(performer.markers.size()) + " markers");
  };
  auto made = BuildScene(std::move(request));
  ASSERT_TRUE(made.ok()) << made.status();
  EXPECT_EQ(calls, 1);
  EXPECT_EQ(made->truth.description, "motion file slide.htr");
  ASSERT_TRUE(made->truth.motion.has_value());
  EXPECT_EQ(made->truth.motion->num_frames(), 11);  // 0.1 s at 100 Hz, both ends
  EXPECT_EQ(made->truth.motion->up_axis(), Axis::kZ);
  ASSERT_EQ(made->truth.extra_files.size(), 1u);
  EXPECT_EQ(made->truth.extra_files[0].first, "markerset.yaml");
  EXPECT_THAT(made->truth.extra_files[0].second, HasSubstr(" markers"));
}

TEST(BuildSceneTest, MarkerSetFileErrorsAreTheScenes) {
  SceneRequest request;
  request.kind = "performer";
  request.motion = SlidingMotion(5);
  request.format_marker_set = [](const Performer&, Axis) -> Result<std::string> {
    return InternalError("no format");
  };
  auto made = BuildScene(std::move(request));
  ASSERT_FALSE(made.ok());
  EXPECT_THAT(made.status().message(), HasSubstr("no format"));
}

TEST(EstimateFrameBytesTest, ScalesWithFramesPixelsAndNoise) {
  VirtualRigOptions rig_options;
  rig_options.num_cameras = 2;
  rig_options.width_px = 320;
  rig_options.height_px = 240;
  auto rig = MakeVirtualRig(rig_options);
  ASSERT_TRUE(rig.ok()) << rig.status();
  WandOptions wand;
  wand.duration_s = 0.5;
  auto track = MakeWandTrack(wand);
  ASSERT_TRUE(track.ok()) << track.status();
  SimulationOptions options;
  options.timing.frame_rate_hz = 100.0;
  options.duration_s = 0.1;
  auto source = SimulatedFrameSource::Create(rig.value(), track.value(), options);
  ASSERT_TRUE(source.ok()) << source.status();
  const double frames = static_cast<double>((*source)->frames_total());
  EXPECT_NEAR(EstimateFrameBytes(**source, options.render), frames * 320 * 240 * 0.3, 1e-6);
  RenderOptions quiet = options.render;
  quiet.noise.enabled = false;
  quiet.format = PixelFormat::kY16;
  EXPECT_NEAR(EstimateFrameBytes(**source, quiet), frames * 320 * 240 * 0.01 * 1.8, 1e-6);
}

}  // namespace
}  // namespace mocap::simulators
