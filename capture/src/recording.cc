#include "mocap/capture/recording.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cerrno>
#include <cstring>
#include <set>
#include <system_error>
#include <utility>

#include "mocap/core/file_io.h"
#include "mocap/core/text.h"
#include "recording_internal.h"

namespace mocap::capture {
namespace {

namespace fs = std::filesystem;
using std::chrono::nanoseconds;
using namespace recording_internal;

constexpr std::string_view kFileMagic = "MOCAPDET";
constexpr std::uint32_t kFileVersion = 1;
constexpr std::size_t kFileHeaderBytes = 16;
constexpr std::string_view kChunkMagic = "MCHK";
constexpr std::size_t kChunkHeaderBytes = 28;
constexpr std::size_t kChunkHeaderCrcBytes = 24;  // header bytes the header CRC covers
// Caps a chunk so that neither side ever holds more than this in memory.
constexpr std::size_t kMaxChunkPayloadBytes = std::size_t{64} << 20;
constexpr std::size_t kSetFixedBytes = 16;     // index, time
constexpr std::size_t kSlotPresentBytes = 36;  // sequence, exposure, arrival, skew, count
constexpr std::size_t kBlobBytes = 32;

constexpr std::string_view kSessionFile = "session.txt";
constexpr std::string_view kRigFile = "rig.yaml";
constexpr std::string_view kDetectionsFile = "detections.bin";
constexpr std::int64_t kMaxSessionTextBytes = 1 << 20;

// --- CRC-32 (IEEE 802.3, reflected, as zlib) ---------------------------------

constexpr std::array<std::uint32_t, 256> MakeCrcTable() {
  std::array<std::uint32_t, 256> table{};
  for (std::uint32_t i = 0; i < 256; ++i) {
    std::uint32_t c = i;
    for (int k = 0; k < 8; ++k) c = (c & 1u) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
    table[i] = c;
  }
  return table;
}
constexpr std::array<std::uint32_t, 256> kCrcTable = MakeCrcTable();

// --- Little-endian encoding --------------------------------------------------

void StoreU32(char* out, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) out[i] = static_cast<char>((v >> (8 * i)) & 0xFFu);
}
void StoreU64(char* out, std::uint64_t v) {
  for (int i = 0; i < 8; ++i) out[i] = static_cast<char>((v >> (8 * i)) & 0xFFu);
}
std::uint32_t LoadU32(const char* in) {
  std::uint32_t v = 0;
  for (int i = 0; i < 4; ++i) v |= std::uint32_t{static_cast<std::uint8_t>(in[i])} << (8 * i);
  return v;
}
std::uint64_t LoadU64(const char* in) {
  std::uint64_t v = 0;
  for (int i = 0; i < 8; ++i) v |= std::uint64_t{static_cast<std::uint8_t>(in[i])} << (8 * i);
  return v;
}

void PutU8(std::string& out, std::uint8_t v) { out.push_back(static_cast<char>(v)); }
void PutU32(std::string& out, std::uint32_t v) {
  char b[4];
  StoreU32(b, v);
  out.append(b, 4);
}
void PutI64(std::string& out, std::int64_t v) {
  char b[8];
  StoreU64(b, static_cast<std::uint64_t>(v));
  out.append(b, 8);
}
void PutF32(std::string& out, float v) { PutU32(out, std::bit_cast<std::uint32_t>(v)); }
void PutF64(std::string& out, double v) {
  char b[8];
  StoreU64(b, std::bit_cast<std::uint64_t>(v));
  out.append(b, 8);
}

// Bounds-checked reading; every getter fails (false) instead of reading past
// the end.
class ByteReader {
 public:
  explicit ByteReader(std::string_view data) : data_(data) {}
  std::size_t remaining() const { return data_.size() - pos_; }
  bool U8(std::uint8_t* v) {
    if (remaining() < 1) return false;
    *v = static_cast<std::uint8_t>(data_[pos_++]);
    return true;
  }
  bool U32(std::uint32_t* v) {
    if (remaining() < 4) return false;
    *v = LoadU32(data_.data() + pos_);
    pos_ += 4;
    return true;
  }
  bool I64(std::int64_t* v) {
    if (remaining() < 8) return false;
    *v = static_cast<std::int64_t>(LoadU64(data_.data() + pos_));
    pos_ += 8;
    return true;
  }
  bool F32(float* v) {
    std::uint32_t bits = 0;
    if (!U32(&bits)) return false;
    *v = std::bit_cast<float>(bits);
    return true;
  }
  bool F64(double* v) {
    if (remaining() < 8) return false;
    *v = std::bit_cast<double>(LoadU64(data_.data() + pos_));
    pos_ += 8;
    return true;
  }

 private:
  std::string_view data_;
  std::size_t pos_ = 0;
};

// Thread-safe, unlike strerror.
std::string ErrnoText(int err) { return std::error_code(err, std::generic_category()).message(); }

using text::Quote;

// --- Files -------------------------------------------------------------------

// pwrite all of `bytes` at `offset`; errno on failure.
int WriteAllAt(int fd, std::string_view bytes, std::int64_t offset) {
  while (!bytes.empty()) {
    const ssize_t n = ::pwrite(fd, bytes.data(), bytes.size(), static_cast<off_t>(offset));
    if (n < 0) {
      if (errno == EINTR) continue;
      return errno;
    }
    if (n == 0) return EIO;
    bytes.remove_prefix(static_cast<std::size_t>(n));
    offset += n;
  }
  return 0;
}

// Makes the folder's new entries durable. Best effort: some file systems
// cannot sync a directory, and the data files are synced on their own.
void SyncFolder(const fs::path& dir) {
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return;
  (void)::fsync(fd);
  ::close(fd);
}

fs::path MaskPath(const fs::path& take_dir, std::size_t camera) {
  return take_dir / "masks" / (std::to_string(camera) + ".bin");
}

// --- Frame-set encoding ------------------------------------------------------

std::size_t EncodedSetBytes(const FrameSet& set) {
  std::size_t bytes = kSetFixedBytes;
  for (const CameraSlot& slot : set.cameras) {
    bytes += 1;
    if (slot.present) bytes += kSlotPresentBytes + kBlobBytes * slot.detections.blobs.size();
  }
  return bytes;
}

void EncodeSet(const FrameSet& set, std::int64_t start_ns, std::string& out) {
  PutI64(out, set.index);
  PutI64(out, HostNs(set.time) - start_ns);
  for (const CameraSlot& slot : set.cameras) {
    PutU8(out, slot.present ? 1 : 0);
    if (!slot.present) continue;
    const FrameDetections& d = slot.detections;
    PutI64(out, d.sequence);
    PutI64(out,
           std::chrono::duration_cast<nanoseconds>(d.exposure_start.time_since_epoch()).count());
    PutI64(out, HostNs(d.arrival) - start_ns);
    PutF64(out, slot.skew_s);
    PutU32(out, static_cast<std::uint32_t>(d.blobs.size()));
    for (const Blob& b : d.blobs) {
      PutF64(out, b.centroid_px.x());
      PutF64(out, b.centroid_px.y());
      PutF32(out, b.area_px);
      PutF32(out, b.roundness);
      PutF32(out, b.peak);
      PutF32(out, b.sum);
    }
  }
}

// Decodes one set into *set (reusing its vectors); an error text on failure.
std::optional<std::string> DecodeSet(ByteReader& r, int camera_count, std::int64_t start_ns,
                                     FrameSet* set) {
  std::int64_t time_ns = 0;
  std::int64_t host_ns = 0;
  if (!r.I64(&set->index) || !r.I64(&time_ns)) return "frame set cut short";
  if (!AddNs(start_ns, time_ns, &host_ns)) return "set time out of range";
  set->time = HostFromNs(host_ns);
  set->cameras.resize(static_cast<std::size_t>(camera_count));
  for (int c = 0; c < camera_count; ++c) {
    CameraSlot& slot = set->cameras[static_cast<std::size_t>(c)];
    FrameDetections& d = slot.detections;
    std::uint8_t present = 0;
    if (!r.U8(&present) || present > 1) return "bad camera present flag";
    slot.present = present == 1;
    d.camera = c;
    if (!slot.present) {
      slot.skew_s = 0.0;
      d.sequence = 0;
      d.exposure_start = SensorTime();
      d.arrival = HostTime();
      d.blobs.clear();
      continue;
    }
    std::int64_t exposure_ns = 0;
    std::int64_t arrival_ns = 0;
    std::uint32_t blob_count = 0;
    if (!r.I64(&d.sequence) || !r.I64(&exposure_ns) || !r.I64(&arrival_ns) ||
        !r.F64(&slot.skew_s) || !r.U32(&blob_count)) {
      return "camera slot cut short";
    }
    if (!AddNs(start_ns, arrival_ns, &host_ns)) return "arrival time out of range";
    d.arrival = HostFromNs(host_ns);
    d.exposure_start = SensorTime(nanoseconds(exposure_ns));
    // Bounded by the bytes left, so a bad count cannot allocate much.
    if (blob_count > r.remaining() / kBlobBytes) return "blob count exceeds the payload";
    d.blobs.resize(blob_count);
    for (Blob& b : d.blobs) {
      double x = 0.0;
      double y = 0.0;
      r.F64(&x);
      r.F64(&y);
      b.centroid_px = Eigen::Vector2d(x, y);
      r.F32(&b.area_px);
      r.F32(&b.roundness);
      r.F32(&b.peak);
      r.F32(&b.sum);
    }
  }
  return std::nullopt;
}

std::string FileHeader(int camera_count) {
  std::string header(kFileMagic);
  PutU32(header, kFileVersion);
  PutU32(header, static_cast<std::uint32_t>(camera_count));
  return header;
}

struct ChunkHeader {
  std::uint32_t payload_bytes = 0;
  std::uint32_t set_count = 0;
  std::int64_t first_index = 0;
  std::uint32_t payload_crc = 0;
};

// Parses a chunk header; nullopt when its magic or CRC is wrong.
std::optional<ChunkHeader> ParseChunkHeader(std::string_view bytes) {
  if (bytes.size() < kChunkHeaderBytes || bytes.substr(0, 4) != kChunkMagic) return std::nullopt;
  if (LoadU32(bytes.data() + kChunkHeaderCrcBytes) !=
      Crc32(bytes.substr(0, kChunkHeaderCrcBytes))) {
    return std::nullopt;
  }
  ChunkHeader h;
  h.payload_bytes = LoadU32(bytes.data() + 4);
  h.set_count = LoadU32(bytes.data() + 8);
  h.first_index = static_cast<std::int64_t>(LoadU64(bytes.data() + 12));
  h.payload_crc = LoadU32(bytes.data() + 20);
  return h;
}

std::string SetRange(const ChunkHeader& h) {
  return std::to_string(h.set_count) + " frame sets from index " + std::to_string(h.first_index);
}

}  // namespace

namespace recording_internal {

// `path` opened for reading: regular files only (a FIFO or device would
// block or stream forever); NotFound when absent.
Result<std::FILE*> OpenRegularFile(const std::filesystem::path& path) {
  if (Status regular = CheckInputFile(path);
      !regular.ok() && regular.code() != ErrorCode::kNotFound) {
    return regular;
  }
  std::FILE* file = std::fopen(path.c_str(), "rb");
  if (file == nullptr) {
    const int err = errno;
    if (err == ENOENT) return NotFoundError(path.string() + ": not found");
    return IoError(path.string() + ": cannot open: " + ErrnoText(err));
  }
  return file;
}

Result<std::string> ReadFileLimited(const std::filesystem::path& path, std::int64_t max_bytes) {
  MOCAP_ASSIGN_OR_RETURN(std::FILE* const file, OpenRegularFile(path));
  std::string bytes;
  char buffer[1 << 16];
  bool failed = false;
  while (static_cast<std::int64_t>(bytes.size()) <= max_bytes) {
    const std::size_t got = std::fread(buffer, 1, sizeof(buffer), file);
    const std::size_t keep = static_cast<std::size_t>(std::min<std::int64_t>(
        static_cast<std::int64_t>(got), max_bytes + 1 - static_cast<std::int64_t>(bytes.size())));
    bytes.append(buffer, keep);
    if (got < sizeof(buffer)) {
      failed = std::ferror(file) != 0;
      break;
    }
  }
  std::fclose(file);
  if (failed) return IoError(path.string() + ": read failed");
  return bytes;
}

}  // namespace recording_internal

std::uint32_t Crc32(std::string_view bytes) {
  std::uint32_t c = 0xFFFFFFFFu;
  for (char ch : bytes) c = kCrcTable[(c ^ static_cast<std::uint8_t>(ch)) & 0xFFu] ^ (c >> 8);
  return c ^ 0xFFFFFFFFu;
}

Status ValidateSessionInfo(const SessionInfo& session) {
  if (session.cameras.empty() || session.cameras.size() > kMaxCameras) {
    return InvalidArgumentError("a session needs 1 to " + std::to_string(kMaxCameras) +
                                " cameras, got " + std::to_string(session.cameras.size()));
  }
  std::set<std::string> seen;
  for (std::size_t i = 0; i < session.cameras.size(); ++i) {
    const RecordedCamera& camera = session.cameras[i];
    if (!CameraIdUsable(camera.id.str())) {
      return InvalidArgumentError("camera " + std::to_string(i) + " id " + Quote(camera.id.str()) +
                                  " is empty or has a comma, quote, control byte or edge space");
    }
    if (!seen.insert(camera.id.str()).second) {
      return InvalidArgumentError("camera id " + Quote(camera.id.str()) + " appears twice");
    }
    MOCAP_RETURN_IF_ERROR(
        ValidateFrameFormat(camera.format).WithContext("camera " + camera.id.str()));
  }
  if (!std::isfinite(session.nominal_rate_hz) || session.nominal_rate_hz <= 0.0) {
    return InvalidArgumentError("nominal rate must be positive, got " +
                                std::to_string(session.nominal_rate_hz) + " Hz");
  }
  return Status::Ok();
}

// --- RecordingWriter ---------------------------------------------------------

RecordingWriter::RecordingWriter(fs::path take_dir, const SessionInfo& session,
                                 RecordingWriterOptions options, int fd)
    : take_dir_(std::move(take_dir)),
      detections_path_(take_dir_ / kDetectionsFile),
      session_text_body_(SessionTextBody(session)),
      camera_count_(session.cameras.size()),
      start_(session.start),
      options_(options),
      fd_(fd),
      committed_bytes_(static_cast<std::int64_t>(kFileHeaderBytes)) {}

Result<std::unique_ptr<RecordingWriter>> RecordingWriter::Create(
    const fs::path& take_dir, const SessionInfo& session, const RecordingWriterOptions& options) {
  MOCAP_RETURN_IF_ERROR(ValidateSessionInfo(session));
  if (options.sets_per_chunk < 1 || options.max_buffered_sets < options.sets_per_chunk) {
    return InvalidArgumentError(
        "recording options: need sets_per_chunk >= 1 and "
        "max_buffered_sets >= sets_per_chunk");
  }
  std::error_code ec;
  if (fs::exists(take_dir, ec)) {
    if (!fs::is_directory(take_dir, ec)) {
      return FailedPreconditionError(take_dir.string() + ": exists and is not a folder");
    }
    if (!fs::is_empty(take_dir, ec) || ec) {
      return FailedPreconditionError(take_dir.string() +
                                     ": take folder exists and is not empty; a take is never "
                                     "written into an existing one");
    }
  } else if (!fs::create_directories(take_dir, ec) && ec) {
    return IoError(take_dir.string() + ": cannot create the take folder: " + ec.message());
  }

  MOCAP_RETURN_IF_ERROR(WriteFileAtomically(take_dir / kRigFile, session.rig_snapshot));
  for (std::size_t i = 0; i < session.cameras.size(); ++i) {
    if (!session.cameras[i].static_mask) continue;
    const fs::path mask = MaskPath(take_dir, i);
    if (!fs::create_directories(mask.parent_path(), ec) && ec) {
      return IoError(mask.parent_path().string() + ": cannot create: " + ec.message());
    }
    MOCAP_RETURN_IF_ERROR(WriteFileAtomically(mask, *session.cameras[i].static_mask));
  }
  MOCAP_RETURN_IF_ERROR(WriteFileAtomically(take_dir / kSessionFile,
                                            FormatSessionText(session, false, std::nullopt)));

  const fs::path detections = take_dir / kDetectionsFile;
  const int fd = ::open(detections.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  if (fd < 0) return IoError(detections.string() + ": cannot create: " + ErrnoText(errno));
  int err = WriteAllAt(fd, FileHeader(static_cast<int>(session.cameras.size())), 0);
  if (err == 0 && options.sync_each_chunk && ::fdatasync(fd) != 0) err = errno;
  if (err != 0) {
    ::close(fd);
    return IoError(detections.string() + ": cannot write the file header: " + ErrnoText(err));
  }
  SyncFolder(take_dir);
  return std::unique_ptr<RecordingWriter>(new RecordingWriter(take_dir, session, options, fd));
}

RecordingWriter::~RecordingWriter() {
  if (fd_ < 0) return;
  (void)WriteChunk();  // a destructor cannot report; Close is the checked path
  ::close(fd_);
}

Status RecordingWriter::Append(const FrameSet& set) {
  if (fd_ < 0) return FailedPreconditionError(take_dir_.string() + ": writer is closed");
  const std::size_t camera_count = camera_count_;
  if (set.cameras.size() != camera_count) {
    return InvalidArgumentError("frame set " + std::to_string(set.index) + " has " +
                                std::to_string(set.cameras.size()) + " camera slots, the session " +
                                std::to_string(camera_count));
  }
  for (std::size_t c = 0; c < camera_count; ++c) {
    const CameraSlot& slot = set.cameras[c];
    if (slot.present && slot.detections.camera != static_cast<int>(c)) {
      return InvalidArgumentError("frame set " + std::to_string(set.index) + ": slot " +
                                  std::to_string(c) + " holds detections of camera " +
                                  std::to_string(slot.detections.camera));
    }
  }
  if (set.index <= last_index_) {
    return InvalidArgumentError("frame set index " + std::to_string(set.index) +
                                " does not follow " + std::to_string(last_index_));
  }
  const std::size_t set_bytes = EncodedSetBytes(set);
  if (set_bytes > kMaxChunkPayloadBytes) {
    return InvalidArgumentError("frame set " + std::to_string(set.index) + " is too large (" +
                                std::to_string(set_bytes) + " bytes)");
  }
  // Make room first: a full buffer (writes failing) or a chunk that would
  // outgrow the cap.
  const bool chunk_full =
      buffered_sets_ > 0 && chunk_.size() - kChunkHeaderBytes + set_bytes > kMaxChunkPayloadBytes;
  if (buffered_sets_ >= options_.max_buffered_sets || chunk_full) {
    const Status status = WriteChunk();
    if (!status.ok()) {
      ++dropped_sets_;
      return status.WithContext("frame set " + std::to_string(set.index) + " dropped");
    }
  }
  if (buffered_sets_ == 0) {
    chunk_.assign(kChunkHeaderBytes, '\0');
    first_buffered_index_ = set.index;
  }
  EncodeSet(set, HostNs(start_), chunk_);
  last_index_ = set.index;
  ++buffered_sets_;
  if (buffered_sets_ >= options_.sets_per_chunk) return WriteChunk();
  return Status::Ok();
}

Status RecordingWriter::Flush() {
  if (fd_ < 0) return FailedPreconditionError(take_dir_.string() + ": writer is closed");
  return WriteChunk();
}

Status RecordingWriter::WriteChunk() {
  if (buffered_sets_ == 0) return Status::Ok();
  char* header = chunk_.data();
  std::memcpy(header, kChunkMagic.data(), 4);
  StoreU32(header + 4, static_cast<std::uint32_t>(chunk_.size() - kChunkHeaderBytes));
  StoreU32(header + 8, static_cast<std::uint32_t>(buffered_sets_));
  StoreU64(header + 12, static_cast<std::uint64_t>(first_buffered_index_));
  StoreU32(header + 20, Crc32(std::string_view(chunk_).substr(kChunkHeaderBytes)));
  StoreU32(header + 24, Crc32(std::string_view(chunk_).substr(0, kChunkHeaderCrcBytes)));

  int err = WriteAllAt(fd_, chunk_, committed_bytes_.load());
  if (err == 0 && options_.sync_each_chunk && ::fdatasync(fd_) != 0) err = errno;
  if (err != 0) {
    // Cut off whatever part of the chunk reached the file, so the file stays
    // a clean sequence of chunks and the retry appends at the same place.
    std::string message = detections_path_.string() + ": writing a chunk of " +
                          std::to_string(buffered_sets_) + " frame sets at offset " +
                          std::to_string(committed_bytes_.load()) + " failed: " + ErrnoText(err);
    if (::ftruncate(fd_, static_cast<off_t>(committed_bytes_.load())) != 0) {
      message += " (and cutting the partial chunk off failed: " + ErrnoText(errno) + ")";
    }
    return IoError(std::move(message) + "; the sets are kept for the next try");
  }
  committed_bytes_ += static_cast<std::int64_t>(chunk_.size());
  written_sets_ += buffered_sets_;
  buffered_sets_ = 0;
  chunk_.clear();  // keeps its capacity for the next chunk
  return Status::Ok();
}

Status RecordingWriter::Close() {
  if (fd_ < 0) return FailedPreconditionError(take_dir_.string() + ": writer is closed");
  MOCAP_RETURN_IF_ERROR(WriteChunk());
  const int sync_result = ::fsync(fd_);
  const int sync_errno = errno;
  const int close_result = ::close(fd_);
  const int close_errno = errno;
  fd_ = -1;
  if (sync_result != 0 || close_result != 0) {
    return IoError(detections_path_.string() +
                   ": closing failed: " + ErrnoText(sync_result != 0 ? sync_errno : close_errno));
  }
  MOCAP_RETURN_IF_ERROR(
      WriteFileAtomically(take_dir_ / kSessionFile,
                          session_text_body_ + SessionTextCompletion(true, written_sets_.load())));
  SyncFolder(take_dir_);
  return Status::Ok();
}

// --- DetectionsReader --------------------------------------------------------

DetectionsReader::DetectionsReader(std::FILE* file, std::string name, int camera_count,
                                   HostTime start)
    : file_(file), name_(std::move(name)), camera_count_(camera_count), start_(start) {}

DetectionsReader::~DetectionsReader() {
  if (file_ != nullptr) std::fclose(file_);
}

Result<std::unique_ptr<DetectionsReader>> DetectionsReader::Open(const fs::path& path,
                                                                 int camera_count, HostTime start) {
  MOCAP_ASSIGN_OR_RETURN(std::FILE* const file, recording_internal::OpenRegularFile(path));
  return FromFile(file, path.string(), camera_count, start);
}

Result<std::unique_ptr<DetectionsReader>> DetectionsReader::FromFile(std::FILE* file,
                                                                     std::string name,
                                                                     int camera_count,
                                                                     HostTime start) {
  // Owns the file from here on, also on the error paths.
  std::unique_ptr<DetectionsReader> reader(
      new DetectionsReader(file, std::move(name), camera_count, start));
  if (camera_count < 1 || camera_count > kMaxCameras) {
    return InvalidArgumentError(reader->name_ + ": camera count " + std::to_string(camera_count) +
                                " out of range");
  }
  if (::fseeko(file, 0, SEEK_END) != 0) {
    return IoError(reader->name_ + ": cannot seek: " + ErrnoText(errno));
  }
  reader->file_bytes_ = ::ftello(file);
  if (reader->file_bytes_ < 0) return IoError(reader->name_ + ": cannot tell its size");

  const std::string expected = FileHeader(camera_count);
  const std::size_t have =
      static_cast<std::size_t>(std::min<std::int64_t>(reader->file_bytes_, kFileHeaderBytes));
  std::string header;
  MOCAP_RETURN_IF_ERROR(reader->ReadAt(0, have, &header));
  const std::size_t magic_have = std::min(have, kFileMagic.size());
  if (header.substr(0, magic_have) != kFileMagic.substr(0, magic_have)) {
    return ParseError(reader->name_, 0, "not a detections file (bad magic)");
  }
  if (have >= 12 && LoadU32(header.data() + 8) != kFileVersion) {
    return UnsupportedError(reader->name_ + ": detections format version " +
                            std::to_string(LoadU32(header.data() + 8)) + " (this build reads " +
                            std::to_string(kFileVersion) + ")");
  }
  if (have == kFileHeaderBytes && header != expected) {
    return ParseError(reader->name_, 0,
                      "written for " + std::to_string(LoadU32(header.data() + 12)) +
                          " cameras, the session has " + std::to_string(camera_count));
  }
  if (have < kFileHeaderBytes) {
    // A writer killed while creating the file: an empty take, not an error.
    reader->Warn(ReadWarning::Kind::kTruncatedTail, 0,
                 "file ends inside its " + std::to_string(kFileHeaderBytes) + "-byte header (" +
                     std::to_string(have) + " bytes): no frame sets");
    reader->ended_ = true;
  }
  reader->pos_ = static_cast<std::int64_t>(kFileHeaderBytes);
  return reader;
}

void DetectionsReader::Warn(ReadWarning::Kind kind, std::int64_t offset, const std::string& what) {
  warnings_.push_back({kind, offset, name_ + ":" + std::to_string(offset) + ": " + what});
}

Status DetectionsReader::ReadAt(std::int64_t offset, std::size_t size, std::string* bytes) {
  bytes->resize(size);
  if (::fseeko(file_, static_cast<off_t>(offset), SEEK_SET) != 0 ||
      std::fread(bytes->data(), 1, size, file_) != size) {
    return IoError(name_ + ": cannot read " + std::to_string(size) + " bytes at offset " +
                   std::to_string(offset));
  }
  return Status::Ok();
}

Result<std::optional<std::int64_t>> DetectionsReader::FindNextChunk(std::int64_t from) {
  constexpr std::size_t kBlock = 1 << 16;
  const std::int64_t last_start = file_bytes_ - static_cast<std::int64_t>(kChunkHeaderBytes);
  std::string block;
  for (std::int64_t base = from; base <= last_start;) {
    // Blocks overlap by a header, so a magic across a block edge is seen.
    const std::size_t size =
        static_cast<std::size_t>(std::min<std::int64_t>(kBlock, file_bytes_ - base));
    MOCAP_RETURN_IF_ERROR(ReadAt(base, size, &block));
    for (std::size_t i = 0; i + kChunkHeaderBytes <= size; ++i) {
      if (block.compare(i, 4, kChunkMagic) != 0) continue;
      if (ParseChunkHeader(std::string_view(block).substr(i, kChunkHeaderBytes))) {
        return std::optional<std::int64_t>(base + static_cast<std::int64_t>(i));
      }
    }
    if (size < kChunkHeaderBytes) break;
    base += static_cast<std::int64_t>(size - kChunkHeaderBytes + 1);
  }
  return std::optional<std::int64_t>();
}

Result<bool> DetectionsReader::LoadNextChunk() {
  const std::int64_t start_ns = HostNs(start_);
  const std::size_t min_set_bytes = kSetFixedBytes + static_cast<std::size_t>(camera_count_);
  while (!ended_) {
    if (pos_ >= file_bytes_) break;
    const std::int64_t remaining = file_bytes_ - pos_;
    if (remaining < static_cast<std::int64_t>(kChunkHeaderBytes)) {
      Warn(ReadWarning::Kind::kTruncatedTail, pos_,
           "file ends inside a chunk header (" + std::to_string(remaining) + " of " +
               std::to_string(kChunkHeaderBytes) + " bytes); reading stops here");
      break;
    }
    MOCAP_RETURN_IF_ERROR(ReadAt(pos_, kChunkHeaderBytes, &header_));
    std::optional<ChunkHeader> h = ParseChunkHeader(header_);
    std::string bad_header;
    if (!h) {
      bad_header = "bad chunk header (magic or header CRC)";
    } else if (h->payload_bytes > kMaxChunkPayloadBytes || h->set_count == 0 ||
               h->set_count > h->payload_bytes / min_set_bytes || h->first_index <= last_index_) {
      bad_header = "chunk header out of range (" + SetRange(*h) + ", " +
                   std::to_string(h->payload_bytes) + " payload bytes)";
    }
    if (!bad_header.empty()) {
      MOCAP_ASSIGN_OR_RETURN(std::optional<std::int64_t> next, FindNextChunk(pos_ + 1));
      const std::int64_t skip_to = next.value_or(file_bytes_);
      Warn(ReadWarning::Kind::kCorruptChunk, pos_,
           bad_header + "; skipped " + std::to_string(skip_to - pos_) + " bytes to " +
               (next ? "the next chunk at offset " + std::to_string(skip_to) : "the end"));
      pos_ = skip_to;
      continue;
    }
    const std::int64_t chunk_end =
        pos_ + static_cast<std::int64_t>(kChunkHeaderBytes) + h->payload_bytes;
    if (chunk_end > file_bytes_) {
      Warn(ReadWarning::Kind::kTruncatedTail, pos_,
           "final chunk is cut (" + std::to_string(remaining - kChunkHeaderBytes) + " of " +
               std::to_string(h->payload_bytes) + " payload bytes): its " + SetRange(*h) +
               " are lost");
      break;
    }
    MOCAP_RETURN_IF_ERROR(
        ReadAt(pos_ + static_cast<std::int64_t>(kChunkHeaderBytes), h->payload_bytes, &payload_));
    std::optional<std::string> bad;
    if (Crc32(payload_) != h->payload_crc) {
      bad = "payload CRC mismatch";
    } else {
      // Decoded once into a scratch set to check it, so memory stays one
      // payload plus one set whatever the counts claim.
      ByteReader r(payload_);
      std::int64_t previous = h->first_index - 1;
      for (std::uint32_t i = 0; i < h->set_count && !bad; ++i) {
        bad = DecodeSet(r, camera_count_, start_ns, &scratch_);
        if (!bad && scratch_.index <= previous) bad = "frame set indices do not increase";
        if (!bad && i == 0 && scratch_.index != h->first_index) {
          bad = "first frame set index differs from the header's";
        }
        previous = scratch_.index;
      }
      if (!bad && r.remaining() != 0) bad = "bytes left over after the last frame set";
      if (!bad) last_index_ = previous;
    }
    // The header checked out, so its length is trusted to find the next chunk.
    const std::int64_t chunk_start = pos_;
    pos_ = chunk_end;
    if (bad) {
      Warn(ReadWarning::Kind::kCorruptChunk, chunk_start,
           *bad + "; chunk of " + SetRange(*h) + " skipped");
      continue;
    }
    payload_pos_ = 0;
    sets_left_ = h->set_count;
    return true;
  }
  ended_ = true;
  return false;
}

Result<bool> DetectionsReader::Next(FrameSet* set) {
  if (sets_left_ == 0) {
    MOCAP_ASSIGN_OR_RETURN(const bool loaded, LoadNextChunk());
    if (!loaded) return false;
  }
  ByteReader r(std::string_view(payload_).substr(payload_pos_));
  // Cannot fail: LoadNextChunk decoded these very bytes.
  (void)DecodeSet(r, camera_count_, HostNs(start_), set);
  payload_pos_ = payload_.size() - r.remaining();
  --sets_left_;
  return true;
}

// --- RecordingReader ---------------------------------------------------------

Result<std::unique_ptr<RecordingReader>> RecordingReader::Open(const fs::path& take_dir) {
  const fs::path session_path = take_dir / kSessionFile;
  Result<std::string> text = ReadFileLimited(session_path, kMaxSessionTextBytes);
  if (!text.ok()) {
    if (text.status().code() == ErrorCode::kNotFound) {
      return NotFoundError(session_path.string() + ": not found (not a take folder)");
    }
    return text.status();
  }
  if (static_cast<std::int64_t>(text->size()) > kMaxSessionTextBytes) {
    return ParseError(session_path.string(), 0,
                      "larger than " + std::to_string(kMaxSessionTextBytes) + " bytes");
  }
  MOCAP_ASSIGN_OR_RETURN(SessionText parsed, ParseSessionText(*text, session_path.string()));

  std::unique_ptr<RecordingReader> reader(new RecordingReader());
  reader->session_ = std::move(parsed.session);
  reader->complete_ = parsed.complete;
  reader->recorded_sets_ = parsed.frame_sets;

  const fs::path rig_path = take_dir / kRigFile;
  MOCAP_ASSIGN_OR_RETURN(reader->session_.rig_snapshot,
                         ReadFileLimited(rig_path, parsed.rig_bytes));
  if (static_cast<std::int64_t>(reader->session_.rig_snapshot.size()) != parsed.rig_bytes) {
    return ParseError(rig_path.string(), 0,
                      std::to_string(reader->session_.rig_snapshot.size()) +
                          " bytes, session.txt says " + std::to_string(parsed.rig_bytes));
  }
  for (std::size_t i = 0; i < reader->session_.cameras.size(); ++i) {
    if (!parsed.mask_bytes[i]) continue;
    const fs::path mask_path = MaskPath(take_dir, i);
    MOCAP_ASSIGN_OR_RETURN(std::string mask, ReadFileLimited(mask_path, *parsed.mask_bytes[i]));
    if (static_cast<std::int64_t>(mask.size()) != *parsed.mask_bytes[i]) {
      return ParseError(mask_path.string(), 0,
                        std::to_string(mask.size()) + " bytes, session.txt says " +
                            std::to_string(*parsed.mask_bytes[i]));
    }
    reader->session_.cameras[i].static_mask = std::move(mask);
  }
  MOCAP_ASSIGN_OR_RETURN(reader->detections_,
                         DetectionsReader::Open(take_dir / kDetectionsFile,
                                                static_cast<int>(reader->session_.cameras.size()),
                                                reader->session_.start));
  return reader;
}

Result<std::vector<FrameSet>> RecordingReader::ReadAll() {
  std::vector<FrameSet> sets;
  FrameSet set;
  while (true) {
    MOCAP_ASSIGN_OR_RETURN(const bool more, Next(&set));
    if (!more) break;
    sets.push_back(std::move(set));
  }
  return sets;
}

}  // namespace mocap::capture
