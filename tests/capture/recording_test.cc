#include "mocap/capture/recording.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "mocap/testing/validation.h"

namespace mocap::capture {
namespace {

namespace fs = std::filesystem;
using std::chrono::nanoseconds;
using ::testing::HasSubstr;

// A fresh folder per test, removed afterwards.
class RecordingTest : public ::testing::Test {
 protected:
  void SetUp() override {
    static std::atomic<int> counter{0};
    dir_ = fs::temp_directory_path() /
           ("mocap_recording_test_" + std::to_string(::getpid()) + "_" + std::to_string(counter++));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override {
    std::error_code ec;
    fs::permissions(dir_, fs::perms::owner_all, fs::perm_options::add, ec);
    fs::remove_all(dir_, ec);
  }
  fs::path dir_;
};

std::string ReadBytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream out;
  out << in.rdbuf();
  return out.str();
}

void WriteBytes(const fs::path& path, std::string_view bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

SessionInfo MakeSession(int cameras) {
  SessionInfo session;
  for (int c = 0; c < cameras; ++c) {
    RecordedCamera camera;
    camera.id = CameraId("usb-0000:00:14.0-" + std::to_string(c + 1) + " #cam" + std::to_string(c));
    camera.format = {640 + 16 * c, 480, c % 2 == 0 ? PixelFormat::kGrey8 : PixelFormat::kY10,
                     (640 + 16 * c) * (c % 2 == 0 ? 1 : 2) + 64};
    session.cameras.push_back(camera);
  }
  session.nominal_rate_hz = 119.88;
  session.sync = SyncMode::kFreeRunning;
  session.start = HostTime(nanoseconds(123'456'789'012'345));
  session.rig_snapshot = "cameras:\n  - id: cam0\n";
  return session;
}

// Random sets with every shape a session produces: partial sets, cameras
// with no blobs, many blobs, gaps in the index, extreme timestamps.
std::vector<FrameSet> RandomSets(std::mt19937_64& rng, const SessionInfo& session, int count) {
  std::uniform_real_distribution<double> px(-5.0, 1300.0);
  std::uniform_real_distribution<float> unit(0.0f, 1.0f);
  std::uniform_real_distribution<float> big(0.0f, 1e7f);
  std::uniform_int_distribution<std::int64_t> ns(-(std::int64_t{1} << 60), std::int64_t{1} << 60);
  std::uniform_int_distribution<int> percent(0, 99);
  std::vector<FrameSet> sets;
  std::int64_t index = 0;
  const std::int64_t start_ns = session.start.time_since_epoch().count();
  for (int i = 0; i < count; ++i) {
    FrameSet set;
    set.index = index;
    index += percent(rng) < 5 ? 3 : 1;
    set.time = HostTime(nanoseconds(start_ns + std::int64_t{i} * 8'341'675 + percent(rng)));
    for (std::size_t c = 0; c < session.cameras.size(); ++c) {
      CameraSlot slot;
      slot.detections.camera = static_cast<int>(c);
      slot.present = percent(rng) < 85;
      if (slot.present) {
        FrameDetections& d = slot.detections;
        d.sequence = std::int64_t{i} * 2 + static_cast<std::int64_t>(c) - 7;
        d.exposure_start = SensorTime(nanoseconds(ns(rng)));
        d.arrival = HostTime(nanoseconds(start_ns + ns(rng) / 1024));
        slot.skew_s = (unit(rng) - 0.5) * 0.011;
        const int roll = percent(rng);
        const int blobs = roll < 15 ? 0 : roll < 20 ? 300 + percent(rng) : percent(rng) % 40;
        for (int b = 0; b < blobs; ++b) {
          Blob blob;
          blob.centroid_px = {px(rng), px(rng)};
          blob.area_px = big(rng) * 1e-4f;
          blob.roundness = unit(rng);
          blob.peak = big(rng) * 1e-3f;
          blob.sum = big(rng);
          d.blobs.push_back(blob);
        }
      }
      set.cameras.push_back(slot);
    }
    sets.push_back(set);
  }
  return sets;
}

// The first difference between two lists of sets, "" when equal (exactly).
std::string Diff(const std::vector<FrameSet>& a, const std::vector<FrameSet>& b) {
  if (a.size() != b.size()) {
    return "set count " + std::to_string(a.size()) + " vs " + std::to_string(b.size());
  }
  for (std::size_t i = 0; i < a.size(); ++i) {
    const std::string where = "set " + std::to_string(i) + ": ";
    if (a[i].index != b[i].index) return where + "index";
    if (a[i].time != b[i].time) return where + "time";
    if (a[i].cameras.size() != b[i].cameras.size()) return where + "camera count";
    for (std::size_t c = 0; c < a[i].cameras.size(); ++c) {
      const CameraSlot& x = a[i].cameras[c];
      const CameraSlot& y = b[i].cameras[c];
      const std::string at = where + "camera " + std::to_string(c) + ": ";
      if (x.present != y.present) return at + "present";
      if (x.detections.camera != y.detections.camera) return at + "camera index";
      if (!x.present) continue;
      if (x.skew_s != y.skew_s) return at + "skew";
      if (x.detections.sequence != y.detections.sequence) return at + "sequence";
      if (x.detections.exposure_start != y.detections.exposure_start) return at + "exposure";
      if (x.detections.arrival != y.detections.arrival) return at + "arrival";
      if (x.detections.blobs.size() != y.detections.blobs.size()) return at + "blob count";
      for (std::size_t k = 0; k < x.detections.blobs.size(); ++k) {
        const Blob& p = x.detections.blobs[k];
        const Blob& q = y.detections.blobs[k];
        if (p.centroid_px != q.centroid_px || p.area_px != q.area_px ||
            p.roundness != q.roundness || p.peak != q.peak || p.sum != q.sum) {
          return at + "blob " + std::to_string(k);
        }
      }
    }
  }
  return "";
}

RecordingWriterOptions FastOptions(int sets_per_chunk) {
  RecordingWriterOptions options;
  options.sets_per_chunk = sets_per_chunk;
  options.sync_each_chunk = false;  // durability is not what these tests measure
  return options;
}

// Writes `sets` flushing every `per_chunk`, returning the end offset of each
// chunk (the first entry is the file header's end) and sets per chunk.
struct WrittenTake {
  std::vector<std::int64_t> chunk_ends;
  std::vector<int> chunk_sets;
};
WrittenTake WriteTake(const fs::path& take, const SessionInfo& session,
                      const std::vector<FrameSet>& sets, int per_chunk) {
  auto writer = RecordingWriter::Create(take, session, FastOptions(per_chunk));
  EXPECT_TRUE(writer.ok()) << writer.status();
  WrittenTake out;
  out.chunk_ends.push_back((*writer)->written_bytes());
  std::int64_t written = 0;
  for (const FrameSet& set : sets) {
    EXPECT_TRUE((*writer)->Append(set).ok());
    if ((*writer)->written_sets() != written) {
      out.chunk_sets.push_back(static_cast<int>((*writer)->written_sets() - written));
      out.chunk_ends.push_back((*writer)->written_bytes());
      written = (*writer)->written_sets();
    }
  }
  EXPECT_TRUE((*writer)->Close().ok());
  if ((*writer)->written_sets() != written) {
    out.chunk_sets.push_back(static_cast<int>((*writer)->written_sets() - written));
    out.chunk_ends.push_back((*writer)->written_bytes());
  }
  return out;
}

// Reads detections.bin bytes from memory (rewriting a file per case is slow on
// some file systems).
std::vector<FrameSet> ReadDetectionBytes(std::string bytes, const SessionInfo& session,
                                         std::vector<ReadWarning>* warnings) {
  bytes.reserve(1);  // fmemopen wants a buffer, also for an empty file
  std::FILE* file = ::fmemopen(bytes.data(), bytes.size(), "rb");
  EXPECT_NE(file, nullptr);
  auto reader = DetectionsReader::FromFile(file, "detections.bin",
                                           static_cast<int>(session.cameras.size()), session.start);
  EXPECT_TRUE(reader.ok()) << reader.status();
  if (!reader.ok()) return {};
  std::vector<FrameSet> sets;
  FrameSet set;
  while (true) {
    auto more = (*reader)->Next(&set);
    EXPECT_TRUE(more.ok()) << more.status();
    if (!more.ok() || !*more) break;
    sets.push_back(set);
  }
  *warnings = (*reader)->warnings();
  return sets;
}

std::vector<FrameSet> ReadTake(const fs::path& take, std::vector<ReadWarning>* warnings) {
  auto reader = RecordingReader::Open(take);
  EXPECT_TRUE(reader.ok()) << reader.status();
  if (!reader.ok()) return {};
  auto sets = (*reader)->ReadAll();
  EXPECT_TRUE(sets.ok()) << sets.status();
  if (warnings != nullptr) *warnings = (*reader)->warnings();
  return sets.ok() ? *sets : std::vector<FrameSet>();
}

TEST_F(RecordingTest, RandomFrameSetsRoundTripExactly) {
  std::mt19937_64 rng(7);
  const SessionInfo session = MakeSession(4);
  const std::vector<FrameSet> sets = RandomSets(rng, session, 400);
  const WrittenTake written = WriteTake(dir_ / "take", session, sets, 7);
  EXPECT_GT(written.chunk_sets.size(), 50u);  // many chunks, the last one partial
  EXPECT_EQ(written.chunk_sets.back(), 400 % 7);

  auto reader = RecordingReader::Open(dir_ / "take");
  ASSERT_TRUE(reader.ok()) << reader.status();
  EXPECT_TRUE((*reader)->complete());
  EXPECT_EQ((*reader)->recorded_sets(), 400);
  auto read = (*reader)->ReadAll();
  ASSERT_TRUE(read.ok()) << read.status();
  EXPECT_EQ(Diff(sets, *read), "");
  EXPECT_TRUE((*reader)->warnings().empty());
}

std::uint32_t LoadU32At(const std::string& bytes, std::size_t at) {
  std::uint32_t v = 0;
  for (int i = 0; i < 4; ++i)
    v |= std::uint32_t{static_cast<std::uint8_t>(bytes[at + i])} << (8 * i);
  return v;
}

// The byte layout the header documents, read by hand.
TEST_F(RecordingTest, DetectionsFileHasTheDocumentedLayout) {
  EXPECT_EQ(Crc32("123456789"), 0xCBF43926u);  // the standard check value
  EXPECT_EQ(Crc32(""), 0u);
  std::mt19937_64 rng(1);
  const SessionInfo session = MakeSession(3);
  const std::vector<FrameSet> sets = RandomSets(rng, session, 10);
  const WrittenTake written = WriteTake(dir_ / "take", session, sets, 4);
  const std::string bytes = ReadBytes(dir_ / "take" / "detections.bin");
  EXPECT_EQ(bytes.substr(0, 8), "MOCAPDET");
  EXPECT_EQ(LoadU32At(bytes, 8), 1u);
  EXPECT_EQ(LoadU32At(bytes, 12), 3u);
  std::int64_t first_index = 0;
  for (std::size_t k = 0; k + 1 < written.chunk_ends.size(); ++k) {
    const auto at = static_cast<std::size_t>(written.chunk_ends[k]);
    const std::size_t payload = static_cast<std::size_t>(written.chunk_ends[k + 1]) - at - 28;
    EXPECT_EQ(bytes.substr(at, 4), "MCHK");
    EXPECT_EQ(LoadU32At(bytes, at + 4), payload);
    EXPECT_EQ(LoadU32At(bytes, at + 8), static_cast<std::uint32_t>(written.chunk_sets[k]));
    EXPECT_EQ(LoadU32At(bytes, at + 12),
              static_cast<std::uint32_t>(sets[static_cast<std::size_t>(first_index)].index));
    EXPECT_EQ(LoadU32At(bytes, at + 16), 0u);
    EXPECT_EQ(LoadU32At(bytes, at + 20), Crc32(std::string_view(bytes).substr(at + 28, payload)));
    EXPECT_EQ(LoadU32At(bytes, at + 24), Crc32(std::string_view(bytes).substr(at, 24)));
    first_index += written.chunk_sets[k];
  }
  // The first set of the payload: index, then time after the session start.
  const std::size_t set_at = 16 + 28;
  EXPECT_EQ(LoadU32At(bytes, set_at), static_cast<std::uint32_t>(sets[0].index));
  EXPECT_EQ(LoadU32At(bytes, set_at + 8),
            static_cast<std::uint32_t>((sets[0].time - session.start).count()));
}

TEST_F(RecordingTest, MetadataRoundTripsWithRigAndMaskBytes) {
  SessionInfo session = MakeSession(3);
  session.rig_snapshot = std::string("rig:\r\n  \0binary\xff\xfe", 17) + std::string(5000, 'r');
  session.cameras[0].static_mask = std::string("\x00\x01\x02mask", 7);
  session.cameras[2].static_mask = std::string();  // present but empty
  session.cameras[1].format.pixel_format = PixelFormat::kY16;
  session.sync = SyncMode::kHardwareTrigger;
  session.nominal_rate_hz = 1.0 / 3.0;
  session.start = HostTime(nanoseconds(-42));
  {
    auto writer = RecordingWriter::Create(dir_ / "take", session, FastOptions(4));
    ASSERT_TRUE(writer.ok()) << writer.status();
    // Read while the writer is still open: a take not (yet) closed.
    auto open_reader = RecordingReader::Open(dir_ / "take");
    ASSERT_TRUE(open_reader.ok()) << open_reader.status();
    EXPECT_FALSE((*open_reader)->complete());
    EXPECT_FALSE((*open_reader)->recorded_sets().has_value());
    ASSERT_TRUE((*writer)->Close().ok());
  }
  auto reader = RecordingReader::Open(dir_ / "take");
  ASSERT_TRUE(reader.ok()) << reader.status();
  const SessionInfo& got = (*reader)->session();
  EXPECT_EQ(got.rig_snapshot, session.rig_snapshot);
  EXPECT_EQ(ReadBytes(dir_ / "take" / "rig.yaml"), session.rig_snapshot);
  ASSERT_EQ(got.cameras.size(), 3u);
  for (std::size_t c = 0; c < 3; ++c) {
    EXPECT_EQ(got.cameras[c].id, session.cameras[c].id);
    EXPECT_EQ(got.cameras[c].format, session.cameras[c].format);
    EXPECT_EQ(got.cameras[c].static_mask, session.cameras[c].static_mask) << c;
  }
  EXPECT_EQ(got.nominal_rate_hz, session.nominal_rate_hz);
  EXPECT_EQ(got.sync, session.sync);
  EXPECT_EQ(got.start, session.start);
  EXPECT_TRUE((*reader)->complete());
  EXPECT_EQ((*reader)->recorded_sets(), 0);
}

TEST_F(RecordingTest, UnflushedSetsAreAllAKilledTakeLoses) {
  std::mt19937_64 rng(3);
  const SessionInfo session = MakeSession(2);
  const std::vector<FrameSet> sets = RandomSets(rng, session, 25);
  auto writer = RecordingWriter::Create(dir_ / "take", session, FastOptions(10));
  ASSERT_TRUE(writer.ok()) << writer.status();
  for (const FrameSet& set : sets) ASSERT_TRUE((*writer)->Append(set).ok());
  EXPECT_EQ((*writer)->buffered_sets(), 5);
  // A copy of the folder now is what a kill at this instant leaves.
  fs::copy(dir_ / "take", dir_ / "killed");
  std::vector<ReadWarning> warnings;
  const std::vector<FrameSet> read = ReadTake(dir_ / "killed", &warnings);
  EXPECT_EQ(Diff(std::vector<FrameSet>(sets.begin(), sets.begin() + 20), read), "");
  EXPECT_TRUE(warnings.empty());
}

TEST_F(RecordingTest, TakeCutAtEveryByteReadsAllCompleteChunksAndWarns) {
  std::mt19937_64 rng(11);
  const SessionInfo session = MakeSession(2);
  std::vector<FrameSet> sets = RandomSets(rng, session, 14);
  for (FrameSet& set : sets) {  // small chunks, so every cut is cheap to try
    for (CameraSlot& slot : set.cameras)
      slot.detections.blobs.resize(slot.detections.blobs.size() % 3);
  }
  const WrittenTake written = WriteTake(dir_ / "take", session, sets, 3);
  const std::string full = ReadBytes(dir_ / "take" / "detections.bin");
  ASSERT_EQ(static_cast<std::int64_t>(full.size()), written.chunk_ends.back());

  for (std::size_t cut = 0; cut <= full.size(); ++cut) {
    SCOPED_TRACE("cut at " + std::to_string(cut));
    std::vector<ReadWarning> warnings;
    const std::vector<FrameSet> read = ReadDetectionBytes(full.substr(0, cut), session, &warnings);

    std::size_t whole_chunks = 0;
    while (whole_chunks + 1 < written.chunk_ends.size() &&
           written.chunk_ends[whole_chunks + 1] <= static_cast<std::int64_t>(cut)) {
      ++whole_chunks;
    }
    int expected_sets = 0;
    for (std::size_t k = 0; k < whole_chunks; ++k) expected_sets += written.chunk_sets[k];
    EXPECT_EQ(Diff(std::vector<FrameSet>(sets.begin(), sets.begin() + expected_sets), read), "");

    const bool at_boundary = std::find(written.chunk_ends.begin(), written.chunk_ends.end(),
                                       static_cast<std::int64_t>(cut)) != written.chunk_ends.end();
    if (at_boundary) {
      EXPECT_TRUE(warnings.empty()) << warnings.front().message;
    } else {
      ASSERT_EQ(warnings.size(), 1u);
      EXPECT_EQ(warnings[0].kind, ReadWarning::Kind::kTruncatedTail);
      const std::int64_t chunk_start = cut < 16 ? 0 : written.chunk_ends[whole_chunks];
      EXPECT_EQ(warnings[0].offset_bytes, chunk_start) << warnings[0].message;
      EXPECT_THAT(warnings[0].message,
                  HasSubstr("detections.bin:" + std::to_string(chunk_start) + ":"));
    }
  }
}

TEST_F(RecordingTest, FlippedByteInAMiddleChunkSkipsOnlyThatChunk) {
  std::mt19937_64 rng(5);
  const SessionInfo session = MakeSession(3);
  std::vector<FrameSet> sets = RandomSets(rng, session, 20);
  for (FrameSet& set : sets) {
    for (CameraSlot& slot : set.cameras)
      slot.detections.blobs.resize(slot.detections.blobs.size() % 4);
  }
  const WrittenTake written = WriteTake(dir_ / "take", session, sets, 4);
  ASSERT_EQ(written.chunk_sets.size(), 5u);
  const std::string full = ReadBytes(dir_ / "take" / "detections.bin");
  std::vector<FrameSet> expected = sets;
  expected.erase(expected.begin() + 8, expected.begin() + 12);  // chunk 2

  // Every byte of the chunk, header and payload alike.
  for (std::int64_t at = written.chunk_ends[2]; at < written.chunk_ends[3]; ++at) {
    SCOPED_TRACE("flip at " + std::to_string(at));
    std::string damaged = full;
    damaged[static_cast<std::size_t>(at)] ^= static_cast<char>(1 << (at % 8));
    std::vector<ReadWarning> warnings;
    const std::vector<FrameSet> read = ReadDetectionBytes(damaged, session, &warnings);
    EXPECT_EQ(Diff(expected, read), "");
    ASSERT_EQ(warnings.size(), 1u);
    EXPECT_EQ(warnings[0].kind, ReadWarning::Kind::kCorruptChunk);
    EXPECT_EQ(warnings[0].offset_bytes, written.chunk_ends[2]);
    EXPECT_THAT(warnings[0].message,
                HasSubstr("detections.bin:" + std::to_string(written.chunk_ends[2]) + ":"));
  }
}

TEST_F(RecordingTest, GarbageBetweenChunksIsSkippedByResynchronising) {
  std::mt19937_64 rng(9);
  const SessionInfo session = MakeSession(2);
  const std::vector<FrameSet> sets = RandomSets(rng, session, 12);
  const WrittenTake written = WriteTake(dir_ / "take", session, sets, 4);
  std::string bytes = ReadBytes(dir_ / "take" / "detections.bin");
  const auto at = static_cast<std::size_t>(written.chunk_ends[1]);
  bytes.insert(at, "MCHK garbage MCHK\x01\x02");  // includes false magics
  WriteBytes(dir_ / "take" / "detections.bin", bytes);
  std::vector<ReadWarning> warnings;
  EXPECT_EQ(Diff(sets, ReadTake(dir_ / "take", &warnings)), "");
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_EQ(warnings[0].kind, ReadWarning::Kind::kCorruptChunk);
  EXPECT_EQ(warnings[0].offset_bytes, written.chunk_ends[1]);
}

TEST_F(RecordingTest, CsvExportThenImportReproducesTheSets) {
  std::mt19937_64 rng(13);
  const SessionInfo session = MakeSession(3);
  const std::vector<FrameSet> sets = RandomSets(rng, session, 150);
  std::vector<CameraId> ids;
  for (const RecordedCamera& c : session.cameras) ids.push_back(c.id);
  ASSERT_TRUE(WriteDetectionsCsv(dir_ / "det.csv", sets, ids, session.start).ok());
  auto imported = ReadDetectionsCsv(dir_ / "det.csv", ids, session.start);
  ASSERT_TRUE(imported.ok()) << imported.status();
  std::vector<FrameSet> expected;  // sets without any camera have no rows
  for (const FrameSet& set : sets) {
    if (set.present_count() > 0) expected.push_back(set);
  }
  ASSERT_LT(expected.size(), sets.size() + 1);
  EXPECT_EQ(Diff(expected, *imported), "");
  // The cameras the CSV names, each once (in order of first appearance).
  const auto cameras = ReadDetectionsCsvCameras(dir_ / "det.csv");
  ASSERT_TRUE(cameras.ok()) << cameras.status();
  EXPECT_THAT(*cameras, ::testing::UnorderedElementsAreArray(ids));
}

TEST_F(RecordingTest, CsvImportOfOutsideDataWithoutOptionalColumns) {
  const std::vector<CameraId> ids = {CameraId("left"), CameraId("right")};
  const HostTime origin(nanoseconds(1'000'000'000));
  const std::string csv =
      "\xEF\xBB\xBF"
      "camera,frame,x_px,y_px,area_px,roundness,peak,sum,sequence,exposure_sensor_s,arrival_host_"
      "s\r\n"
      "right,4,10.5,20.25,12,0.9,200,1500,41,5.5,0.25\r\n"
      "left,4,1,2,3,1,4,5,40,7,0.5\r\n"
      "\r\n"
      "right,4,30,40,8,0.8,100,900,41,5.5,0.25\r\n"
      "left,2,,,,,,,38,6.9,0.1\r\n";
  auto sets = ParseDetectionsCsv(csv, "outside.csv", ids, origin);
  ASSERT_TRUE(sets.ok()) << sets.status();
  ASSERT_EQ(sets->size(), 2u);
  const FrameSet& first = (*sets)[0];
  EXPECT_EQ(first.index, 2);
  EXPECT_TRUE(first.cameras[0].present);
  EXPECT_TRUE(first.cameras[0].detections.blobs.empty());
  EXPECT_FALSE(first.cameras[1].present);
  EXPECT_EQ(first.time, origin + nanoseconds(100'000'000));
  const FrameSet& second = (*sets)[1];
  EXPECT_EQ(second.index, 4);
  ASSERT_EQ(second.cameras[1].detections.blobs.size(), 2u);
  EXPECT_EQ(second.cameras[1].detections.blobs[1].centroid_px, Eigen::Vector2d(30, 40));
  EXPECT_EQ(second.cameras[1].detections.sequence, 41);
  EXPECT_EQ(second.cameras[1].detections.camera, 1);
  EXPECT_EQ(second.cameras[1].detections.exposure_start, SensorTime(nanoseconds(5'500'000'000)));
  EXPECT_EQ(second.cameras[1].detections.arrival, origin + nanoseconds(250'000'000));
  EXPECT_EQ(second.cameras[1].skew_s, 0.0);
  EXPECT_EQ(second.time, origin + nanoseconds(375'000'000));  // mean arrival
}

TEST_F(RecordingTest, CsvErrorsNameFileLineAndColumn) {
  const std::vector<CameraId> ids = {CameraId("a"), CameraId("b")};
  const std::string header =
      "frame,camera,x_px,y_px,area_px,roundness,peak,sum,sequence,exposure_sensor_s,arrival_host_"
      "s\n";
  const std::string good = "0,a,1,2,3,1,4,5,10,1.0,0.5\n";
  struct Case {
    std::string text;
    std::string expected;
  };
  const std::vector<Case> cases = {
      {"", "in.csv: empty"},
      {"frame,camera\n" + good, "in.csv:1: header lacks column 'x_px'"},
      {"frame,camera,x_px,y_px,area_px,roundness,peak,sum,sequence,exposure_sensor_s,arrival_host_"
       "s,"
       "colour\n",
       "in.csv:1: unknown column 'colour'"},
      {header + good + "1,a,oops,2,3,1,4,5,10,1.0,0.5\n",
       "in.csv:3: column x_px: expected a number"},
      {header + good + "1,c,1,2,3,1,4,5,10,1.0,0.5\n", "in.csv:3: column camera: not a camera"},
      {header + "-1,a,1,2,3,1,4,5,10,1.0,0.5\n", "in.csv:2: column frame"},
      {header + "0,a,1,2,3,1,4,5,10,1.0\n", "in.csv:2: 10 fields, the header has 11"},
      {header + good + "0,a,1,2,3,1,4,5,11,1.0,0.5\n",
       "in.csv:3: column sequence: differs from line 2"},
      {header + good + "0,a,1,2,3,1,4,5,10,1.5,0.5\n", "in.csv:3: column exposure_sensor_s"},
      {header + "0,a,1,,3,1,4,5,10,1.0,0.5\n", "in.csv:2: column y_px"},
      {header + "0,a,1,2,1e99,1,4,5,10,1.0,0.5\n", "in.csv:2: column area_px"},
      {header + "0,a,1,2,3,1,4,nan,10,1.0,0.5\n", "in.csv:2: column sum"},
      {header + "0,a,1,2,3,1,4,5,10,1.0,1e300\n", "in.csv:2: column arrival_host_s"},
  };
  for (const Case& c : cases) {
    auto sets = ParseDetectionsCsv(c.text, "in.csv", ids, HostTime());
    ASSERT_FALSE(sets.ok()) << c.text;
    EXPECT_EQ(sets.status().code(), ErrorCode::kParseError);
    EXPECT_THAT(sets.status().message(), HasSubstr(c.expected));
  }
  auto missing = ReadDetectionsCsv(dir_ / "none.csv", ids, HostTime());
  EXPECT_EQ(missing.status().code(), ErrorCode::kNotFound);
}

TEST_F(RecordingTest, WriterRefusesBadFoldersWithClearErrors) {
  const SessionInfo session = MakeSession(2);
  WriteBytes(dir_ / "plain_file", "x");
  auto under_file = RecordingWriter::Create(dir_ / "plain_file" / "take", session);
  ASSERT_FALSE(under_file.ok());
  EXPECT_EQ(under_file.status().code(), ErrorCode::kIoError);
  EXPECT_THAT(under_file.status().message(), HasSubstr("plain_file/take"));

  fs::create_directories(dir_ / "used");
  WriteBytes(dir_ / "used" / "old.txt", "keep me");
  auto non_empty = RecordingWriter::Create(dir_ / "used", session);
  ASSERT_FALSE(non_empty.ok());
  EXPECT_EQ(non_empty.status().code(), ErrorCode::kFailedPrecondition);
  EXPECT_THAT(non_empty.status().message(), HasSubstr("not empty"));
  EXPECT_EQ(ReadBytes(dir_ / "used" / "old.txt"), "keep me");
  EXPECT_EQ(std::distance(fs::directory_iterator(dir_ / "used"), fs::directory_iterator()), 1);

  if (::geteuid() != 0) {  // root writes anywhere
    fs::create_directories(dir_ / "locked");
    fs::permissions(dir_ / "locked", fs::perms::owner_read | fs::perms::owner_exec);
    auto locked = RecordingWriter::Create(dir_ / "locked" / "take", session);
    ASSERT_FALSE(locked.ok());
    EXPECT_EQ(locked.status().code(), ErrorCode::kIoError);
    EXPECT_THAT(locked.status().message(), HasSubstr("locked/take"));
    fs::permissions(dir_ / "locked", fs::perms::owner_all);
  }

  fs::create_directories(dir_ / "empty");
  EXPECT_TRUE(RecordingWriter::Create(dir_ / "empty", session).ok());
}

TEST_F(RecordingTest, WriterRejectsBadSessionsAndSets) {
  SessionInfo comma = MakeSession(2);
  comma.cameras[1].id = CameraId("a,b");
  EXPECT_EQ(RecordingWriter::Create(dir_ / "t1", comma).status().code(),
            ErrorCode::kInvalidArgument);
  SessionInfo twice = MakeSession(2);
  twice.cameras[1].id = twice.cameras[0].id;
  EXPECT_EQ(RecordingWriter::Create(dir_ / "t2", twice).status().code(),
            ErrorCode::kInvalidArgument);
  EXPECT_FALSE(fs::exists(dir_ / "t1"));

  const SessionInfo session = MakeSession(2);
  auto writer = RecordingWriter::Create(dir_ / "t3", session, FastOptions(4));
  ASSERT_TRUE(writer.ok()) << writer.status();
  FrameSet set;
  set.index = 5;
  set.cameras.resize(1);
  EXPECT_EQ((*writer)->Append(set).code(), ErrorCode::kInvalidArgument);  // one slot of two
  set.cameras.resize(2);
  set.cameras[1].detections.camera = 1;
  EXPECT_TRUE((*writer)->Append(set).ok());
  EXPECT_EQ((*writer)->Append(set).code(), ErrorCode::kInvalidArgument);  // index repeats
  set.index = 6;
  set.cameras[0].present = true;
  set.cameras[0].detections.camera = 1;  // wrong slot
  EXPECT_EQ((*writer)->Append(set).code(), ErrorCode::kInvalidArgument);
  ASSERT_TRUE((*writer)->Close().ok());
  const Status closed = (*writer)->Append(set);
  EXPECT_EQ(closed.code(), ErrorCode::kFailedPrecondition);
  EXPECT_THAT(closed.message(), HasSubstr("closed"));
}

// Disk full, injected with a file-size limit: the failed chunk leaves the file
// as it was, the sets are kept and written once there is room again.
TEST_F(RecordingTest, DiskFullKeepsWhatWasWrittenAndRetries) {
  std::mt19937_64 rng(17);
  const SessionInfo session = MakeSession(2);
  const std::vector<FrameSet> sets = RandomSets(rng, session, 40);
  RecordingWriterOptions options = FastOptions(4);
  options.max_buffered_sets = 12;
  auto writer = RecordingWriter::Create(dir_ / "take", session, options);
  ASSERT_TRUE(writer.ok()) << writer.status();
  for (int i = 0; i < 8; ++i)
    ASSERT_TRUE((*writer)->Append(sets[static_cast<std::size_t>(i)]).ok());
  const std::int64_t good_bytes = (*writer)->written_bytes();

  rlimit old_limit{};
  ASSERT_EQ(::getrlimit(RLIMIT_FSIZE, &old_limit), 0);
  const auto old_handler = ::signal(SIGXFSZ, SIG_IGN);  // EFBIG instead of a signal
  rlimit limit = old_limit;
  limit.rlim_cur = static_cast<rlim_t>(good_bytes + 40);  // room for part of a chunk only
  ASSERT_EQ(::setrlimit(RLIMIT_FSIZE, &limit), 0);
  Status first_failure;
  int dropped_errors = 0;
  for (int i = 8; i < 40; ++i) {
    const Status status = (*writer)->Append(sets[static_cast<std::size_t>(i)]);
    if (!status.ok() && first_failure.ok()) first_failure = status;
    if (!status.ok() && status.message().find("dropped") != std::string::npos) ++dropped_errors;
    if (i == 20) break;
  }
  const std::int64_t size_while_full =
      static_cast<std::int64_t>(fs::file_size(dir_ / "take" / "detections.bin"));
  ASSERT_EQ(::setrlimit(RLIMIT_FSIZE, &old_limit), 0);
  ::signal(SIGXFSZ, old_handler);

  EXPECT_EQ(first_failure.code(), ErrorCode::kIoError);
  EXPECT_THAT(first_failure.message(), HasSubstr("detections.bin"));
  EXPECT_EQ(size_while_full, good_bytes);  // the partial chunk was cut off
  EXPECT_EQ((*writer)->buffered_sets(), 12);
  EXPECT_EQ((*writer)->dropped_sets(), 1);  // set 20 found the buffer full
  EXPECT_EQ(dropped_errors, 1);
  {
    std::vector<ReadWarning> warnings;  // what is on disk reads cleanly meanwhile
    EXPECT_EQ(Diff(std::vector<FrameSet>(sets.begin(), sets.begin() + 8),
                   ReadTake(dir_ / "take", &warnings)),
              "");
    EXPECT_TRUE(warnings.empty());
  }
  ASSERT_TRUE((*writer)->Close().ok());
  std::vector<ReadWarning> warnings;
  EXPECT_EQ(Diff(std::vector<FrameSet>(sets.begin(), sets.begin() + 20),
                 ReadTake(dir_ / "take", &warnings)),
            "");
  EXPECT_TRUE(warnings.empty());
}

TEST_F(RecordingTest, ReaderErrorsOnBadTakes) {
  auto not_take = RecordingReader::Open(dir_);
  EXPECT_EQ(not_take.status().code(), ErrorCode::kNotFound);
  EXPECT_THAT(not_take.status().message(), HasSubstr("session.txt"));

  const SessionInfo session = MakeSession(2);
  WriteTake(dir_ / "take", session, {}, 4);
  const std::string text = ReadBytes(dir_ / "take" / "session.txt");

  WriteBytes(dir_ / "take" / "session.txt", text + "colour = red\n");
  auto unknown = RecordingReader::Open(dir_ / "take");
  EXPECT_EQ(unknown.status().code(), ErrorCode::kParseError);
  const int last_line = static_cast<int>(std::count(text.begin(), text.end(), '\n')) + 1;
  EXPECT_THAT(unknown.status().message(),
              HasSubstr("session.txt:" + std::to_string(last_line) + ": unknown key 'colour'"));

  std::string bad_width = text;
  bad_width.replace(bad_width.find("camera.1.width_px = "), 24, "camera.1.width_px = -5\n#");
  WriteBytes(dir_ / "take" / "session.txt", bad_width);
  auto width = RecordingReader::Open(dir_ / "take");
  EXPECT_EQ(width.status().code(), ErrorCode::kParseError);
  EXPECT_THAT(width.status().message(), HasSubstr("camera.1.width_px"));

  WriteBytes(dir_ / "take" / "session.txt", text);
  WriteBytes(dir_ / "take" / "rig.yaml", "changed");
  auto rig = RecordingReader::Open(dir_ / "take");
  EXPECT_EQ(rig.status().code(), ErrorCode::kParseError);
  EXPECT_THAT(rig.status().message(), HasSubstr("rig.yaml"));
  WriteBytes(dir_ / "take" / "rig.yaml", session.rig_snapshot);

  WriteBytes(dir_ / "take" / "detections.bin", "NOTMOCAP................");
  auto magic = RecordingReader::Open(dir_ / "take");
  EXPECT_EQ(magic.status().code(), ErrorCode::kParseError);
  EXPECT_THAT(magic.status().message(), HasSubstr("not a detections file"));

  // A detections file written for three cameras under a two-camera session.
  WriteTake(dir_ / "three", MakeSession(3), {}, 4);
  fs::copy_file(dir_ / "three" / "detections.bin", dir_ / "take" / "detections.bin",
                fs::copy_options::overwrite_existing);
  auto cameras = RecordingReader::Open(dir_ / "take");
  EXPECT_EQ(cameras.status().code(), ErrorCode::kParseError);
  EXPECT_THAT(cameras.status().message(), HasSubstr("written for 3 cameras"));
}

TEST(SessionTextTest, RejectsRepeatedKeysAndBadValuesWithLines) {
  const std::string text = FormatSessionText(MakeSession(1), true, 12);
  auto parsed = ParseSessionText(text, "s.txt");
  ASSERT_TRUE(parsed.ok()) << parsed.status();
  EXPECT_EQ(parsed->frame_sets, 12);
  EXPECT_TRUE(parsed->complete);

  auto repeated = ParseSessionText(text + "sync = free\n", "s.txt");
  EXPECT_THAT(repeated.status().message(), HasSubstr("repeats line"));
  auto no_equals = ParseSessionText("format mocap\n", "s.txt");
  EXPECT_THAT(no_equals.status().message(), HasSubstr("s.txt:1: expected 'key = value'"));
  std::string sync = text;
  sync.replace(sync.find("sync = free"), 11, "sync = maybe");
  EXPECT_THAT(ParseSessionText(sync, "s.txt").status().message(), HasSubstr("sync"));
}

// Messages name the camera, its id or the rate in words.
TEST(SessionInfoTest, ValidateNamesTheInvalidField) {
  using Spoil = testing::SpoiledField<SessionInfo>;
  testing::ExpectErrorsNameFields(
      MakeSession(2), ValidateSessionInfo,
      {
          Spoil{"cameras, got 0", [](SessionInfo& s) { s.cameras.clear(); }},
          Spoil{"camera 1 id", [](SessionInfo& s) { s.cameras[1].id = CameraId("a,b"); }},
          Spoil{"appears twice", [](SessionInfo& s) { s.cameras[1].id = s.cameras[0].id; }},
          Spoil{"frame size", [](SessionInfo& s) { s.cameras[0].format.width_px = 0; }},
          Spoil{"frame stride", [](SessionInfo& s) { s.cameras[1].format.stride_bytes = 1; }},
          Spoil{"nominal rate", [](SessionInfo& s) { s.nominal_rate_hz = 0.0; }},
          Spoil{
              "nominal rate",
              [](SessionInfo& s) { s.nominal_rate_hz = std::numeric_limits<double>::quiet_NaN(); }},
      });
}

}  // namespace
}  // namespace mocap::capture
