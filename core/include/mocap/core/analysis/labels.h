// Exercise labels for training and evaluation.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "mocap/core/analysis/motion_library.h"
#include "mocap/core/status.h"

namespace mocap::analysis {

// The CMU "mocap6" format of ../shared/data/cmu_calisthenics: whitespace-
// separated integers, label t covering frames [t*N, t*N + N), value k naming
// line k (1-based) of the names file. The labels must cover the motion
// exactly: ceil(num_frames / N) of them.
Result<std::vector<LabelInterval>> ReadFrameLabels(const std::filesystem::path& labels_path,
                                                   const std::filesystem::path& names_path,
                                                   int frames_per_label, int num_frames);

// CSV rows `start_frame,end_frame,name` (end inclusive, 0-based frames), an
// optional header line starting with a letter. Intervals must lie inside the
// motion and not overlap; frames not covered are unlabelled.
Result<std::vector<LabelInterval>> ReadLabelCsv(const std::filesystem::path& path, int num_frames);
// The same from text; `file_name` is used in error messages only.
Result<std::vector<LabelInterval>> ParseLabelCsv(std::string_view text, std::string_view file_name,
                                                 int num_frames);

// Per-frame label names ("" where unlabelled).
std::vector<std::string> LabelPerFrame(const std::vector<LabelInterval>& labels, int num_frames);

}  // namespace mocap::analysis
