#include "mocap/core/file_glob.h"

#include <algorithm>
#include <system_error>

namespace mocap {
namespace {

namespace fs = std::filesystem;

bool HasWildcard(std::string_view text) {
  return text.find_first_of("*?") != std::string_view::npos;
}

}  // namespace

bool WildcardMatch(std::string_view pattern, std::string_view name) {
  std::size_t p = 0, n = 0;
  std::size_t star = std::string_view::npos, resume = 0;
  while (n < name.size()) {
    if (p < pattern.size() && (pattern[p] == '?' || pattern[p] == name[n])) {
      ++p;
      ++n;
    } else if (p < pattern.size() && pattern[p] == '*') {
      star = p++;
      resume = n;
    } else if (star != std::string_view::npos) {
      p = star + 1;
      n = ++resume;
    } else {
      return false;
    }
  }
  while (p < pattern.size() && pattern[p] == '*') ++p;
  return p == pattern.size();
}

Result<std::vector<fs::path>> ExpandFileGlob(const std::string& glob) {
  const fs::path pattern(glob);
  const std::string name = pattern.filename().string();
  if (HasWildcard(pattern.parent_path().string())) {
    return InvalidArgumentError("'" + glob + "': wildcards are supported in the file name only");
  }
  if (!HasWildcard(name)) return std::vector<fs::path>{pattern};
  const fs::path dir = pattern.parent_path();
  std::vector<fs::path> matches;
  std::error_code ec;
  for (fs::directory_iterator it(dir.empty() ? fs::path(".") : dir, ec), end; !ec && it != end;
       it.increment(ec)) {
    std::error_code type_ec;
    if (!it->is_regular_file(type_ec)) continue;
    const std::string file = it->path().filename().string();
    if (WildcardMatch(name, file)) matches.push_back(dir / file);
  }
  if (ec)
    return NotFoundError("no files match '" + glob + "' (cannot list its folder: " + ec.message() +
                         ")");
  if (matches.empty()) return NotFoundError("no files match '" + glob + "'");
  std::sort(matches.begin(), matches.end());
  return matches;
}

}  // namespace mocap
