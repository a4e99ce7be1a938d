// Fuzzes the PS3 Eye payload assembler with arbitrary payload sequences.
//
// Byte 0 picks the image size (small, so that frames complete often), byte 1
// the payload size. The rest is cut into payloads at lengths taken from the
// input itself; each payload is fed as is. Whatever arrives, a completed
// frame is exactly the image size and inside the buffer, and the counters add
// up.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <span>
#include <vector>

#include "mocap/capture/internal/ps3eye_protocol.h"

namespace ps3eye = mocap::capture::ps3eye;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 2) return 0;
  const std::size_t image_bytes = static_cast<std::size_t>(data[0]) * 4;
  const std::size_t payload_bytes = ps3eye::kHeaderBytes + 1 + data[1];
  std::span<const std::uint8_t> rest(data + 2, size - 2);
  ps3eye::PayloadAssembler assembler(image_bytes, payload_bytes);
  std::vector<std::uint8_t> buffer(image_bytes + 16);
  assembler.SetBuffer(buffer);
  std::uint64_t completed = 0, fed = 0;
  while (!rest.empty()) {
    // Next payload length from one byte; the payload follows it.
    const std::size_t n = std::min<std::size_t>(rest[0], rest.size() - 1);
    rest = rest.subspan(1);
    auto frame = assembler.Feed(rest.first(n));
    ++fed;
    rest = rest.subspan(n);
    if (frame.has_value()) {
      ++completed;
      if (frame->pixels.size() != image_bytes || frame->pixels.data() != buffer.data())
        std::abort();
      if (assembler.has_buffer()) std::abort();
      // Alternate between re-arming and starving the assembler.
      if (completed % 3 != 0) assembler.SetBuffer(buffer);
    } else if (!assembler.has_buffer() && fed % 5 == 0) {
      assembler.SetBuffer(buffer);
    }
  }
  const auto& c = assembler.counters();
  if (c.payloads != fed || c.frames_completed != completed || c.bad_headers > fed) std::abort();
  return 0;
}
