// Recognition scored against labels, frame by frame.
#include "mocap/core/analysis/evaluation.h"

#include <gtest/gtest.h>

namespace mocap::analysis {
namespace {

// Truth: frames 0-9 "jump", 10-19 unlabelled, 20-29 "squat", 30-39 "twist"
// (an exercise the library has no reference for).
std::vector<LabelInterval> Truth() {
  return {{{0, 10}, "jump"}, {{20, 30}, "squat"}, {{30, 40}, "twist"}};
}

TEST(RecognitionScoresTest, FramesAreScoredPerLabelAndOverall) {
  Recognition recognition;
  recognition.intervals = {{{0, 8}, "jump"},    // 8 of jump's 10 right
                           {{8, 25}, "squat"},  // 5 of squat's 10 right
                           {{25, 30}, "jump"},
                           {{30, 36}, "unknown"}};  // twist: frames 36-39 not covered: unknown too
  const std::vector<LabelInterval> truth = Truth();
  EXPECT_DOUBLE_EQ(FrameAccuracy(recognition, truth, 40), 13.0 / 30.0);
  const std::map<std::string, double> by_label = FrameAccuracyByLabel(recognition, truth, 40);
  ASSERT_EQ(by_label.size(), 3u);
  EXPECT_DOUBLE_EQ(by_label.at("jump"), 0.8);
  EXPECT_DOUBLE_EQ(by_label.at("squat"), 0.5);
  EXPECT_DOUBLE_EQ(by_label.at("twist"), 0.0);

  const RecognitionScores scores = ScoreRecognition(recognition, truth, {"jump", "squat"}, 40);
  EXPECT_EQ(scores.labelled_frames, 30);
  EXPECT_EQ(scores.known_frames, 20);
  EXPECT_DOUBLE_EQ(scores.all_frames, 13.0 / 30.0);
  // Twist is no reference: "unknown" is the right answer for its frames.
  EXPECT_DOUBLE_EQ(scores.open_set, 23.0 / 30.0);
}

TEST(RecognitionScoresTest, AShiftedRecognitionScoresWhatItCovers) {
  Recognition recognition;
  recognition.intervals = {{{-5, 5}, "jump"}, {{35, 45}, "twist"}};  // partly outside the frames
  const std::map<std::string, double> by_label = FrameAccuracyByLabel(recognition, Truth(), 40);
  EXPECT_DOUBLE_EQ(by_label.at("jump"), 0.5);
  EXPECT_DOUBLE_EQ(by_label.at("twist"), 0.5);
  EXPECT_DOUBLE_EQ(by_label.at("squat"), 0.0);
  EXPECT_TRUE(FrameAccuracyByLabel(recognition, {}, 40).empty());
}

}  // namespace
}  // namespace mocap::analysis
