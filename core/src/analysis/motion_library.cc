#include "mocap/core/analysis/motion_library.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <set>
#include <unordered_map>

#include "analysis/dtw_pairwise.h"

namespace mocap::analysis {

int SymbolSequence::CountUnknown() const {
  return static_cast<int>(std::count(symbols.begin(), symbols.end(), kUnknownSymbol));
}

int SymbolSequence::SymbolAt(int frame) const {
  // Segments share their boundary frame; the later segment wins there.
  auto it = std::upper_bound(segments.begin(), segments.end(), frame,
                             [](int f, const FrameRange& r) { return f < r.begin; });
  if (it == segments.begin()) return kUnknownSymbol;
  const std::size_t k = static_cast<std::size_t>(std::distance(segments.begin(), it) - 1);
  return frame < segments[k].end ? symbols[k] : kUnknownSymbol;
}

Result<MotionTrajectories> ExtractTrajectories(const Motion& motion, std::string name,
                                               std::string source, TrajectoryFrame frame) {
  const auto map = DetectBodyPartMap(motion.skeleton());
  if (!map) {
    return InvalidArgumentError(source + ": skeleton has " +
                                ExplainNoBodyPartMap(motion.skeleton()));
  }
  MOCAP_ASSIGN_OR_RETURN(JointTrajectories joints, ComputeJointTrajectories(motion, frame));
  MotionTrajectories out;
  out.name = std::move(name);
  out.source = std::move(source);
  out.frame_rate_hz = motion.frame_rate_hz();
  out.num_frames = motion.num_frames();
  for (int p = 0; p < kNumBodyParts; ++p) {
    const SegmentIndex segment = map->segment[p];
    if (!segment.valid()) continue;
    PointSequence points = joints.positions_m.block(0, 3 * segment.value(), joints.num_frames(), 3);
    for (Eigen::Index f = 0; f < points.rows(); ++f) {
      if (!points.row(f).allFinite()) {
        return InvalidArgumentError(out.source + ": body part " +
                                    std::string(BodyPartName(static_cast<BodyPart>(p))) +
                                    " has a missing sample at frame " + std::to_string(f));
      }
    }
    out.parts[p] = std::move(points);
  }
  return out;
}

Status CropFrames(int start_frame, int end_frame, MotionTrajectories* motion) {
  MotionTrajectories& t = *motion;
  const int last = end_frame < 0 ? t.num_frames - 1 : end_frame;
  if (start_frame > last || last >= t.num_frames) {
    return InvalidArgumentError(t.source + ": frame range " + std::to_string(start_frame) + ".." +
                                std::to_string(last) + " is not inside 0.." +
                                std::to_string(t.num_frames - 1));
  }
  if (start_frame > 0 || last < t.num_frames - 1) {
    const int n = last - start_frame + 1;
    for (auto& part : t.parts) {
      if (part.rows() > 0) part = PointSequence(part.middleRows(start_frame, n));
    }
    t.num_frames = n;
  }
  return Status::Ok();
}

void CountTransitions(const std::vector<int>& symbols, TransitionCounts* counts) {
  for (std::size_t k = 1; k < symbols.size(); ++k) {
    if (symbols[k - 1] != kUnknownSymbol && symbols[k] != kUnknownSymbol) {
      ++(*counts)[{symbols[k - 1], symbols[k]}];
    }
  }
}

int RepairWithTransitions(const PartModel& part, SymbolSequence* sequence) {
  std::vector<int>& s = sequence->symbols;
  // Successors of each symbol with counts, for the P -> X lookups.
  std::unordered_map<int, std::vector<std::pair<int, int>>> successors;
  for (const auto& [arc, count] : part.transitions)
    successors[arc.first].push_back({arc.second, count});
  int repaired = 0;
  for (std::size_t k = 1; k + 1 < s.size(); ++k) {
    if (s[k] != kUnknownSymbol || s[k - 1] == kUnknownSymbol || s[k + 1] == kUnknownSymbol)
      continue;
    auto it = successors.find(s[k - 1]);
    if (it == successors.end()) continue;
    int best = kUnknownSymbol;
    long long best_score = 0;
    for (const auto& [x, count_px] : it->second) {
      auto xn = part.transitions.find({x, s[k + 1]});
      if (xn == part.transitions.end()) continue;
      const long long score = static_cast<long long>(count_px) * xn->second;
      if (score > best_score || (score == best_score && x < best)) {
        best = x;
        best_score = score;
      }
    }
    if (best != kUnknownSymbol) {
      s[k] = best;
      ++repaired;
    }
  }
  return repaired;
}

Status ValidateLibraryOptions(const LibraryOptions& options) {
  if (options.threshold && !(*options.threshold > 0.0 && std::isfinite(*options.threshold))) {
    return InvalidArgumentError("DTW threshold must be positive");
  }
  if (!(options.threshold_quantile >= 0.0 && options.threshold_quantile <= 1.0)) {
    return InvalidArgumentError("threshold quantile must be in [0, 1]");
  }
  if (!(options.merge_factor >= 0.0 && std::isfinite(options.merge_factor))) {
    return InvalidArgumentError("merge factor must be >= 0");
  }
  // The DTW checks on a 3-D probe pair: weights per axis, band >= 0.
  const PointSequence probe = PointSequence::Zero(2, 3);
  MOCAP_RETURN_IF_ERROR(ValidateDtwInput(probe, probe, options.dtw));
  // The segmentation checks on a short probe trajectory.
  const auto segmentation =
      SegmentTrajectory(PointSequence::Zero(3, 3), 100.0, options.segmentation);
  if (!segmentation.ok()) return segmentation.status();
  return Status::Ok();
}

LibraryOptions LiteralLibraryOptions() {
  LibraryOptions options;
  options.segmentation = LiteralSegmentationOptions();
  return options;
}

LibraryOptions DefaultLibraryOptions() {
  LibraryOptions options;
  options.segmentation = DefaultSegmentationOptions();
  // Segments differ a lot in length; raw DTW grows with length, so one
  // threshold would favour short segments.
  options.dtw.normalize_by_length = true;
  return options;
}

const PartModel* MotionLibrary::FindPart(BodyPart part) const {
  for (const PartModel& p : parts_) {
    if (p.part == part) return &p;
  }
  return nullptr;
}

void MotionLibrary::CacheSegmentPoints() {
  std::set<std::string> names;
  for (const MotionTrajectories& m : motions_) {
    for (const LabelInterval& l : m.labels) names.insert(l.name);
  }
  reference_names_.assign(names.begin(), names.end());
  segment_reference_.clear();
  for (const PartModel& part : parts_) {
    std::vector<int> refs;
    for (const LibrarySegment& s : part.segments) {
      // The label covering most of the segment's frames.
      std::map<std::string, int> overlap;
      for (const LabelInterval& l : motions_[s.motion].labels) {
        const int n =
            std::min(l.frames.end, s.frames.end) - std::max(l.frames.begin, s.frames.begin);
        if (n > 0) overlap[l.name] += n;
      }
      int best = -1;
      int best_n = 0;
      for (const auto& [name, n] : overlap) {
        if (n > best_n) {
          best_n = n;
          best = static_cast<int>(
              std::lower_bound(reference_names_.begin(), reference_names_.end(), name) -
              reference_names_.begin());
        }
      }
      refs.push_back(best);
    }
    segment_reference_.push_back(std::move(refs));
  }
  segment_points_.clear();
  for (const PartModel& part : parts_) {
    std::vector<PointSequence> points;
    for (const LibrarySegment& s : part.segments) {
      const PointSequence& all = motions_[s.motion].parts[static_cast<int>(part.part)];
      points.push_back(all.middleRows(s.frames.begin, s.frames.size()));
    }
    segment_points_.push_back(std::move(points));
  }
}

MotionLibrary MotionLibrary::FromParts(std::vector<MotionTrajectories> motions,
                                       LibraryOptions options, std::vector<PartModel> parts) {
  MotionLibrary library;
  library.motions_ = std::move(motions);
  library.options_ = std::move(options);
  library.parts_ = std::move(parts);
  library.CacheSegmentPoints();
  return library;
}

Result<MotionLibrary> MotionLibrary::Build(std::vector<MotionTrajectories> motions,
                                           const LibraryOptions& options) {
  if (motions.empty()) return InvalidArgumentError("no motions to build a library from");
  MOCAP_RETURN_IF_ERROR(ValidateLibraryOptions(options));
  MotionLibrary library;
  library.options_ = options;
  library.motions_ = std::move(motions);

  for (BodyPart part : options.parts) {
    PartModel model;
    model.part = part;
    std::vector<PointSequence> points;
    for (std::size_t m = 0; m < library.motions_.size(); ++m) {
      const PointSequence& trajectory = library.motions_[m].parts[static_cast<int>(part)];
      if (trajectory.rows() == 0) {
        return InvalidArgumentError(library.motions_[m].source + ": has no " +
                                    std::string(BodyPartName(part)) + " trajectory");
      }
      auto segmentation =
          SegmentTrajectory(trajectory, library.motions_[m].frame_rate_hz, options.segmentation);
      if (!segmentation.ok()) {
        return segmentation.status().WithContext(library.motions_[m].source + " " +
                                                 std::string(BodyPartName(part)));
      }
      for (const FrameRange& r : segmentation->Segments()) {
        model.segments.push_back({static_cast<int>(m), r, kUnknownSymbol});
        points.push_back(trajectory.middleRows(r.begin, r.size()));
      }
    }
    if (options.progress) {
      options.progress("clustering " + std::string(BodyPartName(part)) + ": " +
                       std::to_string(points.size()) + " segments");
    }
    DtwPairwise distance(&points, options.dtw);
    if (options.threshold) {
      model.threshold = *options.threshold;
    } else if (points.size() >= 2) {
      MOCAP_ASSIGN_OR_RETURN(model.threshold,
                             ThresholdFromNearestNeighbours(distance, options.threshold_quantile));
      if (!(model.threshold > 0.0)) model.threshold = std::numeric_limits<double>::min();
    } else {
      model.threshold = 1.0;
    }
    MOCAP_ASSIGN_OR_RETURN(Clustering clustering,
                           ClusterItems(distance, {options.clustering, model.threshold}));
    if (options.merge_factor > 0.0) {
      MOCAP_ASSIGN_OR_RETURN(clustering,
                             MergeClustersHierarchical(distance, clustering, Linkage::kAverage,
                                                       options.merge_factor * model.threshold));
    }
    model.num_symbols = clustering.num_clusters;
    for (std::size_t i = 0; i < model.segments.size(); ++i) {
      model.segments[i].symbol = clustering.cluster_of[i];
    }
    for (const std::vector<int>& members : clustering.Members()) {
      model.medoid_of_symbol.push_back(Medoid(distance, members));
    }
    // Training sequences in time order per motion (segments were appended so).
    std::vector<int> sequence;
    int current_motion = -1;
    for (const LibrarySegment& s : model.segments) {
      if (s.motion != current_motion) {
        CountTransitions(sequence, &model.transitions);
        sequence.clear();
        current_motion = s.motion;
      }
      sequence.push_back(s.symbol);
    }
    CountTransitions(sequence, &model.transitions);
    library.parts_.push_back(std::move(model));
  }
  library.CacheSegmentPoints();
  return library;
}

Result<SymbolTable> MotionLibrary::Index(const MotionTrajectories& motion) const {
  SymbolTable table;
  for (std::size_t p = 0; p < parts_.size(); ++p) {
    const PartModel& part = parts_[p];
    const PointSequence& trajectory = motion.parts[static_cast<int>(part.part)];
    if (trajectory.rows() == 0) {
      return InvalidArgumentError(motion.source + ": has no " +
                                  std::string(BodyPartName(part.part)) + " trajectory");
    }
    MOCAP_ASSIGN_OR_RETURN(
        Segmentation segmentation,
        SegmentTrajectory(trajectory, motion.frame_rate_hz, options_.segmentation));
    SymbolSequence sequence;
    sequence.part = part.part;
    for (const FrameRange& r : segmentation.Segments()) {
      const PointSequence query = trajectory.middleRows(r.begin, r.size());
      // Nearest member: a member is only evaluated fully when the threshold
      // query says it can beat the best so far (and the part's threshold).
      // The nearest member per reference (for recognition) and overall; a
      // member is evaluated fully only when it can beat its reference's best.
      constexpr double kInf = std::numeric_limits<double>::infinity();
      std::vector<double> by_reference(reference_names_.size(), kInf);
      double best = kInf;
      int best_symbol = kUnknownSymbol;
      for (std::size_t i = 0; i < part.segments.size(); ++i) {
        const PointSequence& member = segment_points_[p][i];
        const int ref = segment_reference_[p][i];
        const double bound = ref >= 0 ? std::max(by_reference[ref], best) : best;
        if (bound != kInf && !DtwWithin(query, member, bound, options_.dtw)) continue;
        const double d = DtwUnchecked(query, member, options_.dtw);
        if (ref >= 0) by_reference[ref] = std::min(by_reference[ref], d);
        if (d < best) {
          best = d;
          best_symbol = part.segments[i].symbol;
        }
      }
      sequence.reference_distances.push_back(std::move(by_reference));
      sequence.segments.push_back(r);
      sequence.symbols.push_back(best <= part.threshold ? best_symbol : kUnknownSymbol);
      sequence.distances.push_back(best);
    }
    table.parts.push_back(std::move(sequence));
  }
  return table;
}

}  // namespace mocap::analysis
