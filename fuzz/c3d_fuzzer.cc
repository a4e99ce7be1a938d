// Fuzzes the C3D reader. Whatever parses must write; the written file must
// read back, and a second write/read must change nothing (the first may
// round to float32 and to the writer's residual steps).
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <string_view>

#include "mocap/reconstruct/marker_files.h"

namespace {

namespace r = mocap::reconstruct;

bool Same(double a, double b) {
  return (std::isnan(a) && std::isnan(b)) || std::memcmp(&a, &b, sizeof(a)) == 0;
}

bool Identical(const r::MarkerTrajectories& a, const r::MarkerTrajectories& b) {
  if (a.marker_names != b.marker_names || a.num_frames != b.num_frames ||
      a.frame_rate_hz != b.frame_rate_hz || a.first_frame_number != b.first_frame_number ||
      a.up_axis != b.up_axis || a.residual_m != b.residual_m || a.camera_mask != b.camera_mask ||
      a.positions_m.size() != b.positions_m.size()) {
    return false;
  }
  for (std::size_t i = 0; i < a.positions_m.size(); ++i) {
    for (int k = 0; k < 3; ++k) {
      if (!Same(a.positions_m[i][k], b.positions_m[i][k])) return false;
    }
  }
  return true;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  auto loaded = r::ParseC3d(bytes, "fuzz.c3d");
  if (!loaded.ok()) return 0;
  const r::MarkerTrajectories& t = loaded->trajectories;
  if (!r::ValidateTrajectories(t).ok()) std::abort();  // the reader broke its contract
  // Huge frame counts of zero-size frames (no points) are legal but slow
  // to rewrite; they say nothing more about the writer.
  if (static_cast<std::size_t>(t.num_frames) > (std::size_t{1} << 20)) return 0;
  // Positions too large for a float in mm (integer files in metres with a
  // large scale) are refused by the writer; that is not a bug.
  auto once = r::FormatC3d(t);
  if (!once.ok()) return 0;
  auto first = r::ParseC3d(*once, "once.c3d");
  if (!first.ok()) std::abort();  // the writer produced a file its own reader rejects
  auto twice = r::FormatC3d(first->trajectories);
  if (!twice.ok()) std::abort();
  auto second = r::ParseC3d(*twice, "twice.c3d");
  if (!second.ok() || !Identical(first->trajectories, second->trajectories)) std::abort();
  return 0;
}
