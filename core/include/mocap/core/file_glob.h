// File-name wildcards expanded by the program itself (a pattern quoted on
// the command line arrives as typed): `*` (any run) and `?` (any one
// character), in the file name part only.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "mocap/core/status.h"

namespace mocap {

// Whether `name` matches `pattern` as a whole.
bool WildcardMatch(std::string_view pattern, std::string_view name);

// The regular files matching `glob`, sorted. A pattern without wildcards is
// returned as it is (existing or not, so that its reader reports it); a
// wildcard in the folder part is an InvalidArgument error, no match a
// NotFound error naming the pattern.
Result<std::vector<std::filesystem::path>> ExpandFileGlob(const std::string& glob);

}  // namespace mocap
