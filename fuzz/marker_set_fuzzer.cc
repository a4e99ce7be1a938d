// Fuzzes the marker-set file reader. Whatever parses must validate and
// format, and the formatted text must parse back to the same set (to
// rounding: the file holds millimetres, memory metres, and the reader
// normalises quaternions).
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <string_view>

#include "mocap/reconstruct/marker_set.h"

namespace {

using namespace mocap;
using namespace mocap::reconstruct;

void Near(double a, double b) {
  if (!(std::abs(a - b) <= 1e-12 * std::max(1.0, std::abs(a)))) std::abort();
}

void Same(const MarkerSet& a, const MarkerSet& b) {
  if (a.name != b.name || a.up_axis != b.up_axis ||
      a.skeleton.bone_axis() != b.skeleton.bone_axis() || a.skeleton.size() != b.skeleton.size() ||
      a.markers.size() != b.markers.size()) {
    std::abort();
  }
  for (int s = 0; s < a.skeleton.size(); ++s) {
    const Segment& x = a.skeleton.segment(SegmentIndex(s));
    const Segment& y = b.skeleton.segment(SegmentIndex(s));
    if (x.name != y.name || x.parent != y.parent || x.end_site != y.end_site) std::abort();
    Near(x.bone_length_m, y.bone_length_m);
    for (int k = 0; k < 3; ++k) {
      Near(x.parent_from_segment_base.translation_m()(k), y.parent_from_segment_base.translation_m()(k));
    }
    if (x.parent_from_segment_base.rotation().angularDistance(y.parent_from_segment_base.rotation()) >
        1e-9) {
      std::abort();
    }
  }
  for (std::size_t m = 0; m < a.markers.size(); ++m) {
    const MarkerModel& x = a.markers[m];
    const MarkerModel& y = b.markers[m];
    if (x.name != y.name || x.segment != y.segment) std::abort();
    for (int k = 0; k < 3; ++k) Near(x.offset_in_segment_m(k), y.offset_in_segment_m(k));
    Near(x.diameter_m, y.diameter_m);
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  auto parsed = ParseMarkerSet(text, "fuzz.yaml");
  if (!parsed.ok()) {
    // Errors name the file.
    if (parsed.status().message().rfind("fuzz.yaml", 0) != 0) std::abort();
    return 0;
  }
  if (!ValidateMarkerSet(*parsed).ok()) std::abort();
  auto formatted = FormatMarkerSet(*parsed);
  if (!formatted.ok()) std::abort();  // a set that parsed must format
  auto again = ParseMarkerSet(*formatted, "fuzz.yaml");
  if (!again.ok()) std::abort();
  Same(*parsed, *again);
  // The model's queries must not crash on whatever the file allowed.
  (void)parsed->BasePositionsM();
  (void)parsed->MarkersBySegment();
  (void)parsed->SmallestSpacingM();
  return 0;
}
