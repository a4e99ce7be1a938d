// libFuzzer target for the BVH reader: any bytes must give a motion or a
// parse error, never a crash, an out-of-bounds read or unbounded memory. On
// success the first and last frames go through forward kinematics, which
// touches every sample row the reader wrote.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "mocap/core/bvh.h"
#include "mocap/core/kinematics.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  // A fixed unit as well as the guess: both paths must hold up.
  mocap::BvhReadOptions options;
  if (size > 0 && (data[0] & 1) != 0) {
    options.length_unit = mocap::LengthUnit::kCentimetre;
  }
  const mocap::Result<mocap::LoadedMotion> loaded =
      mocap::ParseBvh(text, "fuzz.bvh", options);
  if (!loaded.ok()) return 0;
  const mocap::Motion& motion = loaded->motion;
  if (motion.num_frames() > 0) {
    (void)mocap::ComputeWorldFromSegment(motion, mocap::FrameIndex(0));
    (void)mocap::ComputeWorldFromSegment(
        motion, mocap::FrameIndex(motion.num_frames() - 1));
  }
  return 0;
}
