// Fuzzes the recording readers of outside input: the detections.bin chunk
// reader, the 2-D detections CSV import and the session.txt parser.
//
// Input byte 0 picks the target and byte 1 the camera count. The chunk reader
// is fed the bytes as a whole file, after a valid file header (so the fuzzer
// spends its time on chunks, not on the magic), and as the payload of a chunk
// whose header and CRCs are made valid (so it gets past the checksums to the
// payload decoding).
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>
#include <vector>

#include "mocap/capture/recording.h"

namespace {

using mocap::CameraId;
using mocap::HostTime;
using mocap::capture::DetectionsReader;
using mocap::capture::FrameSet;

void FuzzChunks(std::string bytes, int camera_count) {
  bytes.reserve(1);  // fmemopen needs a buffer, also for no bytes
  std::FILE* file = ::fmemopen(bytes.data(), bytes.size(), "rb");
  if (file == nullptr) return;
  const HostTime start(std::chrono::nanoseconds(1'000'000'000));
  auto reader = DetectionsReader::FromFile(file, "fuzz.bin", camera_count, start);
  if (!reader.ok()) return;
  FrameSet set;
  std::int64_t previous = -1;
  while (true) {
    auto more = (*reader)->Next(&set);
    if (!more.ok() || !*more) break;
    // What the reader promises of every set it hands out.
    if (set.index <= previous || static_cast<int>(set.cameras.size()) != camera_count) std::abort();
    for (std::size_t c = 0; c < set.cameras.size(); ++c) {
      if (set.cameras[c].detections.camera != static_cast<int>(c)) std::abort();
    }
    previous = set.index;
  }
  for (const auto& warning : (*reader)->warnings()) {
    if (warning.offset_bytes < 0 ||
        warning.offset_bytes > static_cast<std::int64_t>(bytes.size())) {
      std::abort();
    }
  }
}

void AppendU32(std::string& out, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) out.push_back(static_cast<char>((v >> (8 * i)) & 0xFF));
}

std::string FileHeader(int camera_count) {
  std::string bytes = "MOCAPDET";
  AppendU32(bytes, 1);
  AppendU32(bytes, static_cast<std::uint32_t>(camera_count));
  return bytes;
}

// A file header and one chunk around `payload`, with the first set index and
// the set count taken from the payload's first two bytes.
std::string ChecksummedChunk(std::string_view payload, int camera_count) {
  std::string bytes = FileHeader(camera_count);
  if (payload.size() < 2) return bytes;
  const auto first_index = static_cast<std::uint8_t>(payload[0]);
  const auto set_count = 1u + static_cast<std::uint8_t>(payload[1]) % 16;
  payload.remove_prefix(2);
  std::string header = "MCHK";
  AppendU32(header, static_cast<std::uint32_t>(payload.size()));
  AppendU32(header, set_count);
  AppendU32(header, first_index);
  AppendU32(header, 0);  // high half of the i64 index
  AppendU32(header, mocap::capture::Crc32(payload));
  AppendU32(header, mocap::capture::Crc32(header));
  return bytes + header + std::string(payload);
}

void FuzzCsv(std::string_view text, int camera_count) {
  std::vector<CameraId> cameras;
  for (int c = 0; c < camera_count; ++c) cameras.emplace_back("cam" + std::to_string(c));
  const HostTime origin(std::chrono::nanoseconds(5'000'000'000));
  auto sets = mocap::capture::ParseDetectionsCsv(text, "fuzz.csv", cameras, origin);
  if (!sets.ok()) return;
  // Whatever imports must export and import again to the same sets.
  const std::string again = mocap::capture::FormatDetectionsCsv(*sets, cameras, origin);
  auto reparsed = mocap::capture::ParseDetectionsCsv(again, "again.csv", cameras, origin);
  if (!reparsed.ok() || reparsed->size() != sets->size()) std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 2) return 0;
  const int target = data[0] % 5;
  const int camera_count = 1 + data[1] % 8;
  const std::string_view rest(reinterpret_cast<const char*>(data + 2), size - 2);
  switch (target) {
    case 0:
      FuzzChunks(FileHeader(camera_count) + std::string(rest), camera_count);
      break;
    case 1:
      FuzzChunks(std::string(rest), camera_count);
      break;
    case 2:
      FuzzChunks(ChecksummedChunk(rest, camera_count), camera_count);
      break;
    case 3:
      FuzzCsv(rest, camera_count);
      break;
    case 4:
      (void)mocap::capture::ParseSessionText(rest, "fuzz.txt");
      break;
  }
  return 0;
}
