// Fuzzes the calibration file readers: the rig file, the wand file and the
// L-frame file (byte 0 picks which). Whatever parses must format, and the
// formatted text must parse back to the same values (to rounding: the reader
// normalises quaternions and converts millimetres to metres; prop files keep
// lengths to the nanometre).
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <string_view>

#include "mocap/calib/rig.h"
#include "mocap/calib/wand.h"

namespace {

using namespace mocap::calib;

void Near(double a, double b) {
  if (!(std::abs(a - b) <= 1e-12 * std::max(1.0, std::abs(a)))) std::abort();
}

// Prop files (wand, L-frame) write millimetres rounded to the nanometre, so
// lengths read back within half a nanometre.
void NearLength(double a_m, double b_m) {
  if (!(std::abs(a_m - b_m) <= 0.5e-9 + 1e-12 * std::abs(a_m))) std::abort();
}

void Same(const Rig& a, const Rig& b) {
  if (a.cameras.size() != b.cameras.size() || a.up_axis != b.up_axis || a.provenance != b.provenance ||
      a.quality.size() != b.quality.size()) {
    std::abort();
  }
  for (std::size_t i = 0; i < a.cameras.size(); ++i) {
    const RigCamera& x = a.cameras[i];
    const RigCamera& y = b.cameras[i];
    if (x.id != y.id || x.model.width_px() != y.model.width_px() || x.model.height_px() != y.model.height_px()) {
      std::abort();
    }
    Near(x.model.intrinsics().fx_px, y.model.intrinsics().fx_px);
    Near(x.model.intrinsics().cx_px, y.model.intrinsics().cx_px);
    Near(x.model.distortion().k1, y.model.distortion().k1);
    Near(x.model.distortion().k6, y.model.distortion().k6);
    for (int k = 0; k < 3; ++k) Near(x.cam_from_world.translation_m()(k), y.cam_from_world.translation_m()(k));
    Near(x.cam_from_world.rotation().w(), y.cam_from_world.rotation().w());
    Near(x.cam_from_world.rotation().x(), y.cam_from_world.rotation().x());
  }
}

void Same(const WandGeometry& a, const WandGeometry& b) {
  if (a.name != b.name || a.marker_positions_m.size() != b.marker_positions_m.size()) std::abort();
  for (std::size_t i = 0; i < a.marker_positions_m.size(); ++i) {
    NearLength(a.marker_positions_m[i], b.marker_positions_m[i]);
  }
  NearLength(a.marker_diameter_m, b.marker_diameter_m);
}

void Same(const LFrameGeometry& a, const LFrameGeometry& b) {
  if (a.name != b.name || a.markers_m.size() != b.markers_m.size()) std::abort();
  for (std::size_t i = 0; i < a.markers_m.size(); ++i) {
    for (int k = 0; k < 3; ++k) NearLength(a.markers_m[i](k), b.markers_m[i](k));
  }
  NearLength(a.marker_diameter_m, b.marker_diameter_m);
}

template <typename Parse, typename Format>
void RoundTrip(std::string_view text, Parse parse, Format format) {
  auto parsed = parse(text);
  if (!parsed.ok()) return;
  auto again = parse(format(*parsed));
  if (!again.ok()) std::abort();
  Same(*parsed, *again);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const std::string_view text(reinterpret_cast<const char*>(data) + 1, size - 1);
  switch (data[0] % 3) {
    case 0:
      RoundTrip(
          text, [](std::string_view t) { return ParseRig(t, "fuzz.yaml"); },
          [](const Rig& rig) {
            auto formatted = FormatRig(rig);
            if (!formatted.ok()) std::abort();  // a rig that parsed must format
            return *formatted;
          });
      break;
    case 1:
      RoundTrip(
          text, [](std::string_view t) { return ParseWandGeometry(t, "fuzz.yaml"); },
          [](const WandGeometry& wand) { return FormatWandGeometry(wand); });
      break;
    default:
      RoundTrip(
          text, [](std::string_view t) { return ParseLFrameGeometry(t, "fuzz.yaml"); },
          [](const LFrameGeometry& lframe) { return FormatLFrameGeometry(lframe); });
      break;
  }
  return 0;
}
