#include "mocap/core/analysis/evaluation.h"

#include <algorithm>
#include <map>

#include "mocap/core/analysis/labels.h"

namespace mocap::analysis {

std::string SegmentLabel(const MotionTrajectories& motion, FrameRange frames) {
  std::map<std::string, int> overlap;
  for (const LabelInterval& l : motion.labels) {
    const int n = std::min(l.frames.end, frames.end) - std::max(l.frames.begin, frames.begin);
    if (n > 0) overlap[l.name] += n;
  }
  std::string best;
  int best_n = 0;
  for (const auto& [name, n] : overlap) {
    if (n > best_n) {
      best = name;
      best_n = n;
    }
  }
  return best;
}

std::vector<ClusteringRow> ClusteringTable(const MotionLibrary& library) {
  std::vector<ClusteringRow> rows;
  for (const PartModel& part : library.parts()) {
    ClusteringRow row;
    row.part = part.part;
    row.segments = static_cast<int>(part.segments.size());
    row.clusters = part.num_symbols;
    row.threshold = part.threshold;
    std::vector<std::map<std::string, int>> labels(part.num_symbols);
    int labelled = 0;
    for (const LibrarySegment& s : part.segments) {
      const std::string label = SegmentLabel(library.motions()[s.motion], s.frames);
      if (label.empty()) continue;
      ++labels[s.symbol][label];
      ++labelled;
    }
    int majority = 0;
    for (const auto& counts : labels) {
      int best = 0;
      for (const auto& [name, n] : counts) best = std::max(best, n);
      majority += best;
      row.impure += counts.size() > 1 ? 1 : 0;
    }
    row.purity = labelled ? static_cast<double>(majority) / labelled : 0.0;
    rows.push_back(row);
  }
  return rows;
}

Result<std::vector<IndexingRow>> IndexingTable(const MotionLibrary& library,
                                               const MotionTrajectories& motion) {
  MOCAP_ASSIGN_OR_RETURN(SymbolTable table, library.Index(motion));
  std::vector<IndexingRow> rows;
  for (SymbolSequence& sequence : table.parts) {
    IndexingRow row;
    row.part = sequence.part;
    row.segments = static_cast<int>(sequence.symbols.size());
    row.known_before = row.segments - sequence.CountUnknown();
    RepairWithTransitions(*library.FindPart(sequence.part), &sequence);
    row.known_after = row.segments - sequence.CountUnknown();
    const auto& references = library.reference_names();
    for (std::size_t k = 0; k < sequence.segments.size(); ++k) {
      const std::string label = SegmentLabel(motion, sequence.segments[k]);
      if (std::find(references.begin(), references.end(), label) == references.end()) continue;
      ++row.trained_segments;
      row.trained_known_after += sequence.symbols[k] != kUnknownSymbol ? 1 : 0;
    }
    rows.push_back(row);
  }
  return rows;
}

double FrameAccuracy(const Recognition& recognition, const std::vector<LabelInterval>& truth,
                     int num_frames) {
  const std::vector<std::string> expected = LabelPerFrame(truth, num_frames);
  const std::vector<std::string> got = recognition.PerFrame(num_frames);
  int labelled = 0;
  int correct = 0;
  for (int f = 0; f < num_frames; ++f) {
    if (expected[f].empty()) continue;
    ++labelled;
    correct += got[f] == expected[f] ? 1 : 0;
  }
  return labelled ? static_cast<double>(correct) / labelled : 0.0;
}

std::map<std::string, double> FrameAccuracyByLabel(const Recognition& recognition,
                                                   const std::vector<LabelInterval>& truth,
                                                   int num_frames) {
  const std::vector<std::string> expected = LabelPerFrame(truth, num_frames);
  const std::vector<std::string> got = recognition.PerFrame(num_frames);
  std::map<std::string, std::pair<int, int>> counts;  // right, all
  for (int f = 0; f < num_frames; ++f) {
    if (expected[f].empty()) continue;
    auto& [right, all] = counts[expected[f]];
    right += got[f] == expected[f] ? 1 : 0;
    ++all;
  }
  std::map<std::string, double> out;
  for (const auto& [label, count] : counts)
    out[label] = static_cast<double>(count.first) / count.second;
  return out;
}

RecognitionScores ScoreRecognition(const Recognition& recognition,
                                   const std::vector<LabelInterval>& truth,
                                   const std::vector<std::string>& references, int num_frames) {
  const std::vector<std::string> expected = LabelPerFrame(truth, num_frames);
  const std::vector<std::string> got = recognition.PerFrame(num_frames);
  RecognitionScores scores;
  int correct = 0, correct_known = 0, correct_open = 0;
  for (int f = 0; f < num_frames; ++f) {
    if (expected[f].empty()) continue;
    ++scores.labelled_frames;
    const bool known =
        std::find(references.begin(), references.end(), expected[f]) != references.end();
    const bool right = got[f] == expected[f];
    correct += right ? 1 : 0;
    if (known) {
      ++scores.known_frames;
      correct_known += right ? 1 : 0;
      correct_open += right ? 1 : 0;
    } else {
      correct_open += got[f] == "unknown" ? 1 : 0;
    }
  }
  if (scores.labelled_frames > 0) {
    scores.all_frames = static_cast<double>(correct) / scores.labelled_frames;
    scores.open_set = static_cast<double>(correct_open) / scores.labelled_frames;
  }
  if (scores.known_frames > 0) {
    scores.known_exercises = static_cast<double>(correct_known) / scores.known_frames;
  }
  return scores;
}

}  // namespace mocap::analysis
