// The report `mocap demo` writes from what its stages printed.
#include "mocap/simulators/demo_report.h"

#include <gtest/gtest.h>

namespace mocap::simulators {
namespace {

DemoFigures Figures() {
  DemoFigures f;
  f.seed = 7;
  f.sync = "free";
  f.wand_seconds = "25";
  f.lframe_seconds = "5";
  f.wand = {{"rms_reprojection_px", 0.1234}, {"mean_ray_error_mm", 0.5678}, {"grade", "good"}};
  f.floor = {{"fit_rms_mm", 0.25}, {"frames_used", 600}};
  f.compare = {{"worst_centre_error_mm", 1.5}, {"worst_angle_error_deg", 0.01234}};
  f.capture_output = "capturing...\nrecorded 10 frame sets (0 partial) from 6 cameras\r\n\n";
  f.reconstruction = {{"frames", 10},
                      {"labelled_points", 400},
                      {"unlabelled_points", 3},
                      {"tracks", 45},
                      {"seconds", 1.26}};
  f.evaluation = {{"frame_offset", 2},
                  {"rms_error_mm", 0.3124},
                  {"p95_error_mm", 0.75},
                  {"max_error_mm", 2.0},
                  {"reconstructed_percent", 99.9571},
                  {"labelled_correct_percent", 100.0},
                  {"ghosts", 0},
                  {"joint_angles",
                   {{{"segment", "lfemur"}, {"rms_deg", 9.0}, {"max_deg", 9.0}},
                    {{"segment", "all"}, {"rms_deg", 1.734}, {"max_deg", 6.5}}}}};
  f.recognition_method = "symbols";
  // Truth: squat on frames 0-9, jump on 10-19.
  f.true_labels = {{{0, 10}, "squat"}, {{10, 20}, "jump"}};
  f.true_frames = 20;
  // Solved frames are 2 before the truth's: truth 2-9 squat, 10-19 jump.
  f.recognised = {{"intervals",
                   {{{"start_frame", 0}, {"end_frame", 7}, {"label", "squat"}},
                    {{"start_frame", 8}, {"end_frame", 17}, {"label", "jump"}}}}};
  f.baseline = {{"intervals", {{{"start_frame", 0}, {"end_frame", 19}, {"label", "squat"}}}}};
  f.stage_seconds = {{"simulator: wand", 1.04}, {"capture: wand", 2.0}};
  return f;
}

TEST(DemoReportTest, PrintedRecognitionMovesIntoTruthFrames) {
  const analysis::Recognition r = PrintedRecognition(Figures().recognised, 2);
  ASSERT_EQ(r.intervals.size(), 2u);
  EXPECT_EQ(r.intervals[0].frames.begin, 2);
  EXPECT_EQ(r.intervals[0].frames.end, 10);  // end_frame is inclusive
  EXPECT_EQ(r.intervals[0].label, "squat");
  EXPECT_EQ(r.intervals[1].frames.begin, 10);
  EXPECT_EQ(r.intervals[1].frames.end, 20);
}

TEST(DemoReportTest, EveryStagesFigures) {
  EXPECT_EQ(DemoReportMarkdown(Figures()),
            "# mocap demo report\n\n"
            "Simulated six-camera session, seed 7, free sync; every stage as the `mocap` command "
            "it names (logs in `logs/`).\n\n"
            "| stage | figure |\n|---|---|\n"
            "| calibration (wand, 25 s) | reprojection RMS 0.123 px, mean ray error 0.568 mm, "
            "grade good |\n"
            "| calibration vs true rig (after the floor) | worst camera centre 1.500 mm, "
            "orientation 0.0123 deg |\n"
            "| floor (L-frame, 5 s) | fit RMS 0.250 mm over 600 frames |\n"
            "| capture | recorded 10 frame sets (0 partial) from 6 cameras |\n"
            "| reconstruction | 10 frames, 400 labelled points, 3 unlabelled, 45 tracks, 1.3 s |\n"
            "| 3-D marker error | RMS 0.312 mm (95% 0.750, max 2.000) |\n"
            "| reconstructed | 99.957% of marker samples seen by 2+ cameras |\n"
            "| labelling | 100.000% correct, 0 ghost markers |\n"
            "| skeleton | joint angle RMS 1.73 deg (max 6.50) over all joints |\n"
            "| recognition (solved HTR, `symbols` method) | 90.0% of exercise frames labelled "
            "right |\n"
            "| recognition (true motion) | 50.0% |\n\n"
            "| exercise | solved % | true motion % |\n|---|---|---|\n"
            "| jump | 100.0 | 0.0 |\n"
            "| squat | 80.0 | 100.0 |\n"
            "\nStage times:\n\n"
            "- simulator: wand: 1.0 s\n"
            "- capture: wand: 2.0 s\n"
            "- total: 3.0 s\n");
}

TEST(DemoReportTest, MissingFiguresReadAsZero) {
  DemoFigures f = Figures();
  f.wand = nlohmann::json::object();
  const std::string report = DemoReportMarkdown(f);
  EXPECT_NE(report.find("| calibration (wand, 25 s) | reprojection RMS 0.000 px, mean ray error "
                        "0.000 mm, grade ? |"),
            std::string::npos);
}

}  // namespace
}  // namespace mocap::simulators
