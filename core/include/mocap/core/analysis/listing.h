// Views of analysis results for the command line and reports: symbol
// sequences as text and JSON, the part models of a library, recognitions.
// Frames in the JSON are inclusive ranges counted as in the source file
// (`frame_offset` added back where a command read a cut of it).
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "mocap/core/analysis/motion_library.h"
#include "mocap/core/analysis/recognition.h"
#include "mocap/core/analysis/segmentation.h"

namespace mocap::analysis {

// "3 ? 5": the symbols, spaces between them, unknown as "?".
std::string SymbolSequenceText(const SymbolSequence& sequence);
// [{begin_frame, end_frame, symbol}] per segment, symbol "?" where unknown.
nlohmann::json SymbolSequenceJson(const SymbolSequence& sequence, int frame_offset);

// [{part, segments, primitives, threshold, transitions}] per part model.
nlohmann::json PartModelsJson(const MotionLibrary& library);

// "  left_wrist     52 segments   11 primitives  T=0.0831\n" per part model.
std::string PartModelsText(const MotionLibrary& library);

// {breakpoints, segments, velocity_candidates, after_variance_check,
// options: {zero_velocity_tolerance_m_per_s, smoothing_window_frames,
// variance_threshold_m2, spatial_check, spatial_match}}.
nlohmann::json SegmentationJson(const Segmentation& segmentation,
                                const SegmentationOptions& options);

// {intervals: [{start_frame, end_frame, label}], boundaries: [{start_frame,
// end_frame}]}.
nlohmann::json RecognitionJson(const Recognition& recognition, int frame_offset);

// Repairs every part's unknowns with its transition graph (Fig. 8); every
// part of `table` must be a part of the library.
void RepairTable(const MotionLibrary& library, SymbolTable* table);

// The label of the library motion at the middle frame of `hit` ("" where
// the motion is unlabelled).
std::string SearchHitLabel(const MotionLibrary& library, const SearchHit& hit);

}  // namespace mocap::analysis
