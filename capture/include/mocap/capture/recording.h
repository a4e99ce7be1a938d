// Recording of a capture session: a take folder holding the session's
// metadata, an opaque calibration snapshot, optional static masks and the 2-D
// detections of every frame set, written append-only in checksummed chunks so
// that a take killed mid-way loses at most its unfinished chunk; a reader that
// reads such a take back (reporting, and reading past, damaged chunks); and a
// CSV export/import of 2-D detections so outside data can be brought in.
//
// Take folder (the writer refuses an existing non-empty folder):
//
//   session.txt      metadata, "key = value" lines (below); rewritten with
//                    complete = true by Close, so a take without it was killed
//   rig.yaml         the rig file's bytes as given (capture does not parse rigs)
//   masks/<i>.bin    optional static mask of camera i, opaque bytes
//   detections.bin   the frame sets (below)
//
// session.txt, "# ..." lines are comments, every key once, in any order:
//
//   format = mocap-capture-session       version = 1
//   nominal_rate_hz = 120                sync = hardware | free
//   start_host_ns = <int>                the session start on the host
//                                        monotonic clock (steady_clock epoch)
//   rig_bytes = <int>                    size of rig.yaml
//   cameras = <n>
//   camera.<i>.id = <text>               i = 0 .. n-1, in session order
//   camera.<i>.width_px / .height_px / .stride_bytes = <int>
//   camera.<i>.pixel_format = GREY | Y10 | Y16
//   camera.<i>.mask_bytes = <int>        only when masks/<i>.bin exists
//   complete = true | false              frame_sets = <int> (count when complete)
//
// detections.bin, little-endian throughout, no padding:
//
//   file header, 16 bytes: "MOCAPDET", u32 version (1), u32 camera count
//   chunks, each a 28-byte header then its payload:
//     u32 magic "MCHK", u32 payload bytes, u32 frame-set count,
//     i64 index of the first set, u32 CRC-32 of the payload,
//     u32 CRC-32 of the 24 header bytes before it
//   payload: the chunk's frame sets one after another, each:
//     i64 index, i64 set time (ns after the session start, host clock), then
//     per camera in session order: u8 present (0 or 1), and when present:
//       i64 sequence, i64 exposure start (ns, the camera's sensor clock),
//       i64 arrival (ns after the session start, host clock), f64 skew_s,
//       u32 blob count, per blob: f64 x_px, f64 y_px, f32 area_px,
//       f32 roundness, f32 peak, f32 sum.
//   CRC-32 is the IEEE 802.3 one (as zlib's crc32). The header CRC lets a
//   reader trust a header's length and find the next chunk after damage by
//   scanning for a magic whose header checks out.
#pragma once

#include <atomic>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "mocap/capture/detection.h"
#include "mocap/capture/frame.h"
#include "mocap/core/ids.h"
#include "mocap/core/status.h"
#include "mocap/core/time.h"

namespace mocap::capture {

// The checksum detections.bin uses: CRC-32 (IEEE 802.3), as zlib's crc32.
std::uint32_t Crc32(std::string_view bytes);

// How the cameras of a session were timed.

// One camera of a recorded session.
struct RecordedCamera {
  // Stable id as the rig names it. Printable ASCII without ',' and '"', no
  // leading or trailing space (it is a CSV field and a session.txt value).
  CameraId id;
  FrameFormat format;
  // Static mask (reflections to ignore), opaque bytes in the detector's own
  // encoding; none when absent.
  std::optional<std::string> static_mask;
};

// What a take records besides the detections.
struct SessionInfo {
  std::vector<RecordedCamera> cameras;  // in session order: CameraSlot i is cameras[i]
  double nominal_rate_hz = 0.0;         // frame sets per second the session aimed at
  SyncMode sync = SyncMode::kHardwareTrigger;
  // Host monotonic instant all recorded host times are stored relative to.
  HostTime start;
  // The rig file (calibration snapshot) the take was captured with, its bytes
  // as given; written as rig.yaml.
  std::string rig_snapshot;
};

// Camera ids usable in a take and a CSV (see RecordedCamera::id), sizes and
// rate valid, at least one camera.
Status ValidateSessionInfo(const SessionInfo& session);

struct RecordingWriterOptions {
  // Frame sets per chunk: the most a killed take loses. At 120 Hz, 60 is half
  // a second.
  int sets_per_chunk = 60;
  // fdatasync after every chunk, so a power cut (not only a killed process)
  // loses at most the unfinished chunk. Off only for tests and benchmarks.
  bool sync_each_chunk = true;
  // Frame sets kept while writes fail (disk full), so they can be retried;
  // beyond this Append drops the set (counted in dropped_sets()) rather than
  // letting memory grow.
  int max_buffered_sets = 1200;
};

// Writes a take folder. Not thread-safe: one thread appends.
//
//   open --Close--> closed   (Append, Flush and Close fail once closed)
class RecordingWriter {
 public:
  // Creates `take_dir` (and its parents) and writes session.txt, rig.yaml and
  // the masks, and the detections file header. Fails with kFailedPrecondition
  // when `take_dir` exists and is not empty, kIoError when it cannot be made.
  static Result<std::unique_ptr<RecordingWriter>> Create(
      const std::filesystem::path& take_dir, const SessionInfo& session,
      const RecordingWriterOptions& options = {});
  // Flushes what is buffered (ignoring errors) without marking the take
  // complete: call Close to finish a take.
  ~RecordingWriter();
  RecordingWriter(const RecordingWriter&) = delete;
  RecordingWriter& operator=(const RecordingWriter&) = delete;

  // Buffers `set` and writes a chunk once sets_per_chunk are buffered. The set
  // needs one slot per camera with detections.camera equal to its slot, and an
  // index above the previous set's. A failed chunk write (kIoError naming the
  // file) leaves the file as it was before the chunk and keeps the sets for the
  // next try.
  Status Append(const FrameSet& set);
  // Writes the buffered sets as a chunk now (nothing when none are buffered).
  Status Flush();
  // Flushes, closes detections.bin and marks session.txt complete. On a failed
  // flush the writer stays open, so Close can be retried.
  Status Close();

  const std::filesystem::path& take_dir() const { return take_dir_; }
  std::int64_t written_sets() const { return written_sets_; }  // in chunks on disk
  std::int64_t buffered_sets() const { return buffered_sets_; }
  std::int64_t dropped_sets() const { return dropped_sets_; }
  std::int64_t written_bytes() const { return committed_bytes_; }  // of detections.bin

 private:
  RecordingWriter(std::filesystem::path take_dir, const SessionInfo& session,
                  RecordingWriterOptions options, int fd);
  Status WriteChunk();

  std::filesystem::path take_dir_;
  std::filesystem::path detections_path_;
  std::string session_text_body_;  // session.txt up to the lines Close rewrites
  std::size_t camera_count_ = 0;
  HostTime start_;
  RecordingWriterOptions options_;
  int fd_ = -1;  // detections.bin; -1 once closed
  // Read by other threads (a live status line) while the set thread appends.
  std::atomic<std::int64_t> committed_bytes_ = 0;  // file size after the last good chunk
  std::string chunk_;                              // chunk header space + encoded buffered sets
  std::int64_t first_buffered_index_ = 0;
  std::int64_t last_index_ = -1;  // of the last set appended
  std::int64_t buffered_sets_ = 0;
  std::atomic<std::int64_t> written_sets_ = 0;
  std::atomic<std::int64_t> dropped_sets_ = 0;
};

// Damage found while reading detections.bin. Reading goes on past it.
struct ReadWarning {
  enum class Kind {
    kTruncatedTail,  // the file ends inside a header or chunk (killed writer)
    kCorruptChunk,   // a chunk failed its checks and was skipped
  };
  Kind kind = Kind::kCorruptChunk;
  std::int64_t offset_bytes = 0;  // where the bad bytes start in the file
  std::string message;            // "detections.bin:<offset>: ..."
};

// Reads the chunks of a detections file in order, one frame set at a time,
// holding one chunk's bytes in memory. A chunk is checked whole (CRC, then
// decoded once) before any of its sets is handed out. Every count read is bounded by the bytes
// left, so bad input gives warnings or errors, never a huge allocation.
class DetectionsReader {
 public:
  // `file` is read from its start and closed by the reader; `name` is used in
  // messages. Fails on a file that is not a detections file or was written
  // for another number of cameras.
  static Result<std::unique_ptr<DetectionsReader>> FromFile(std::FILE* file, std::string name,
                                                            int camera_count, HostTime start);
  static Result<std::unique_ptr<DetectionsReader>> Open(const std::filesystem::path& path,
                                                        int camera_count, HostTime start);
  ~DetectionsReader();
  DetectionsReader(const DetectionsReader&) = delete;
  DetectionsReader& operator=(const DetectionsReader&) = delete;

  // The next frame set into *set (its vectors reused); false at the end.
  // Damage adds warnings; only a failing read of the file is an error.
  Result<bool> Next(FrameSet* set);
  const std::vector<ReadWarning>& warnings() const { return warnings_; }

 private:
  DetectionsReader(std::FILE* file, std::string name, int camera_count, HostTime start);
  // Reads chunks until one decodes (true) or the file ends (false).
  Result<bool> LoadNextChunk();
  Status ReadAt(std::int64_t offset, std::size_t size, std::string* bytes);
  Result<std::optional<std::int64_t>> FindNextChunk(std::int64_t from);
  void Warn(ReadWarning::Kind kind, std::int64_t offset, const std::string& what);

  std::FILE* file_ = nullptr;
  std::string name_;
  int camera_count_ = 0;
  HostTime start_;
  std::int64_t file_bytes_ = 0;
  std::int64_t pos_ = 0;  // offset of the next chunk header
  bool ended_ = false;
  std::string header_;
  std::string payload_;          // of the current chunk, checked
  std::size_t payload_pos_ = 0;  // where its next set starts
  std::uint32_t sets_left_ = 0;  // in the current chunk
  FrameSet scratch_;             // for checking a chunk before handing out its sets
  std::int64_t last_index_ = -1;
  std::vector<ReadWarning> warnings_;
};

// Reads a take folder written by RecordingWriter.
class RecordingReader {
 public:
  // Reads session.txt, rig.yaml and the masks, and opens detections.bin.
  static Result<std::unique_ptr<RecordingReader>> Open(const std::filesystem::path& take_dir);

  const SessionInfo& session() const { return session_; }
  // Whether the writer's Close ran (false: the take was killed or is still
  // being written), and the frame-set count it recorded then.
  bool complete() const { return complete_; }
  std::optional<std::int64_t> recorded_sets() const { return recorded_sets_; }

  Result<bool> Next(FrameSet* set) { return detections_->Next(set); }
  // All remaining frame sets.
  Result<std::vector<FrameSet>> ReadAll();
  const std::vector<ReadWarning>& warnings() const { return detections_->warnings(); }

 private:
  RecordingReader() = default;
  SessionInfo session_;
  bool complete_ = false;
  std::optional<std::int64_t> recorded_sets_;
  std::unique_ptr<DetectionsReader> detections_;
};

// Session metadata as session.txt holds it, and back. ParseSessionText fills
// everything but the rig snapshot and mask bytes (other files); errors name
// `file_name`:line.
struct SessionText {
  SessionInfo session;  // rig_snapshot and static_mask contents empty
  std::int64_t rig_bytes = 0;
  std::vector<std::optional<std::int64_t>> mask_bytes;  // per camera
  bool complete = false;
  std::optional<std::int64_t> frame_sets;
};
std::string FormatSessionText(const SessionInfo& session, bool complete,
                              std::optional<std::int64_t> frame_sets);
Result<SessionText> ParseSessionText(std::string_view text, std::string_view file_name);

// CSV of 2-D detections, one row per blob:
//
//   frame,camera,x_px,y_px,area_px,roundness,peak,sum,sequence,exposure_sensor_s,arrival_host_s[,skew_s,set_host_s]
//
// frame: the set index (>= 0); camera: the camera id; x_px, y_px: centroid,
// (0,0) the centre of the top-left pixel; area_px, roundness, peak, sum as in
// Blob; sequence: the camera's frame counter; exposure_sensor_s: exposure
// start on the camera's clock; arrival_host_s, set_host_s: host monotonic
// times relative to the session start (`origin`); skew_s as in CameraSlot.
// A row whose x_px..sum are all empty is a frame with no blobs. Times are
// printed as exact decimal nanoseconds and floats in their shortest exact form,
// so export then import reproduces the frame sets exactly, except that sets
// where no camera is present have no rows and are not exported.
//
// Import: the header line is required; columns are found by name, in any
// order; skew_s (default 0) and set_host_s (default: the mean arrival of the
// set's cameras) are optional; an unknown column is an error. Rows may come in
// any order; the sets come out sorted by frame, one slot per camera of
// `cameras` (ids map to slots). Rows of one camera in one frame must agree on
// sequence and times, and the rows of one frame on set_host_s. Errors name
// file:line and the column.
std::string FormatDetectionsCsv(std::span<const FrameSet> sets, std::span<const CameraId> cameras,
                                HostTime origin);
Result<std::vector<FrameSet>> ParseDetectionsCsv(std::string_view text, std::string_view file_name,
                                                 std::span<const CameraId> cameras,
                                                 HostTime origin);
Status WriteDetectionsCsv(const std::filesystem::path& path, std::span<const FrameSet> sets,
                          std::span<const CameraId> cameras, HostTime origin);
Result<std::vector<FrameSet>> ReadDetectionsCsv(const std::filesystem::path& path,
                                                std::span<const CameraId> cameras, HostTime origin);
// The camera ids a detections CSV names, in the order they first appear (for
// a CSV whose rig is not known yet); malformed rows are ReadDetectionsCsv's
// to report.
Result<std::vector<CameraId>> ReadDetectionsCsvCameras(const std::filesystem::path& path);

}  // namespace mocap::capture
