// Fuzzes the TRC reader. Whatever parses must write and read back to the
// very same doubles (the writer's shortest decimals are exact).
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <string_view>

#include "mocap/reconstruct/marker_files.h"

namespace {

bool Same(double a, double b) {
  return (std::isnan(a) && std::isnan(b)) || std::memcmp(&a, &b, sizeof(a)) == 0;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  auto loaded = mocap::reconstruct::ParseTrc(text, "fuzz.trc");
  if (!loaded.ok()) return 0;
  const mocap::reconstruct::MarkerTrajectories& t = loaded->trajectories;
  if (!mocap::reconstruct::ValidateTrajectories(t).ok()) std::abort();  // reader broke its contract
  auto written = mocap::reconstruct::FormatTrc(t);
  // Only names the reader accepted but cannot be written (none expected) or
  // a non-finite first time (an empty Time cell with a huge frame number)
  // may refuse.
  if (!written.ok()) return 0;
  auto back = mocap::reconstruct::ParseTrc(*written, "rewritten.trc");
  if (!back.ok()) std::abort();  // the writer produced a file its own reader rejects
  const mocap::reconstruct::MarkerTrajectories& b = back->trajectories;
  if (b.marker_names != t.marker_names || b.num_frames != t.num_frames ||
      b.frame_rate_hz != t.frame_rate_hz || b.first_frame_number != t.first_frame_number ||
      !Same(b.first_time_s, t.first_time_s)) {
    std::abort();
  }
  for (std::size_t i = 0; i < t.positions_m.size(); ++i) {
    for (int k = 0; k < 3; ++k) {
      if (!Same(t.positions_m[i][k], b.positions_m[i][k])) std::abort();
    }
  }
  return 0;
}
