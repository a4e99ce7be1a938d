// The PS3 Eye protocol without hardware: register sequences against the
// rules of the notes (order, values), the SCCB handshake on a fake bridge,
// frames reassembled bit-exact from a payload generator with faults, and the
// PTS clock on synthetic arrivals with one-sided jitter.
#include "mocap/capture/internal/ps3eye_protocol.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <map>
#include <random>
#include <vector>

namespace mocap::capture::ps3eye {
namespace {

using ::testing::HasSubstr;
using Op = RegisterWrite::Op;

// --- sequences ---------------------------------------------------------------

// Index of the first step matching, or -1.
int Find(const RegisterSequence& seq, Op op, Target target, std::uint8_t reg,
         std::optional<std::uint8_t> value = std::nullopt, int from = 0) {
  for (int i = from; i < static_cast<int>(seq.size()); ++i) {
    const auto& s = seq[static_cast<std::size_t>(i)];
    if (s.op == op && s.target == target && s.reg == reg && (!value || s.value == *value)) return i;
  }
  return -1;
}

TEST(Ps3EyeSequence, StartupResetsBridgeThenSensorThenProbesId) {
  const RegisterSequence seq = StartupSequence();
  const int e7 = Find(seq, Op::kWrite, Target::kBridge, 0xE7, 0x3A);
  const int e0 = Find(seq, Op::kWrite, Target::kBridge, 0xE0, 0x08);
  ASSERT_EQ(e7, 0);
  ASSERT_EQ(e0, 1);
  ASSERT_EQ(seq[2].op, Op::kWait);
  EXPECT_EQ(seq[2].wait, std::chrono::milliseconds(100));
  const int address = Find(seq, Op::kWrite, Target::kBridge, 0xF1, 0x42);
  const int sensor_reset = Find(seq, Op::kWrite, Target::kSensor, 0x12, 0x80);
  const int id_high = Find(seq, Op::kRead, Target::kSensor, 0x0A);
  const int id_low = Find(seq, Op::kRead, Target::kSensor, 0x0B);
  EXPECT_GT(address, e0);
  EXPECT_GT(sensor_reset, address);
  EXPECT_GT(id_high, sensor_reset);
  EXPECT_GT(id_low, id_high);
  // Nothing touches the sensor before the bridge reset and the wait.
  for (int i = 0; i < 3; ++i) EXPECT_EQ(seq[static_cast<std::size_t>(i)].target, Target::kBridge);
  // Left stopped: the last step is E0=09, and nothing starts the stream.
  EXPECT_EQ(seq.back(), BridgeWrite(0xE0, 0x09));
  EXPECT_EQ(Find(seq, Op::kWrite, Target::kBridge, 0xE0, 0x00), -1);
}

TEST(Ps3EyeSequence, Com7PerModeAndFormat) {
  struct Case {
    int w, h;
    OutputFormat format;
    std::uint8_t com7;
  };
  for (const Case& c :
       {Case{640, 480, OutputFormat::kYuyv, 0x00}, Case{320, 240, OutputFormat::kYuyv, 0x40},
        Case{640, 480, OutputFormat::kRawBayer, 0x01},
        Case{320, 240, OutputFormat::kRawBayer, 0x41}}) {
    auto seq = ModeSequence(Mode{c.w, c.h, 30, c.format});
    ASSERT_TRUE(seq.ok()) << seq.status();
    const int com7 = Find(*seq, Op::kWrite, Target::kSensor, 0x12);
    ASSERT_GE(com7, 0);
    EXPECT_EQ((*seq)[static_cast<std::size_t>(com7)].value, c.com7) << c.w << " " << int(c.com7);
  }
}

TEST(Ps3EyeSequence, FrameSizeRegistersCountWordsOfTheImage) {
  // 640x480 raw: 307200 bytes = 0x012C00 words of 4; YUYV 0x025800 (as gspca).
  for (auto [format, b0, b1, b2] : {std::tuple{OutputFormat::kRawBayer, 0x01, 0x2C, 0x00},
                                    std::tuple{OutputFormat::kYuyv, 0x02, 0x58, 0x00}}) {
    auto seq = ModeSequence(Mode{640, 480, 60, format});
    ASSERT_TRUE(seq.ok());
    const int start = Find(*seq, Op::kWrite, Target::kBridge, 0x1C, 0x00);
    ASSERT_GE(start, 0);
    const auto at = [&](int k) { return (*seq)[static_cast<std::size_t>(start + k)]; };
    EXPECT_EQ(at(1), BridgeWrite(0x1D, format == OutputFormat::kYuyv ? 0x40 : 0x00));
    EXPECT_EQ(at(2), BridgeWrite(0x1D, 0x02));  // payload 0x0200 words = 2048 bytes
    EXPECT_EQ(at(3), BridgeWrite(0x1D, 0x00));
    EXPECT_EQ(at(4), BridgeWrite(0x1D, static_cast<std::uint8_t>(b0)));
    EXPECT_EQ(at(5), BridgeWrite(0x1D, static_cast<std::uint8_t>(b1)));
    EXPECT_EQ(at(6), BridgeWrite(0x1D, static_cast<std::uint8_t>(b2)));
  }
  EXPECT_EQ(FrameBytes(Mode{320, 240, 187, OutputFormat::kRawBayer}), 76800u);
  EXPECT_EQ(FrameBytes(Mode{640, 480, 30, OutputFormat::kYuyv}), 614400u);
}

TEST(Ps3EyeSequence, FrameRateRegistersFromTable) {
  auto seq = ModeSequence(Mode{320, 240, 187, OutputFormat::kRawBayer});
  ASSERT_TRUE(seq.ok());
  const int r11 = Find(*seq, Op::kWrite, Target::kSensor, 0x11);
  const int r0d = Find(*seq, Op::kWrite, Target::kSensor, 0x0D);
  const int re5 = Find(*seq, Op::kWrite, Target::kBridge, 0xE5);
  ASSERT_GE(r11, 0);
  ASSERT_GE(r0d, 0);
  ASSERT_GE(re5, 0);
  EXPECT_EQ((*seq)[static_cast<std::size_t>(r11)].value, 0x01);
  EXPECT_EQ((*seq)[static_cast<std::size_t>(r0d)].value, 0x81);
  EXPECT_EQ((*seq)[static_cast<std::size_t>(re5)].value, 0x02);
  // A rate between entries takes the one below: 70 fps VGA runs at 60.
  auto rate = FrameRateFor(Mode{640, 480, 70, OutputFormat::kRawBayer});
  ASSERT_TRUE(rate.ok());
  EXPECT_EQ(rate->fps, 60);
  EXPECT_EQ(FrameRateFor(Mode{640, 480, 75, OutputFormat::kYuyv})->fps, 75);
  EXPECT_EQ(FrameRateFor(Mode{320, 240, 2, OutputFormat::kYuyv})->fps, 2);
}

TEST(Ps3EyeSequence, ModeValidation) {
  auto too_fast_vga = FrameRateFor(Mode{640, 480, 76, OutputFormat::kRawBayer});
  ASSERT_FALSE(too_fast_vga.ok());
  EXPECT_EQ(too_fast_vga.status().code(), ErrorCode::kInvalidArgument);
  EXPECT_THAT(too_fast_vga.status().message(), HasSubstr("76 fps not supported at 640x480"));
  EXPECT_THAT(too_fast_vga.status().message(), HasSubstr("2 to 75 fps"));
  auto too_fast_qvga = ModeSequence(Mode{320, 240, 188, OutputFormat::kYuyv});
  ASSERT_FALSE(too_fast_qvga.ok());
  EXPECT_THAT(too_fast_qvga.status().message(), HasSubstr("2 to 187 fps"));
  EXPECT_FALSE(FrameRateFor(Mode{320, 240, 1, OutputFormat::kYuyv}).ok());
  EXPECT_FALSE(FrameRateFor(Mode{320, 240, 0, OutputFormat::kYuyv}).ok());
  auto odd = FrameRateFor(Mode{800, 600, 30, OutputFormat::kYuyv});
  ASSERT_FALSE(odd.ok());
  EXPECT_THAT(odd.status().message(), HasSubstr("800x600 not supported (640x480 or 320x240)"));
  EXPECT_FALSE(FrameRateFor(Mode{640, 240, 30, OutputFormat::kYuyv}).ok());
  EXPECT_TRUE(FrameRateFor(Mode{320, 240, 187, OutputFormat::kRawBayer}).ok());
}

TEST(Ps3EyeSequence, IrSettings) {
  auto seq = IrSequence(IrSettings{200, 37});
  ASSERT_TRUE(seq.ok());
  ASSERT_EQ(seq->size(), 6u);
  EXPECT_EQ((*seq)[0], SensorWrite(0x13, 0xF0));
  EXPECT_EQ((*seq)[1].op, Op::kUpdate);
  EXPECT_EQ((*seq)[1].reg, 0x64);
  EXPECT_EQ((*seq)[1].keep_mask, 0xFC);
  EXPECT_EQ((*seq)[1].value, 0x00);
  EXPECT_EQ((*seq)[2], SensorWrite(0x63, 0xAA));
  // Gain 37 = 0x25: stage 2 (0x70) | 0x05.
  EXPECT_EQ((*seq)[3], SensorWrite(0x00, 0x75));
  // Exposure 200: 0x08 = 200 >> 7 = 1, 0x10 = (400) & 0xFF = 0x90.
  EXPECT_EQ((*seq)[4], SensorWrite(0x08, 0x01));
  EXPECT_EQ((*seq)[5], SensorWrite(0x10, 0x90));
  EXPECT_EQ(GainRegisterValue(0), 0x00);
  EXPECT_EQ(GainRegisterValue(15), 0x0F);
  EXPECT_EQ(GainRegisterValue(16), 0x30);
  EXPECT_EQ(GainRegisterValue(63), 0xFF);
  EXPECT_THAT(IrSequence(IrSettings{256, 0}).status().message(),
              HasSubstr("exposure 256 out of range (0 to 255)"));
  EXPECT_THAT(IrSequence(IrSettings{10, 64}).status().message(),
              HasSubstr("gain 64 out of range (0 to 63)"));
  EXPECT_FALSE(IrSequence(IrSettings{-1, 0}).ok());
}

TEST(Ps3EyeSequence, FullStartEndsWithStreamOnAfterEverything) {
  auto seq = FullStartSequence(Mode{320, 240, 100, OutputFormat::kRawBayer}, IrSettings{50, 10});
  ASSERT_TRUE(seq.ok());
  EXPECT_EQ(seq->back(), BridgeWrite(0xE0, 0x00));
  EXPECT_EQ(Find(*seq, Op::kWrite, Target::kBridge, 0xE0, 0x00), static_cast<int>(seq->size()) - 1);
  const int com7_mode = Find(*seq, Op::kWrite, Target::kSensor, 0x12, 0x41);
  const int ir = Find(*seq, Op::kWrite, Target::kSensor, 0x13, 0xF0, com7_mode);
  EXPECT_GT(com7_mode, Find(*seq, Op::kWrite, Target::kSensor, 0x12, 0x80));
  EXPECT_GT(ir, com7_mode);
  EXPECT_EQ(StreamStopSequence(), RegisterSequence{BridgeWrite(0xE0, 0x09)});
  EXPECT_FALSE(FullStartSequence(Mode{640, 480, 90, OutputFormat::kRawBayer}, {}).ok());
}

// --- SCCB over a fake bridge -------------------------------------------------

// A bridge with a register file and an SCCB port in front of a sensor
// register file; `busy_polls` busy answers before each result, `fail` makes
// every operation end in the error status.
class FakeBridge : public BridgeBus {
 public:
  std::map<std::uint8_t, std::uint8_t> bridge, sensor;
  std::vector<std::pair<std::uint8_t, std::uint8_t>> writes;
  int busy_polls = 0;
  bool fail = false;
  int slept_ms = 0;

  Status WriteRegister(std::uint8_t reg, std::uint8_t value) override {
    writes.emplace_back(reg, value);
    bridge[reg] = value;
    if (reg == kSccbOperation) {
      pending_busy_ = busy_polls;
      if (fail) return Status::Ok();
      if (value == kSccbOpWrite) sensor[bridge[kSccbSubAddress]] = bridge[kSccbWriteData];
      if (value == kSccbOpRead) bridge[kSccbReadData] = sensor[bridge[kSccbSubAddress]];
    }
    return Status::Ok();
  }
  Result<std::uint8_t> ReadRegister(std::uint8_t reg) override {
    if (reg == kSccbStatus) {
      if (pending_busy_ > 0) {
        --pending_busy_;
        return kSccbStatusBusy;
      }
      return fail ? kSccbStatusError : kSccbStatusOk;
    }
    return bridge[reg];
  }
  void Sleep(std::chrono::milliseconds d) override { slept_ms += static_cast<int>(d.count()); }

 private:
  int pending_busy_ = 0;
};

TEST(Ps3EyeSccb, WriteAndReadThroughThePort) {
  FakeBridge bus;
  bus.busy_polls = 2;
  ASSERT_TRUE(SensorWriteOverBus(bus, 0x13, 0xF7).ok());
  EXPECT_EQ(bus.sensor[0x13], 0xF7);
  ASSERT_GE(bus.writes.size(), 3u);
  EXPECT_EQ(bus.writes[0], std::make_pair(kSccbSubAddress, std::uint8_t{0x13}));
  EXPECT_EQ(bus.writes[1], std::make_pair(kSccbWriteData, std::uint8_t{0xF7}));
  EXPECT_EQ(bus.writes[2], std::make_pair(kSccbOperation, kSccbOpWrite));
  bus.sensor[0x0A] = 0x77;
  auto read = SensorReadOverBus(bus, 0x0A);
  ASSERT_TRUE(read.ok());
  EXPECT_EQ(*read, 0x77);
  EXPECT_GT(bus.slept_ms, 0);
}

TEST(Ps3EyeSccb, ErrorAndStuckBusyFail) {
  FakeBridge bus;
  bus.fail = true;
  Status s = SensorWriteOverBus(bus, 0x11, 1);
  EXPECT_EQ(s.code(), ErrorCode::kIoError);
  EXPECT_THAT(s.message(), HasSubstr("register 0x11 failed (status 0x04)"));
  FakeBridge stuck;
  stuck.busy_polls = kSccbPollAttempts;
  EXPECT_THAT(SensorReadOverBus(stuck, 0x0B).status().message(), HasSubstr("still busy"));
}

TEST(Ps3EyeSccb, RunSequenceReadsIdAndUpdatesMaskedBits) {
  FakeBridge bus;
  bus.sensor[0x0A] = 0x77;
  bus.sensor[0x0B] = 0x21;
  bus.sensor[0x64] = 0x87;
  auto seq = FullStartSequence(Mode{640, 480, 60, OutputFormat::kRawBayer}, IrSettings{120, 20});
  ASSERT_TRUE(seq.ok());
  std::uint16_t id = 0;
  ASSERT_TRUE(RunSequence(*seq, bus, &id).ok());
  EXPECT_EQ(id, kOv7725Id);
  // The init table leaves 0x64 = 0x87; IR clears bits 0-1 of that.
  EXPECT_EQ(bus.sensor[0x64], 0x84);
  EXPECT_EQ(bus.sensor[0x13], 0xF0);
  EXPECT_EQ(bus.sensor[0x12], 0x01);
  EXPECT_EQ(bus.bridge[0xE0], 0x00);
  EXPECT_GE(bus.slept_ms, 110);
  FakeBridge broken;
  broken.fail = true;
  Status s = RunSequence(*seq, broken);
  EXPECT_THAT(s.message(), HasSubstr("register sequence step 4 (sensor 0x12)"));
}

// --- payloads ----------------------------------------------------------------

std::vector<std::uint8_t> TestImage(std::size_t bytes, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::vector<std::uint8_t> image(bytes);
  for (auto& b : image) b = static_cast<std::uint8_t>(rng());
  return image;
}

// Splits a frame into payloads as the bridge does: headers with FID, PTS
// and (on the last) EOF, 2036 data bytes each, the last one shorter.
std::vector<std::vector<std::uint8_t>> Payloads(const std::vector<std::uint8_t>& image,
                                                std::uint8_t fid, std::uint32_t pts,
                                                std::size_t payload_bytes = kPayloadBytes) {
  std::vector<std::vector<std::uint8_t>> out;
  const std::size_t data_bytes = payload_bytes - kHeaderBytes;
  for (std::size_t at = 0; at < image.size(); at += data_bytes) {
    const std::size_t n = std::min(data_bytes, image.size() - at);
    std::vector<std::uint8_t> p(kHeaderBytes + n);
    p[0] = kHeaderBytes;
    p[1] = static_cast<std::uint8_t>(kFlagEoh | kFlagPts | kFlagScr | fid |
                                     (at + n == image.size() ? kFlagEof : 0));
    for (int i = 0; i < 4; ++i) p[2 + i] = static_cast<std::uint8_t>(pts >> (8 * i));
    std::copy_n(image.begin() + static_cast<std::ptrdiff_t>(at), n, p.begin() + kHeaderBytes);
    out.push_back(std::move(p));
  }
  return out;
}

class AssemblerTest : public ::testing::Test {
 protected:
  static constexpr std::size_t kImage = 320 * 240;  // QVGA raw
  AssemblerTest() : assembler_(kImage), buffer_(kImage) { assembler_.SetBuffer(buffer_); }

  // Feeds payloads; returns the frames completed (copied out), re-arming the buffer.
  std::vector<std::pair<AssembledFrame, std::vector<std::uint8_t>>> FeedAll(
      const std::vector<std::vector<std::uint8_t>>& payloads) {
    std::vector<std::pair<AssembledFrame, std::vector<std::uint8_t>>> frames;
    for (const auto& p : payloads) {
      if (auto f = assembler_.Feed(p)) {
        frames.emplace_back(*f, std::vector<std::uint8_t>(f->pixels.begin(), f->pixels.end()));
        assembler_.SetBuffer(buffer_);
      }
    }
    return frames;
  }

  PayloadAssembler assembler_;
  std::vector<std::uint8_t> buffer_;
};

template <typename T>
void Append(std::vector<T>& a, const std::vector<T>& b) {
  a.insert(a.end(), b.begin(), b.end());
}

TEST_F(AssemblerTest, FramesBitExactWithFidToggles) {
  std::vector<std::vector<std::uint8_t>> stream;
  std::vector<std::vector<std::uint8_t>> images;
  for (int f = 0; f < 4; ++f) {
    images.push_back(TestImage(kImage, static_cast<std::uint32_t>(f)));
    Append(stream, Payloads(images.back(), static_cast<std::uint8_t>(f & 1),
                            1000u + 33u * static_cast<std::uint32_t>(f)));
  }
  auto frames = FeedAll(stream);
  ASSERT_EQ(frames.size(), 4u);
  for (std::size_t f = 0; f < 4; ++f) {
    EXPECT_EQ(frames[f].second, images[f]) << "frame " << f;
    EXPECT_EQ(frames[f].first.pts, 1000u + 33u * f);
    EXPECT_EQ(frames[f].first.sequence, static_cast<std::int64_t>(f));
    EXPECT_EQ(frames[f].first.dropped_before, 0u);
    EXPECT_EQ(frames[f].first.pixels.data(), buffer_.data());
  }
  EXPECT_EQ(assembler_.counters().frames_completed, 4u);
  EXPECT_EQ(assembler_.counters().frames_dropped(), 0u);
  EXPECT_EQ(assembler_.counters().payloads, stream.size());
}

TEST_F(AssemblerTest, SameFidNewPtsStartsAFrame) {
  std::vector<std::vector<std::uint8_t>> stream;
  const auto a = TestImage(kImage, 1), b = TestImage(kImage, 2);
  Append(stream, Payloads(a, 0, 5));
  Append(stream, Payloads(b, 0, 6));
  auto frames = FeedAll(stream);
  ASSERT_EQ(frames.size(), 2u);
  EXPECT_EQ(frames[1].second, b);
}

TEST_F(AssemblerTest, MissingEofDropsTheCutFrame) {
  auto first = Payloads(TestImage(kImage, 1), 0, 10);
  first.back()[1] &= static_cast<std::uint8_t>(~kFlagEof);  // EOF lost
  const auto good = TestImage(kImage, 2);
  std::vector<std::vector<std::uint8_t>> stream = first;
  Append(stream, Payloads(good, 1, 11));
  auto frames = FeedAll(stream);
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(frames[0].second, good);
  EXPECT_EQ(frames[0].first.sequence, 1);
  EXPECT_EQ(frames[0].first.dropped_before, 1u);
  EXPECT_EQ(assembler_.counters().dropped_no_eof, 1u);
  EXPECT_EQ(assembler_.counters().frames_dropped(), 1u);
}

TEST_F(AssemblerTest, ErrFlagDropsTheFrame) {
  auto bad = Payloads(TestImage(kImage, 1), 0, 10);
  bad[3][1] |= kFlagErr;
  std::vector<std::vector<std::uint8_t>> stream = bad;
  const auto good = TestImage(kImage, 2);
  Append(stream, Payloads(good, 1, 11));
  auto frames = FeedAll(stream);
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(frames[0].second, good);
  EXPECT_EQ(assembler_.counters().dropped_error, 1u);
  EXPECT_EQ(assembler_.counters().frames_dropped(), 1u);
}

TEST_F(AssemblerTest, ShortAndLongFramesDropped) {
  std::vector<std::vector<std::uint8_t>> stream = Payloads(TestImage(kImage - 100, 1), 0, 1);
  Append(stream, Payloads(TestImage(kImage + 1, 2), 1, 2));
  const auto good = TestImage(kImage, 3);
  Append(stream, Payloads(good, 0, 3));
  auto frames = FeedAll(stream);
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(frames[0].second, good);
  EXPECT_EQ(frames[0].first.dropped_before, 2u);
  EXPECT_EQ(frames[0].first.sequence, 2);
  EXPECT_EQ(assembler_.counters().dropped_short, 1u);
  EXPECT_EQ(assembler_.counters().dropped_long, 1u);
}

TEST_F(AssemblerTest, BadHeadersCountedAndFrameLosingOneDropped) {
  auto frame = Payloads(TestImage(kImage, 1), 0, 1);
  frame[5][0] = 11;  // wrong header length
  std::vector<std::vector<std::uint8_t>> stream = frame;
  stream.insert(stream.begin(), std::vector<std::uint8_t>{12, 0x8C});  // shorter than a header
  std::vector<std::uint8_t> no_pts(100, 0);
  no_pts[0] = 12;
  no_pts[1] = kFlagEoh;
  stream.insert(stream.begin(), no_pts);
  stream.insert(stream.begin(), std::vector<std::uint8_t>{});
  const auto good = TestImage(kImage, 2);
  Append(stream, Payloads(good, 1, 2));
  auto frames = FeedAll(stream);
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(frames[0].second, good);
  EXPECT_EQ(assembler_.counters().bad_headers, 4u);
  EXPECT_EQ(assembler_.counters().dropped_bad_header, 1u);
  EXPECT_EQ(assembler_.counters().frames_dropped(), 1u);
}

TEST_F(AssemblerTest, NoBufferDropsUntilOneIsGiven) {
  PayloadAssembler assembler(kImage);
  const auto a = TestImage(kImage, 1), b = TestImage(kImage, 2);
  for (const auto& p : Payloads(a, 0, 1)) EXPECT_FALSE(assembler.Feed(p).has_value());
  EXPECT_EQ(assembler.counters().dropped_no_buffer, 1u);
  std::vector<std::uint8_t> small(kImage - 1);
  assembler.SetBuffer(small);
  EXPECT_FALSE(assembler.has_buffer());
  assembler.SetBuffer(buffer_);
  std::optional<AssembledFrame> done;
  for (const auto& p : Payloads(b, 1, 2)) {
    if (auto f = assembler.Feed(p)) done = f;
  }
  ASSERT_TRUE(done.has_value());
  EXPECT_TRUE(std::equal(b.begin(), b.end(), done->pixels.begin()));
  EXPECT_FALSE(assembler.has_buffer());  // taken with the frame
}

TEST_F(AssemblerTest, TransfersSplitIntoPayloads) {
  const auto a = TestImage(kImage, 7), b = TestImage(kImage, 8);
  std::vector<std::uint8_t> transfer;
  for (const auto& p : Payloads(a, 0, 1)) Append(transfer, p);
  std::vector<std::uint8_t> transfer2;
  for (const auto& p : Payloads(b, 1, 2)) Append(transfer2, p);
  std::vector<std::vector<std::uint8_t>> got;
  auto on_frame = [&](const AssembledFrame& f) {
    got.emplace_back(f.pixels.begin(), f.pixels.end());
    assembler_.SetBuffer(buffer_);
  };
  // Bulk transfers of 16 payloads, the frame's last payload short.
  for (const auto* t : {&transfer, &transfer2}) {
    for (std::size_t at = 0; at < t->size(); at += 16 * kPayloadBytes) {
      const std::size_t n = std::min(16 * kPayloadBytes, t->size() - at);
      assembler_.FeedTransfer(std::span(*t).subspan(at, n), on_frame);
    }
  }
  ASSERT_EQ(got.size(), 2u);
  EXPECT_EQ(got[0], a);
  EXPECT_EQ(got[1], b);
}

TEST_F(AssemblerTest, RandomBytesNeverCompleteAWrongSizedFrame) {
  std::mt19937 rng(42);
  for (int i = 0; i < 20000; ++i) {
    std::vector<std::uint8_t> p(rng() % 2100);
    for (auto& b : p) b = static_cast<std::uint8_t>(rng());
    if (!p.empty() && rng() % 2) p[0] = 12;
    if (p.size() > 1 && rng() % 2) p[1] |= kFlagPts;
    if (auto f = assembler_.Feed(p)) {
      EXPECT_EQ(f->pixels.size(), kImage);
      assembler_.SetBuffer(buffer_);
    }
  }
  const auto& c = assembler_.counters();
  EXPECT_EQ(c.payloads, 20000u);
  EXPECT_GT(c.bad_headers, 0u);
}

// --- PTS clock ---------------------------------------------------------------

TEST(PtsClockTest, UnwrapsAcrossTheWrap) {
  auto clock = PtsClock::Create({.ticks_per_second = 1e6});
  ASSERT_TRUE(clock.ok());
  EXPECT_EQ(clock->Unwrap(0xFFFFFF00u), 0);
  EXPECT_EQ(clock->Unwrap(0xFFFFFFF0u), 0xF0);
  EXPECT_EQ(clock->Unwrap(0x00000010u), 0x110);  // wrapped
  EXPECT_EQ(clock->Unwrap(0x00000008u), 0x108);  // a small step back stays back
  EXPECT_EQ(clock->Unwrap(0x80000000u), 0x108 + 0x7FFFFFF8LL);
}

TEST(PtsClockTest, RejectsBadOptions) {
  EXPECT_FALSE(PtsClock::Create({.ticks_per_second = 0}).ok());
  EXPECT_FALSE(PtsClock::Create({.ticks_per_second = 1e6, .window = 8}).ok());
  EXPECT_FALSE(PtsClock::Create({.ticks_per_second = 1e6, .window = 64, .blocks = 40}).ok());
}

TEST(PtsClockTest, LowerEnvelopeFollowsDriftDespiteOneSidedJitter) {
  // Device clock 150 ppm fast against the host, 48 MHz nominal (an assumed
  // rate: only its use as a parameter is tested), starting near the wrap.
  const double nominal = 48e6, drift = 150e-6;
  auto clock = PtsClock::Create({.ticks_per_second = nominal, .window = 1024, .blocks = 16});
  ASSERT_TRUE(clock.ok());
  std::mt19937 rng(3);
  std::exponential_distribution<double> jitter_s(1.0 / 0.0015);  // mean 1.5 ms
  const HostTime t0 = HostTime(std::chrono::seconds(1000));
  const double latency_s = 0.004;
  const std::uint32_t pts0 = 0xF0000000u;
  double worst_s = 0.0, worst_raw_s = 0.0;
  for (int i = 0; i < 4000; ++i) {
    const double host_s = i / 187.0;  // exposure instants on the host clock
    const auto pts = static_cast<std::uint32_t>(
        pts0 + static_cast<std::uint64_t>(std::llround(host_s * (1.0 + drift) * nominal)));
    const double jitter = jitter_s(rng);
    const HostTime arrival = t0 + std::chrono::duration_cast<HostClock::duration>(
                                      std::chrono::duration<double>(host_s + latency_s + jitter));
    const HostTime mapped = clock->Add(pts, arrival);
    if (i >= 300) {
      // The fit should land at exposure + minimum latency.
      const double expected_s = host_s + latency_s;
      const double got_s = std::chrono::duration<double>(mapped - t0).count();
      worst_s = std::max(worst_s, std::abs(got_s - expected_s));
      worst_raw_s = std::max(worst_raw_s, jitter);
    }
  }
  EXPECT_LT(worst_s, 0.0004) << ::testing::Message() << "raw jitter up to " << worst_raw_s;
  EXPECT_GT(worst_raw_s, 0.005);
  // Host seconds per nominal device second is 1/(1+drift): about -150 ppm.
  EXPECT_NEAR(clock->drift_ppm(), -150.0, 20.0);
  EXPECT_EQ(clock->samples(), 1024);
  EXPECT_EQ(clock->ToSensor(48'000'000), SensorTime(std::chrono::seconds(1)));
}

}  // namespace
}  // namespace mocap::capture::ps3eye
