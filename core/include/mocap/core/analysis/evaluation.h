// Figures of the paper's experiments, measured against labels instead of
// judged by eye: cluster purity (Table 1), indexing coverage before and after
// repair (Table 2), per-frame recognition accuracy.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "mocap/core/analysis/motion_library.h"
#include "mocap/core/analysis/recognition.h"

namespace mocap::analysis {

struct ClusteringRow {  // Table 1, one part
  BodyPart part;
  int segments = 0;     // N_S
  int clusters = 0;     // N_C
  int impure = 0;       // clusters whose members carry more than one label
  double purity = 0.0;  // fraction of labelled segments in their cluster's majority label
  double threshold = 0.0;
};

// The label of a segment: the label covering most of its frames ("" none).
std::string SegmentLabel(const MotionTrajectories& motion, FrameRange frames);

std::vector<ClusteringRow> ClusteringTable(const MotionLibrary& library);

struct IndexingRow {  // Table 2, one part
  BodyPart part;
  int segments = 0;      // N_Seg
  int known_before = 0;  // N_A
  int known_after = 0;   // N_B
  // The same over segments whose exercise (label) is one of the library's
  // references: exercises the library never saw are rightly unknown.
  int trained_segments = 0;
  int trained_known_after = 0;
  double rate_after_trained() const {
    return trained_segments ? 100.0 * trained_known_after / trained_segments : 0.0;
  }
  double rate_before() const { return segments ? 100.0 * known_before / segments : 0.0; }
  double rate_after() const { return segments ? 100.0 * known_after / segments : 0.0; }
};

Result<std::vector<IndexingRow>> IndexingTable(const MotionLibrary& library,
                                               const MotionTrajectories& motion);

// Fraction of labelled frames whose recognised label equals the true label.
double FrameAccuracy(const Recognition& recognition, const std::vector<LabelInterval>& truth,
                     int num_frames);
// The same per label of `truth`: the fraction of its frames recognised as it.
std::map<std::string, double> FrameAccuracyByLabel(const Recognition& recognition,
                                                   const std::vector<LabelInterval>& truth,
                                                   int num_frames);

struct RecognitionScores {
  double all_frames = 0.0;       // FrameAccuracy: every labelled frame
  double known_exercises = 0.0;  // only frames whose exercise is a reference
  double open_set = 0.0;         // as all_frames, but a frame of an exercise
                                 // the library lacks is right when "unknown"
  int labelled_frames = 0;
  int known_frames = 0;
};
RecognitionScores ScoreRecognition(const Recognition& recognition,
                                   const std::vector<LabelInterval>& truth,
                                   const std::vector<std::string>& references, int num_frames);

}  // namespace mocap::analysis
