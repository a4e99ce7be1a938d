// What the command line says about a marker file and how it converts one:
// the share of missing samples, the format an output path names, the unit a
// converted file keeps.
#pragma once

#include <filesystem>
#include <optional>
#include <string_view>

#include "mocap/core/motion_file.h"
#include "mocap/reconstruct/marker_files.h"
#include "mocap/reconstruct/marker_trajectories.h"

namespace mocap::reconstruct {

// Share of samples (frame x marker) without a position; 0 when there are
// none.
double MissingFraction(const MarkerTrajectories& trajectories);

// By extension (.trc, .c3d, case-insensitive); nullopt for anything else.
std::optional<MarkerFileFormat> MarkerFileFormatOf(const std::filesystem::path& path);

// The length unit a converted marker file is written in when none is asked
// for: the input's (`input_unit` as its file names it) where that is metres
// or centimetres, else millimetres.
LengthUnit ConvertedMarkerFileUnit(std::string_view input_unit);

}  // namespace mocap::reconstruct
