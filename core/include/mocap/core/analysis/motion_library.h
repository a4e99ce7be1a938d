// Primitive motions per body part, their symbols, transition graphs, and the
// automatic indexing of new motions into symbol tables (paper sections 3-4).
//
// A library is built from training motions: each body part's trajectory is
// segmented, all segments of that part over all motions are clustered with
// DTW, and each cluster becomes a primitive motion whose symbol is its
// cluster id, represented by its medoid. Transition graphs count which
// symbol follows which in the training sequences.
#pragma once

#include <array>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "mocap/core/analysis/clustering.h"
#include "mocap/core/analysis/dtw.h"
#include "mocap/core/analysis/point_sequence.h"
#include "mocap/core/analysis/segmentation.h"
#include "mocap/core/body_parts.h"
#include "mocap/core/kinematics.h"
#include "mocap/core/motion.h"
#include "mocap/core/status.h"

namespace mocap::analysis {

inline constexpr int kUnknownSymbol = -1;

// A labelled stretch of frames [begin, end) (an exercise name).
struct LabelInterval {
  FrameRange frames;
  std::string name;
};

// What the library needs of one motion: per body part the 3-D joint
// trajectory (metres, in the library's trajectory frame), plus labels.
struct MotionTrajectories {
  std::string name;    // e.g. the source file's stem
  std::string source;  // path as given
  double frame_rate_hz = 0.0;
  int num_frames = 0;
  std::array<PointSequence, kNumBodyParts> parts;  // empty where absent
  std::vector<LabelInterval> labels;               // may be empty
};

// Extracts the parts' trajectories from a motion. Fails when the skeleton
// has no known body-part map or a paper part has missing samples.
Result<MotionTrajectories> ExtractTrajectories(const Motion& motion, std::string name,
                                               std::string source,
                                               TrajectoryFrame frame = TrajectoryFrame::kRoot);

// Keeps frames start_frame..end_frame (inclusive; end_frame -1: the last) of
// every part; labels are left as they are. InvalidArgument naming the
// motion's source when the range is not inside the motion.
Status CropFrames(int start_frame, int end_frame, MotionTrajectories* motion);

struct LibraryOptions {
  std::vector<BodyPart> parts{kPaperBodyParts.begin(), kPaperBodyParts.end()};
  TrajectoryFrame trajectory_frame = TrajectoryFrame::kRoot;  // recorded only
  SegmentationOptions segmentation = DefaultSegmentationOptions();
  DtwOptions dtw;
  ClusteringMethod clustering = ClusteringMethod::kPaper;
  // DTW threshold T per part; nullopt: chosen per part from the data as the
  // `threshold_quantile` of nearest-neighbour distances.
  std::optional<double> threshold;
  double threshold_quantile = 0.9;
  // Hierarchical merging of the clusters (the paper's future work): merge
  // while the average linkage is <= merge_factor * T. 0: off.
  double merge_factor = 0.0;
  // Called with a line of progress per part (not stored in the database).
  std::function<void(const std::string&)> progress;
};

// Checks ranges (quantile, merge factor, threshold, DTW band and weights: one
// finite weight >= 0 per axis of the 3-D trajectories, segmentation options).
Status ValidateLibraryOptions(const LibraryOptions& options);

// The paper's method as printed: literal segmentation, raw DTW (formula 2),
// Fig. 6 clustering, threshold from the data (the paper gives none).
LibraryOptions LiteralLibraryOptions();
// The improved defaults (documented in the .cc next to the values).
LibraryOptions DefaultLibraryOptions();

// A training segment of one part.
struct LibrarySegment {
  int motion = 0;  // index into MotionLibrary::motions
  FrameRange frames;
  int symbol = kUnknownSymbol;
};

using TransitionCounts = std::map<std::pair<int, int>, int>;  // (from, to) -> count

struct PartModel {
  BodyPart part = BodyPart::kLeftWrist;
  double threshold = 0.0;  // DTW threshold used for clustering and indexing
  std::vector<LibrarySegment> segments;
  int num_symbols = 0;
  std::vector<int> medoid_of_symbol;  // index into segments
  TransitionCounts transitions;
};

// One part's symbol sequence of a motion.
struct SymbolSequence {
  BodyPart part = BodyPart::kLeftWrist;
  std::vector<FrameRange> segments;
  std::vector<int> symbols;       // kUnknownSymbol where not similar
  std::vector<double> distances;  // DTW to the nearest member
  // Per segment, DTW to the nearest training segment of each reference
  // (ReferenceNames order; +inf where a reference has no segment).
  std::vector<std::vector<double>> reference_distances;
  int CountUnknown() const;
  // The symbol covering `frame` (kUnknownSymbol outside).
  int SymbolAt(int frame) const;
};

// A motion's symbol table: one sequence per part (Fig. 12).
struct SymbolTable {
  std::vector<SymbolSequence> parts;
};

class MotionLibrary {
 public:
  static Result<MotionLibrary> Build(std::vector<MotionTrajectories> motions,
                                     const LibraryOptions& options);

  const LibraryOptions& options() const { return options_; }
  const std::vector<MotionTrajectories>& motions() const { return motions_; }
  const std::vector<PartModel>& parts() const { return parts_; }
  const PartModel* FindPart(BodyPart part) const;
  // The trajectory of training segment `segment` of parts()[part_index].
  const PointSequence& SegmentPoints(int part_index, int segment) const {
    return segment_points_[part_index][segment];
  }

  // Segments `motion` and gives each segment the symbol of the cluster with
  // the nearest member, or unknown when that distance exceeds the part's
  // threshold. Before repair.
  Result<SymbolTable> Index(const MotionTrajectories& motion) const;

  // Distinct label names of the motions, sorted: the reference motions.
  const std::vector<std::string>& reference_names() const { return reference_names_; }

  // Assembles a library from stored parts (the database). No checks beyond
  // shape.
  static MotionLibrary FromParts(std::vector<MotionTrajectories> motions, LibraryOptions options,
                                 std::vector<PartModel> parts);

 private:
  LibraryOptions options_;
  std::vector<MotionTrajectories> motions_;
  std::vector<PartModel> parts_;
  std::vector<std::vector<PointSequence>> segment_points_;  // per part, per segment
  // Per part, per segment: index into reference_names_ of its label, or -1.
  std::vector<std::vector<int>> segment_reference_;
  std::vector<std::string> reference_names_;

  void CacheSegmentPoints();
};

// Repairs unknowns with the transition graph (Fig. 8): an unknown between
// known P and N becomes X when P -> X and X -> N are arcs. Several X: the
// largest count(P->X) * count(X->N), then the lowest symbol. Left to right;
// a repaired symbol counts as known for its right neighbour. Returns the
// number repaired.
int RepairWithTransitions(const PartModel& part, SymbolSequence* sequence);

// Counts arcs of consecutive known symbols into `counts`.
void CountTransitions(const std::vector<int>& symbols, TransitionCounts* counts);

}  // namespace mocap::analysis
