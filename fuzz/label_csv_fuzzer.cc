// Fuzzes the label CSV reader (start_frame,end_frame,name).
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "mocap/core/analysis/labels.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  auto labels = mocap::analysis::ParseLabelCsv(text, "fuzz.csv", 1000);
  if (!labels.ok()) return 0;
  for (const auto& l : *labels) {
    if (l.frames.begin < 0 || l.frames.end > 1000 || l.frames.end <= l.frames.begin) std::abort();
  }
  (void)mocap::analysis::LabelPerFrame(*labels, 1000);
  return 0;
}
