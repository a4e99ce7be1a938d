// Point sequences as CSV (what `mocap dtw` compares): one point per row,
// one column per dimension, commas between values (spaces around them
// allowed). A first line that starts with a letter and is not a number
// ("x,y,z", not "nan,...") is a header and skipped; blank lines are skipped.
// Errors name file:line and the column.
#pragma once

#include <filesystem>
#include <string_view>

#include "mocap/core/analysis/dtw.h"
#include "mocap/core/status.h"

namespace mocap::analysis {

Result<PointSequence> ReadPointCsv(const std::filesystem::path& path);
// The same from text; `file_name` is for messages.
Result<PointSequence> ParsePointCsv(std::string_view text, std::string_view file_name);

}  // namespace mocap::analysis
