#include "mocap/core/analysis/listing.h"

#include <cstdio>

#include "mocap/core/analysis/labels.h"

namespace mocap::analysis {

std::string SymbolSequenceText(const SymbolSequence& sequence) {
  std::string out;
  for (int symbol : sequence.symbols) {
    out += (out.empty() ? "" : " ") +
           (symbol == kUnknownSymbol ? std::string("?") : std::to_string(symbol));
  }
  return out;
}

nlohmann::json SymbolSequenceJson(const SymbolSequence& sequence, int frame_offset) {
  nlohmann::json symbols = nlohmann::json::array();
  for (std::size_t k = 0; k < sequence.symbols.size(); ++k) {
    const int symbol = sequence.symbols[k];
    symbols.push_back(
        {{"begin_frame", sequence.segments[k].begin + frame_offset},
         {"end_frame", sequence.segments[k].end - 1 + frame_offset},
         {"symbol", symbol == kUnknownSymbol ? nlohmann::json("?") : nlohmann::json(symbol)}});
  }
  return symbols;
}

nlohmann::json PartModelsJson(const MotionLibrary& library) {
  nlohmann::json parts = nlohmann::json::array();
  for (const PartModel& p : library.parts()) {
    parts.push_back({{"part", std::string(BodyPartName(p.part))},
                     {"segments", p.segments.size()},
                     {"primitives", p.num_symbols},
                     {"threshold", p.threshold},
                     {"transitions", p.transitions.size()}});
  }
  return parts;
}

std::string PartModelsText(const MotionLibrary& library) {
  std::string text;
  for (const PartModel& p : library.parts()) {
    char line[160];
    std::snprintf(line, sizeof(line), "  %-12s %5d segments %4d primitives  T=%.4g\n",
                  std::string(BodyPartName(p.part)).c_str(), static_cast<int>(p.segments.size()),
                  p.num_symbols, p.threshold);
    text += line;
  }
  return text;
}

nlohmann::json SegmentationJson(const Segmentation& segmentation,
                                const SegmentationOptions& options) {
  nlohmann::json j;
  j["breakpoints"] = segmentation.breakpoints;
  j["segments"] = static_cast<int>(segmentation.breakpoints.size()) - 1;
  j["velocity_candidates"] = segmentation.num_velocity_candidates;
  j["after_variance_check"] = segmentation.num_after_variance_check;
  j["options"] = {
      {"zero_velocity_tolerance_m_per_s", options.zero_velocity_tolerance_m_per_s},
      {"smoothing_window_frames", options.smoothing_window_frames},
      {"variance_threshold_m2", options.variance_threshold_m2},
      {"spatial_check", options.spatial_check},
      {"spatial_match", std::string(SpatialMatchName(options.spatial_match))},
  };
  return j;
}

nlohmann::json RecognitionJson(const Recognition& recognition, int frame_offset) {
  nlohmann::json j;
  j["intervals"] = nlohmann::json::array();
  for (const RecognizedInterval& i : recognition.intervals) {
    j["intervals"].push_back({{"start_frame", i.frames.begin + frame_offset},
                              {"end_frame", i.frames.end - 1 + frame_offset},
                              {"label", i.label}});
  }
  j["boundaries"] = nlohmann::json::array();
  for (const FrameRange& b : recognition.boundaries) {
    j["boundaries"].push_back(
        {{"start_frame", b.begin + frame_offset}, {"end_frame", b.end - 1 + frame_offset}});
  }
  return j;
}

void RepairTable(const MotionLibrary& library, SymbolTable* table) {
  for (SymbolSequence& s : table->parts) {
    const PartModel* model = library.FindPart(s.part);
    MOCAP_CHECK(model != nullptr, "the table's parts come from the library's Index");
    RepairWithTransitions(*model, &s);
  }
}

std::string SearchHitLabel(const MotionLibrary& library, const SearchHit& hit) {
  const MotionTrajectories& m = library.motions()[hit.motion];
  const std::vector<std::string> labels = LabelPerFrame(m.labels, m.num_frames);
  return labels.empty() ? "" : labels[(hit.frames.begin + hit.frames.end - 1) / 2];
}

}  // namespace mocap::analysis
