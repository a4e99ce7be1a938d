// The status line and end-of-take report a capture front end prints.
#include "mocap/capture/capture_report.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace mocap::capture {
namespace {

using ::testing::ElementsAre;

CaptureSessionStats TwoCameras() {
  CaptureSessionStats stats;
  stats.pipeline.sets = 1200;
  stats.pipeline.sync.partial_sets = 3;
  stats.pipeline.cameras.resize(2);
  stats.pipeline.cameras[0].frames = 1200;
  stats.pipeline.cameras[0].blobs_per_frame = 4.26;
  stats.pipeline.cameras[0].queue_drops = 1;
  stats.pipeline.cameras[1].frames = 600;
  stats.pipeline.cameras[1].blobs_per_frame = 3.0;
  stats.pipeline.cameras[1].error = "unplugged";
  stats.pipeline.sync.cameras.resize(2);
  stats.pipeline.sync.cameras[0].dropped = 2;
  stats.pipeline.sync.cameras[0].max_abs_skew_s = 0.000214;
  stats.pipeline.latency_median_us = 1250.0;
  stats.pipeline.latency_p99_us = 4000.0;
  stats.bytes_recorded = 2'500'000;
  stats.sets_recorded = 1199;
  return stats;
}

const std::vector<CameraId> kIds = {CameraId("sim-0"), CameraId("sim-1")};

TEST(CaptureReportTest, StatusLineHasEveryCamerasFigures) {
  EXPECT_EQ(StatusLine(TwoCameras(), 10.0),
            "  10.0 s | sets 1200 (partial 3) | c0 120fps 4.3mk d3 s0.21ms c1 60fps 3.0mk d0 "
            "s0.00ms ERR | lat 1.25/4.00 ms | 2.5 MB");
  // No time yet: no rate.
  EXPECT_EQ(StatusLine(CaptureSessionStats(), 0.0),
            "   0.0 s | sets 0 (partial 0) | | lat 0.00/0.00 ms | 0.0 MB");
}

TEST(CaptureReportTest, FailedAtStartNamesEachAndCountsTheRest) {
  PipelineStats at_start;
  at_start.cameras.resize(2);
  EXPECT_TRUE(FailedAtStartReport(at_start, kIds).empty());
  at_start.cameras[1].failed_at_start = true;
  at_start.cameras[1].error = "no such device";
  EXPECT_THAT(FailedAtStartReport(at_start, kIds),
              ElementsAre("camera sim-1 failed at start: no such device",
                          "the take goes on with 1 of 2 cameras"));
}

TEST(CaptureReportTest, EndOfTakeSaysWhatWentWrong) {
  CaptureSessionStats stats = TwoCameras();
  EXPECT_THAT(EndOfTakeReport(stats, {}, kIds, false), ElementsAre("camera sim-1: unplugged"));
  // A camera that failed at start was reported then.
  stats.pipeline.cameras[1].failed_at_start = true;
  EXPECT_TRUE(EndOfTakeReport(stats, {}, kIds, false).empty());
  stats.frames_written = 10;
  stats.frames_skipped = 2;
  stats.frames_failed = 1;
  stats.frames_error = "disk full";
  stats.pipeline.sink_errors = 4;
  stats.pipeline.sink_error = "write failed";
  EXPECT_THAT(
      EndOfTakeReport(stats, {"camera id repaired"}, kIds, true),
      ElementsAre("10 raw frames recorded, 2 left out (encoder behind), 1 could not be written",
                  "error: disk full", "warning: camera id repaired",
                  "4 frame sets could not be recorded: write failed"));
}

TEST(CaptureReportTest, BriefReportIsOneSentence) {
  EXPECT_EQ(BriefReport(TwoCameras(), 2, 10.04, "out/take", false),
            "recorded 1199 frame sets (3 partial) from 2 cameras in 10.0 s to out/take");
  EXPECT_EQ(BriefReport(TwoCameras(), 2, 1.0, "t", true),
            "recorded 1199 frame sets (3 partial) from 2 cameras in 1.0 s to t (interrupted)");
}

}  // namespace
}  // namespace mocap::capture
