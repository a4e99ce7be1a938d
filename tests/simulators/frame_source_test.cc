#include "mocap/simulators/frame_source.h"

#include <gtest/gtest.h>

#include "mocap/simulators/props.h"
#include "mocap/simulators/virtual_rig.h"

namespace mocap::simulators {
namespace {

calib::Rig SmallRig(int cameras = 3) {
  VirtualRigOptions options;
  options.num_cameras = cameras;
  options.width_px = 320;
  options.height_px = 240;
  auto rig = MakeVirtualRig(options);
  EXPECT_TRUE(rig.ok()) << rig.status();
  return rig.value();
}

SceneTrack ShortWand() {
  WandOptions options;
  options.duration_s = 0.5;
  auto track = MakeWandTrack(options);
  EXPECT_TRUE(track.ok()) << track.status();
  return track.value();
}

TEST(SimulatedFrameSourceTest, DeliversEveryPlannedFrameInArrivalOrder) {
  SimulationOptions options;
  options.timing.frame_rate_hz = 100.0;
  options.duration_s = 0.2;
  auto source = SimulatedFrameSource::Create(SmallRig(), ShortWand(), options);
  ASSERT_TRUE(source.ok()) << source.status();
  EXPECT_EQ((*source)->frames_total(), 3 * 20);
  SimulatedFrame frame;
  double last_arrival_s = -1.0;
  int frames = 0;
  int with_markers = 0;
  while ((*source)->Next(frame)) {
    ++frames;
    EXPECT_GE(frame.timing.arrival_host_s, last_arrival_s);
    last_arrival_s = frame.timing.arrival_host_s;
    EXPECT_EQ(frame.image.width_px, 320);
    EXPECT_EQ(frame.image.height_px, 240);
    EXPECT_EQ(frame.image.data.size(), 320u * 240u);
    EXPECT_DOUBLE_EQ(frame.mid_exposure_host_s, frame.timing.exposure_start_host_s + 250e-6);
    if (!frame.truth.markers.empty()) ++with_markers;
  }
  EXPECT_EQ(frames, 60);
  EXPECT_GT(with_markers, 40);  // the wand is in the volume, seen by most frames
  EXPECT_FALSE((*source)->Next(frame));
}

TEST(SimulatedFrameSourceTest, TruthIsTheProjectionAtMidExposure) {
  SimulationOptions options;
  options.timing.sync = SyncMode::kFreeRunning;
  options.timing.exposure_us = 2000.0;
  options.render_images = false;
  auto source = SimulatedFrameSource::Create(SmallRig(), ShortWand(), options);
  ASSERT_TRUE(source.ok()) << source.status();
  SimulatedFrame frame;
  SceneSnapshot snapshot;
  int checked = 0;
  while ((*source)->Next(frame)) {
    EXPECT_TRUE(frame.image.data.empty());
    const calib::RigCamera& camera = (*source)->rig().cameras[frame.timing.camera];
    (*source)->scene().SnapshotAt(frame.mid_exposure_host_s, snapshot);
    for (const MarkerTruth2d& m : frame.truth.markers) {
      const auto pixel =
          camera.model.Project(camera.cam_from_world * snapshot.marker_in_world_m[m.marker]);
      ASSERT_TRUE(pixel.has_value());
      EXPECT_NEAR((*pixel - m.centre_px).norm(), 0.0, 1e-9);
      ++checked;
    }
  }
  EXPECT_GT(checked, 100);
}

TEST(SimulatedFrameSourceTest, SameFrameRendersTheSameInAnyOrder) {
  SimulationOptions options;
  options.duration_s = 0.1;
  auto source = SimulatedFrameSource::Create(SmallRig(), ShortWand(), options);
  ASSERT_TRUE(source.ok()) << source.status();
  SimulatedFrame first;
  SimulatedFrame again;
  ASSERT_TRUE((*source)->Next(first));
  (*source)->RenderPlanned(5, again);
  (*source)->RenderPlanned(0, again);
  EXPECT_EQ(first.image.data, again.image.data);
  (*source)->Rewind();
  ASSERT_TRUE((*source)->Next(again));
  EXPECT_EQ(first.image.data, again.image.data);
  // Another frame of the same camera has different noise.
  SimulatedFrame other;
  for (std::int64_t i = 1; i < (*source)->frames_total(); ++i) {
    if ((*source)->plan().frames[i].camera != first.timing.camera) continue;
    (*source)->RenderPlanned(i, other);
    break;
  }
  ASSERT_NE(other.timing.sequence, first.timing.sequence);
  EXPECT_NE(first.image.data, other.image.data);
}

TEST(SimulatedFrameSourceTest, ImagesOnOrOffGiveTheSameTruth) {
  SimulationOptions with_images;
  with_images.duration_s = 0.1;
  SimulationOptions without = with_images;
  without.render_images = false;
  auto a = SimulatedFrameSource::Create(SmallRig(), ShortWand(), with_images);
  auto b = SimulatedFrameSource::Create(SmallRig(), ShortWand(), without);
  ASSERT_TRUE(a.ok() && b.ok());
  SimulatedFrame fa;
  SimulatedFrame fb;
  while ((*a)->Next(fa)) {
    ASSERT_TRUE((*b)->Next(fb));
    ASSERT_EQ(fa.truth.markers.size(), fb.truth.markers.size());
    for (std::size_t i = 0; i < fa.truth.markers.size(); ++i) {
      EXPECT_EQ(fa.truth.markers[i].marker, fb.truth.markers[i].marker);
      EXPECT_EQ(fa.truth.markers[i].centre_px, fb.truth.markers[i].centre_px);
    }
  }
}

TEST(SimulatedFrameSourceTest, EachMarkerIsDrawnAtItsOwnSize) {
  SceneTrack track;
  track.kind = "two sizes";
  track.marker_names = {"small", "large"};
  track.marker_diameter_m = {0.010, 0.030};
  track.sample_rate_hz = 10.0;
  track.num_samples = 2;
  track.marker_in_world_m = {{0.0, -0.2, 1.0}, {0.0, 0.2, 1.0}, {0.0, -0.2, 1.0}, {0.0, 0.2, 1.0}};
  SimulationOptions options;
  options.render_images = false;
  auto source = SimulatedFrameSource::Create(SmallRig(1), track, options);
  ASSERT_TRUE(source.ok()) << source.status();
  SimulatedFrame frame;
  ASSERT_TRUE((*source)->Next(frame));
  ASSERT_EQ(frame.truth.markers.size(), 2u);
  const double small = frame.truth.markers[0].marker == 0 ? frame.truth.markers[0].radius_px
                                                          : frame.truth.markers[1].radius_px;
  const double large = frame.truth.markers[0].marker == 1 ? frame.truth.markers[0].radius_px
                                                          : frame.truth.markers[1].radius_px;
  EXPECT_NEAR(large / small, 3.0, 0.05);
}

TEST(SimulatedFrameSourceTest, RejectsBadInput) {
  calib::Rig empty;
  EXPECT_FALSE(SimulatedFrameSource::Create(empty, ShortWand(), {}).ok());
  SceneTrack broken = ShortWand();
  broken.marker_diameter_m.pop_back();
  EXPECT_FALSE(SimulatedFrameSource::Create(SmallRig(), broken, {}).ok());
  SimulationOptions options;
  options.duration_s = -1.0;
  EXPECT_NE(SimulatedFrameSource::Create(SmallRig(), ShortWand(), options).status().message().find(
                "duration"),
            std::string::npos);
  options = SimulationOptions{};
  options.render.psf_sigma_px = -1.0;
  EXPECT_FALSE(SimulatedFrameSource::Create(SmallRig(), ShortWand(), options).ok());
}

}  // namespace
}  // namespace mocap::simulators
