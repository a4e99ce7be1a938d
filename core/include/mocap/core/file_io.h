// Writing output files so that a failure never leaves a half-written file
// under the final name (and never destroys the previous one).
#pragma once

#include <filesystem>
#include <string_view>

#include "mocap/core/status.h"

namespace mocap {

// Writes `content` to "<path>.partial", then renames it over `path`.
Status WriteFileAtomically(const std::filesystem::path& path, std::string_view content);

}  // namespace mocap
