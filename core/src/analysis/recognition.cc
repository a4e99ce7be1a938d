#include "mocap/core/analysis/recognition.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>

#include "mocap/core/analysis/labels.h"

namespace mocap::analysis {
namespace {

constexpr char kUnknown[] = "unknown";

// Per-frame symbols of a training motion for one part.
std::vector<int> TrainingSymbolsPerFrame(const PartModel& part, int motion, int num_frames) {
  std::vector<int> out(num_frames, kUnknownSymbol);
  for (const LibrarySegment& s : part.segments) {
    if (s.motion != motion) continue;
    for (int f = s.frames.begin; f < s.frames.end && f < num_frames; ++f) out[f] = s.symbol;
  }
  return out;
}

std::vector<int> SymbolsPerFrame(const SymbolSequence& sequence, int num_frames) {
  std::vector<int> out(num_frames, kUnknownSymbol);
  for (std::size_t k = 0; k < sequence.segments.size(); ++k) {
    for (int f = std::max(0, sequence.segments[k].begin);
         f < sequence.segments[k].end && f < num_frames; ++f) {
      out[f] = sequence.symbols[k];
    }
  }
  return out;
}

// Merges runs of equal labels into intervals.
std::vector<RecognizedInterval> ToIntervals(const std::vector<std::string>& labels) {
  std::vector<RecognizedInterval> out;
  for (int f = 0; f < static_cast<int>(labels.size()); ++f) {
    if (!out.empty() && out.back().label == labels[f]) {
      out.back().frames.end = f + 1;
    } else {
      out.push_back({{f, f + 1}, labels[f]});
    }
  }
  return out;
}

// Absorbs intervals shorter than min_frames into the longer neighbour.
void MergeShortIntervals(std::vector<RecognizedInterval>* intervals, int min_frames) {
  bool changed = true;
  while (changed && intervals->size() > 1) {
    changed = false;
    std::size_t shortest = intervals->size();
    for (std::size_t i = 0; i < intervals->size(); ++i) {
      if ((*intervals)[i].frames.size() < min_frames &&
          (shortest == intervals->size() ||
           (*intervals)[i].frames.size() < (*intervals)[shortest].frames.size())) {
        shortest = i;
      }
    }
    if (shortest == intervals->size()) break;
    auto& v = *intervals;
    const bool has_left = shortest > 0;
    const bool has_right = shortest + 1 < v.size();
    std::size_t into = has_left ? shortest - 1 : shortest + 1;
    if (has_left && has_right && v[shortest + 1].frames.size() > v[shortest - 1].frames.size()) {
      into = shortest + 1;
    }
    v[into].frames.begin = std::min(v[into].frames.begin, v[shortest].frames.begin);
    v[into].frames.end = std::max(v[into].frames.end, v[shortest].frames.end);
    v.erase(v.begin() + static_cast<long>(shortest));
    // Neighbours with the same label join.
    for (std::size_t i = 1; i < v.size();) {
      if (v[i].label == v[i - 1].label) {
        v[i - 1].frames.end = v[i].frames.end;
        v.erase(v.begin() + static_cast<long>(i));
      } else {
        ++i;
      }
    }
    changed = true;
  }
}

}  // namespace

std::string_view RecognitionMethodName(RecognitionMethod method) {
  switch (method) {
    case RecognitionMethod::kLiteral:
      return "literal";
    case RecognitionMethod::kWindowedLikelihood:
      return "windowed-likelihood";
    case RecognitionMethod::kNearestReference:
      return "nearest-reference";
  }
  return "?";
}

std::vector<std::string> Recognition::PerFrame(int num_frames) const {
  std::vector<std::string> out(static_cast<std::size_t>(std::max(0, num_frames)), kUnknown);
  for (const RecognizedInterval& i : intervals) {
    for (int f = std::max(0, i.frames.begin); f < std::min(num_frames, i.frames.end); ++f) {
      out[f] = i.label;
    }
  }
  return out;
}

std::vector<std::string> ReferenceNames(const MotionLibrary& library) {
  return library.reference_names();
}

namespace {

// A body part used for recognition: the library's model and the input's sequence.
using UsedPart = std::pair<const PartModel*, SymbolSequence*>;
// Training frames of each symbol under each reference label: [part][label][symbol].
using SymbolCounts = std::vector<std::vector<std::vector<double>>>;

// The parts of `table` that `options` selects, each with its library model.
Result<std::vector<UsedPart>> SelectParts(const MotionLibrary& library, SymbolTable& table,
                                          const RecognitionOptions& options) {
  std::vector<UsedPart> used;
  for (SymbolSequence& sequence : table.parts) {
    const bool wanted =
        options.parts.empty() ||
        std::find(options.parts.begin(), options.parts.end(), sequence.part) != options.parts.end();
    if (!wanted) continue;
    const PartModel* model = library.FindPart(sequence.part);
    if (model == nullptr) {
      return InvalidArgumentError("the library has no model of body part " +
                                  std::string(BodyPartName(sequence.part)));
    }
    used.push_back({model, &sequence});
  }
  for (BodyPart p : options.parts) {
    if (library.FindPart(p) == nullptr) {
      return InvalidArgumentError("the library has no model of body part " +
                                  std::string(BodyPartName(p)));
    }
  }
  if (used.empty()) return InvalidArgumentError("no body parts to recognise with");
  return used;
}

SymbolCounts TrainingSymbolCounts(const MotionLibrary& library, const std::vector<UsedPart>& used,
                                  const std::vector<std::string>& references) {
  const int num_labels = static_cast<int>(references.size());
  SymbolCounts counts(used.size());
  for (std::size_t p = 0; p < used.size(); ++p) {
    const PartModel& model = *used[p].first;
    counts[p].assign(num_labels, std::vector<double>(model.num_symbols, 0.0));
    for (std::size_t m = 0; m < library.motions().size(); ++m) {
      const MotionTrajectories& motion = library.motions()[m];
      const std::vector<int> symbols =
          TrainingSymbolsPerFrame(model, static_cast<int>(m), motion.num_frames);
      const std::vector<std::string> labels = LabelPerFrame(motion.labels, motion.num_frames);
      for (int f = 0; f < motion.num_frames; ++f) {
        if (labels[f].empty() || symbols[f] == kUnknownSymbol) continue;
        const int l = static_cast<int>(
            std::lower_bound(references.begin(), references.end(), labels[f]) - references.begin());
        counts[p][l][symbols[f]] += 1.0;
      }
    }
  }
  return counts;
}

// kLiteral: per frame, a vote per part for each reference that has seen its symbol.
void LabelByVotes(const std::vector<UsedPart>& used, const SymbolCounts& counts,
                  const std::vector<std::vector<int>>& input_symbols,
                  const std::vector<std::string>& references, std::vector<std::string>& per_frame) {
  const int num_labels = static_cast<int>(references.size());
  const int num_frames = static_cast<int>(per_frame.size());
  for (int f = 0; f < num_frames; ++f) {
    std::vector<int> votes(num_labels, 0);
    for (std::size_t p = 0; p < used.size(); ++p) {
      const int s = input_symbols[p][f];
      if (s < 0 || s >= used[p].first->num_symbols) continue;
      for (int l = 0; l < num_labels; ++l) votes[l] += counts[p][l][s] > 0 ? 1 : 0;
    }
    const int best = static_cast<int>(std::max_element(votes.begin(), votes.end()) - votes.begin());
    const int top = votes[best];
    if (top > 0 && std::count(votes.begin(), votes.end(), top) == 1)
      per_frame[f] = references[best];
  }
}

// kNearestReference: mean over parts of distance / threshold, per frame and reference.
Result<std::vector<std::vector<double>>> ReferenceCostPerFrame(const std::vector<UsedPart>& used,
                                                               int num_frames, int num_labels,
                                                               const RecognitionOptions& options) {
  std::vector<std::vector<double>> cost(num_frames, std::vector<double>(num_labels, 0.0));
  for (std::size_t p = 0; p < used.size(); ++p) {
    const SymbolSequence& sequence = *used[p].second;
    if (sequence.reference_distances.size() != sequence.segments.size()) {
      return InvalidArgumentError(
          "symbol table lacks reference distances (index it with "
          "this library)");
    }
    const double threshold = used[p].first->threshold;
    for (std::size_t k = 0; k < sequence.segments.size(); ++k) {
      const auto& d = sequence.reference_distances[k];
      // Neighbouring segments share their boundary frame; the later one
      // owns it (as SymbolAt), so no frame counts twice.
      const int first = k > 0 ? std::max(sequence.segments[k].begin, sequence.segments[k - 1].end)
                              : sequence.segments[k].begin;
      for (int f = first; f < std::min(num_frames, sequence.segments[k].end); ++f) {
        for (int l = 0; l < num_labels; ++l) {
          // A reference without segments of this part costs as much as an
          // unknown.
          cost[f][l] +=
              std::min(std::isfinite(d[l]) ? d[l] / threshold : options.unknown_distance * 2,
                       options.unknown_distance * 2) /
              used.size();
        }
      }
    }
  }
  return cost;
}

// kNearestReference: per frame, the reference of least mean cost over the
// centred window, if that cost is within options.unknown_distance.
Status LabelByNearestReference(const std::vector<UsedPart>& used, double frame_rate_hz,
                               const RecognitionOptions& options,
                               const std::vector<std::string>& references,
                               std::vector<std::string>& per_frame) {
  const int num_labels = static_cast<int>(references.size());
  const int num_frames = static_cast<int>(per_frame.size());
  MOCAP_ASSIGN_OR_RETURN(const std::vector<std::vector<double>> cost,
                         ReferenceCostPerFrame(used, num_frames, num_labels, options));
  const int half = std::max(0, static_cast<int>(std::lround(options.window_s * frame_rate_hz / 2)));
  std::vector<std::vector<double>> prefix(num_frames + 1, std::vector<double>(num_labels, 0.0));
  for (int f = 0; f < num_frames; ++f) {
    for (int l = 0; l < num_labels; ++l) prefix[f + 1][l] = prefix[f][l] + cost[f][l];
  }
  for (int f = 0; f < num_frames; ++f) {
    const int a = std::max(0, f - half);
    const int b = std::min(num_frames, f + half + 1);
    int best = 0;
    for (int l = 1; l < num_labels; ++l) {
      if (prefix[b][l] - prefix[a][l] < prefix[b][best] - prefix[a][best]) best = l;
    }
    const double mean = (prefix[b][best] - prefix[a][best]) / (b - a);
    if (mean <= options.unknown_distance) per_frame[f] = references[best];
  }
  return Status::Ok();
}

// The likelihood method: log P(symbol | label), Laplace-smoothed, summed over
// parts per frame and over a centred window; frames whose window has no
// known symbol stay unknown.
void LabelByLikelihood(const std::vector<UsedPart>& used, const SymbolCounts& counts,
                       const std::vector<std::vector<int>>& input_symbols, double frame_rate_hz,
                       const RecognitionOptions& options,
                       const std::vector<std::string>& references,
                       std::vector<std::string>& per_frame) {
  const int num_labels = static_cast<int>(references.size());
  const int num_frames = static_cast<int>(per_frame.size());
  std::vector<std::vector<double>> frame_score(num_frames, std::vector<double>(num_labels, 0.0));
  std::vector<int> known(num_frames, 0);
  for (std::size_t p = 0; p < used.size(); ++p) {
    const int num_symbols = used[p].first->num_symbols;
    std::vector<std::vector<double>> log_p(num_labels, std::vector<double>(num_symbols, 0.0));
    for (int l = 0; l < num_labels; ++l) {
      double total = 0.0;
      for (double c : counts[p][l]) total += c;
      for (int s = 0; s < num_symbols; ++s) {
        log_p[l][s] = std::log((counts[p][l][s] + 1.0) / (total + num_symbols));
      }
    }
    for (int f = 0; f < num_frames; ++f) {
      const int s = input_symbols[p][f];
      if (s < 0 || s >= num_symbols) continue;
      ++known[f];
      for (int l = 0; l < num_labels; ++l) frame_score[f][l] += log_p[l][s];
    }
  }
  // Centred window sums via prefix sums.
  const int half = std::max(0, static_cast<int>(std::lround(options.window_s * frame_rate_hz / 2)));
  std::vector<std::vector<double>> prefix(num_frames + 1, std::vector<double>(num_labels, 0.0));
  std::vector<int> known_prefix(num_frames + 1, 0);
  for (int f = 0; f < num_frames; ++f) {
    for (int l = 0; l < num_labels; ++l) prefix[f + 1][l] = prefix[f][l] + frame_score[f][l];
    known_prefix[f + 1] = known_prefix[f] + known[f];
  }
  for (int f = 0; f < num_frames; ++f) {
    const int a = std::max(0, f - half);
    const int b = std::min(num_frames, f + half + 1);
    if (known_prefix[b] - known_prefix[a] == 0) continue;
    int best = 0;
    for (int l = 1; l < num_labels; ++l) {
      if (prefix[b][l] - prefix[a][l] > prefix[b][best] - prefix[a][best]) best = l;
    }
    per_frame[f] = references[best];
  }
}

// Boundaries: frames where >= 2 parts (all, if fewer) still have unknown symbols.
std::vector<FrameRange> UnknownSymbolBoundaries(const std::vector<std::vector<int>>& input_symbols,
                                                int num_frames) {
  std::vector<FrameRange> boundaries;
  std::vector<int> unknown_parts(num_frames, 0);
  for (const auto& symbols : input_symbols) {
    for (int f = 0; f < num_frames; ++f) unknown_parts[f] += symbols[f] == kUnknownSymbol ? 1 : 0;
  }
  const int needed = std::min<int>(2, static_cast<int>(input_symbols.size()));
  for (int f = 0; f < num_frames; ++f) {
    if (unknown_parts[f] < needed) continue;
    if (!boundaries.empty() && boundaries.back().end == f) {
      boundaries.back().end = f + 1;
    } else {
      boundaries.push_back({f, f + 1});
    }
  }
  return boundaries;
}

}  // namespace

Result<Recognition> Recognize(const MotionLibrary& library, SymbolTable table, int num_frames,
                              double frame_rate_hz, const RecognitionOptions& options) {
  if (num_frames < 1) return InvalidArgumentError("motion has no frames");
  if (!(frame_rate_hz > 0.0)) return InvalidArgumentError("frame rate must be positive");
  if (!(options.window_s > 0.0) || !(options.min_interval_s >= 0.0)) {
    return InvalidArgumentError("window must be positive and minimum interval >= 0");
  }
  const std::vector<std::string> references = ReferenceNames(library);
  if (references.empty()) {
    return FailedPreconditionError("the library has no labelled motions to recognise against");
  }
  MOCAP_ASSIGN_OR_RETURN(const std::vector<UsedPart> used, SelectParts(library, table, options));
  if (options.repair) {
    for (auto& [model, sequence] : used) RepairWithTransitions(*model, sequence);
  }
  const SymbolCounts counts = TrainingSymbolCounts(library, used, references);
  std::vector<std::vector<int>> input_symbols;
  for (auto& [model, sequence] : used)
    input_symbols.push_back(SymbolsPerFrame(*sequence, num_frames));

  std::vector<std::string> per_frame(num_frames, kUnknown);
  if (options.method == RecognitionMethod::kLiteral) {
    LabelByVotes(used, counts, input_symbols, references, per_frame);
  } else if (options.method == RecognitionMethod::kNearestReference) {
    MOCAP_RETURN_IF_ERROR(
        LabelByNearestReference(used, frame_rate_hz, options, references, per_frame));
  } else {
    LabelByLikelihood(used, counts, input_symbols, frame_rate_hz, options, references, per_frame);
  }

  Recognition out;
  out.intervals = ToIntervals(per_frame);
  MergeShortIntervals(&out.intervals,
                      static_cast<int>(std::lround(options.min_interval_s * frame_rate_hz)));
  out.boundaries = UnknownSymbolBoundaries(input_symbols, num_frames);
  return out;
}

Result<std::vector<SearchHit>> Search(const MotionLibrary& library, const SymbolTable& query,
                                      int query_frames, int top_k) {
  if (query_frames < 1) return InvalidArgumentError("query has no frames");
  if (top_k < 1) return InvalidArgumentError("top must be >= 1");
  // Query histograms per part (frames per symbol).
  std::vector<std::pair<const PartModel*, std::map<int, int>>> parts;
  for (const SymbolSequence& sequence : query.parts) {
    const PartModel* model = library.FindPart(sequence.part);
    if (model == nullptr) continue;
    std::map<int, int> histogram;
    for (int s : SymbolsPerFrame(sequence, query_frames)) {
      if (s != kUnknownSymbol) ++histogram[s];
    }
    parts.push_back({model, std::move(histogram)});
  }
  if (parts.empty()) return InvalidArgumentError("query shares no body part with the library");
  const int step = std::max(1, query_frames / 4);
  std::vector<SearchHit> candidates;
  for (std::size_t m = 0; m < library.motions().size(); ++m) {
    const int n = library.motions()[m].num_frames;
    std::vector<std::vector<int>> symbols;
    for (const auto& [model, histogram] : parts) {
      symbols.push_back(TrainingSymbolsPerFrame(*model, static_cast<int>(m), n));
    }
    const int window = std::min(query_frames, n);
    for (int begin = 0; begin + window <= n; begin += step) {
      double score = 0.0;
      for (std::size_t p = 0; p < parts.size(); ++p) {
        std::map<int, int> window_histogram;
        for (int f = begin; f < begin + window; ++f) {
          if (symbols[p][f] != kUnknownSymbol) ++window_histogram[symbols[p][f]];
        }
        int overlap = 0;
        for (const auto& [s, c] : parts[p].second) {
          auto it = window_histogram.find(s);
          if (it != window_histogram.end()) overlap += std::min(c, it->second);
        }
        score += static_cast<double>(overlap) / query_frames;
      }
      candidates.push_back({static_cast<int>(m), {begin, begin + window}, score / parts.size()});
      if (begin + window == n) break;
      // The last window ends at the motion's end, so no frames are left out.
      if (begin + step + window > n) begin = n - window - step;
    }
  }
  std::stable_sort(candidates.begin(), candidates.end(),
                   [](const SearchHit& a, const SearchHit& b) { return a.score > b.score; });
  std::vector<SearchHit> hits;
  for (const SearchHit& c : candidates) {
    const bool overlaps = std::any_of(hits.begin(), hits.end(), [&](const SearchHit& h) {
      return h.motion == c.motion && h.frames.begin < c.frames.end && c.frames.begin < h.frames.end;
    });
    if (overlaps) continue;
    hits.push_back(c);
    if (static_cast<int>(hits.size()) == top_k) break;
  }
  return hits;
}

}  // namespace mocap::analysis
