// libFuzzer target for the ASF/AMC reader. One input holds both files: the
// ASF, then the line "@@AMC@@", then the AMC; without the separator the
// whole input is an ASF read as skeleton only. A separator that only
// appears as a line lets the fuzzer reach AMC parsing with a valid ASF in
// front, and lets seeds be made by concatenating real files.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "mocap/core/asf_amc.h"
#include "mocap/core/kinematics.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view input(reinterpret_cast<const char*>(data), size);
  constexpr std::string_view kSeparator = "\n@@AMC@@\n";
  std::string_view asf = input;
  std::string_view amc;
  std::string_view amc_name;
  const std::size_t split = input.find(kSeparator);
  if (split != std::string_view::npos) {
    asf = input.substr(0, split);
    amc = input.substr(split + kSeparator.size());
    amc_name = "fuzz.amc";  // an empty AMC is still an AMC here
  }
  const mocap::Result<mocap::LoadedMotion> loaded =
      mocap::ParseAsfAmc(asf, "fuzz.asf", amc, amc_name);
  if (loaded.ok() && loaded->motion.num_frames() > 0) {
    // Forward kinematics must cope with whatever the reader accepted.
    (void)mocap::ComputeWorldFromSegment(loaded->motion, mocap::FrameIndex(0));
  }
  return 0;
}
