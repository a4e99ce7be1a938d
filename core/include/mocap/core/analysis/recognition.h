// Motion recognition by comparing symbol tables (the paper's Fig. 12, which
// it left unimplemented) and content-based search over a library.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "mocap/core/analysis/motion_library.h"
#include "mocap/core/status.h"

namespace mocap::analysis {

enum class RecognitionMethod {
  // Literal reading of Fig. 12: per frame and part, the references whose
  // symbol table contains the part's current symbol get a vote; the label
  // with most votes wins, ties and no votes are unknown.
  kLiteral,
  // Per part and reference, P(symbol | reference) from the training frames
  // (Laplace-smoothed); per frame the log-likelihood summed over parts and a
  // centred time window; the most likely reference wins, unknown where every
  // part's symbols in the window are unknown. Short intervals are merged.
  kWindowedLikelihood,
  // Beyond symbols: per part and frame, the DTW distance (in units of the
  // part's threshold) from the input segment to the nearest training segment
  // of each reference, summed over parts and averaged over the window; the
  // nearest reference wins, unknown where it is farther than
  // unknown_distance thresholds on average. Short intervals are merged.
  kNearestReference,
};
std::string_view RecognitionMethodName(RecognitionMethod method);

struct RecognitionOptions {
  RecognitionMethod method = RecognitionMethod::kNearestReference;
  std::vector<BodyPart> parts;  // empty: every part of the library
  double window_s = 1.0;        // kWindowedLikelihood: full window length
  double min_interval_s = 0.5;  // shorter intervals merge into a neighbour
  bool repair = true;           // repair unknowns with the transition graphs first
  // kNearestReference: a frame whose nearest reference is farther than this
  // many part thresholds (mean over parts and window) is unknown; 1 = "within
  // the DTW threshold", the same test indexing uses.
  double unknown_distance = 1.0;
};

struct RecognizedInterval {
  FrameRange frames;
  std::string label;  // a reference name or "unknown"
};

struct Recognition {
  std::vector<RecognizedInterval> intervals;  // cover all frames, in order
  // Frame ranges where unknown symbols remain after repair in at least two
  // parts at once: motion boundaries (Fig. 11).
  std::vector<FrameRange> boundaries;
  std::vector<std::string> PerFrame(int num_frames) const;
};

// Reference names: the distinct label names of the library's motions.
std::vector<std::string> ReferenceNames(const MotionLibrary& library);

// `table` is `motion`'s symbol table from library.Index (repair is applied
// here when options.repair).
Result<Recognition> Recognize(const MotionLibrary& library, SymbolTable table, int num_frames,
                              double frame_rate_hz, const RecognitionOptions& options = {});

struct SearchHit {
  int motion = 0;  // index into library.motions()
  FrameRange frames;
  double score = 0.0;  // 0..1, 1 = same symbol histogram in every part
};

// Ranks stretches of the library's motions by similarity of their symbol
// content to the query's (per part, histogram intersection of symbol
// frame counts, averaged over parts), sliding a window of the query's length
// in steps of a quarter of it; overlapping hits in one motion are
// suppressed. Best first, at most top_k.
Result<std::vector<SearchHit>> Search(const MotionLibrary& library, const SymbolTable& query,
                                      int query_frames, int top_k);

}  // namespace mocap::analysis
