#include "mocap/testing/shared_data.h"

#include <cstdlib>

namespace mocap::testing {

std::optional<std::filesystem::path> SharedDataFile(const std::string& relative) {
  const char* dir = std::getenv("MOCAP_SHARED_DIR");
  const std::filesystem::path base = dir != nullptr ? dir : "../shared";
  std::filesystem::path path = base / "data" / relative;
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) return std::nullopt;
  return path;
}

}  // namespace mocap::testing
