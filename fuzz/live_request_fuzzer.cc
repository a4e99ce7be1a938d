// The live console's parsers of what a browser sends: query strings,
// cookies, Origin/Host, request paths and take names. Besides not crashing,
// what they accept must stay inside the served folders and be a name.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <string_view>

#include "mocap/live/live_server.h"
#include "mocap/live/live_station.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  (void)mocap::live::QueryValue(text, "token");
  (void)mocap::live::CookieValue(text, "mocap_token");
  const std::size_t half = text.size() / 2;
  (void)mocap::live::OriginMatchesHost(text.substr(0, half), text.substr(half));
  const std::string safe = mocap::live::SafeRelativePath(text);
  if (!safe.empty()) {
    // Never absolute; every part a name (not empty, ".", ".." or with a
    // backslash, colon or NUL).
    if (safe.front() == '/') std::abort();
    std::size_t start = 0;
    while (start <= safe.size()) {
      const std::size_t slash = std::min(safe.find('/', start), safe.size());
      const std::string part = safe.substr(start, slash - start);
      if (part.empty() || part == "." || part == ".." ||
          part.find_first_of(std::string_view("\\:\0", 3)) != std::string::npos) {
        std::abort();
      }
      start = slash + 1;
    }
    (void)mocap::live::ContentTypeOf(safe);
  }
  if (mocap::live::ValidateTakeName(text).ok()) {
    if (text.find('/') != std::string_view::npos || text.front() == '.' || text.size() > 64) {
      std::abort();
    }
  }
  return 0;
}
