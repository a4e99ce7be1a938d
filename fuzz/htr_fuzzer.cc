// Fuzzes the HTR reader; whatever parses must also write and read back.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "mocap/core/htr.h"
#include "mocap/core/kinematics.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  auto loaded = mocap::ParseHtr(text, "fuzz.htr");
  if (!loaded.ok()) return 0;
  const mocap::Motion& motion = loaded->motion;
  if (motion.num_frames() > 0) {
    (void)mocap::ComputeWorldFromSegment(motion, mocap::FrameIndex(0));
  }
  auto written = mocap::FormatHtr(motion);
  if (written.ok() && !mocap::ParseHtr(*written, "rewritten.htr").ok()) {
    std::abort();  // the writer produced a file its own reader rejects
  }
  return 0;
}
