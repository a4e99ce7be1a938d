#include "mocap/capture/internal/ps3eye_protocol.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <iterator>
#include <string>

namespace mocap::capture::ps3eye {
namespace {

using Op = RegisterWrite::Op;

struct RegValue {
  std::uint8_t reg;
  std::uint8_t value;
};

// Bridge set-up for the OV7725, after gspca ov534.c bridge_init_772x: clocks,
// the sensor's power and GPIO pins, and the UVC payload header switched on
// (indirect register 0x0A through 0x1C/0x1D). Size and input format follow in
// the mode sequence.
constexpr RegValue kBridgeInit[] = {
    {0x88, 0xF8}, {0x89, 0xFF}, {0x76, 0x03}, {0x92, 0x01}, {0x93, 0x18}, {0x94, 0x10},
    {0x95, 0x10}, {0xE2, 0x00}, {0xE7, 0x3E}, {0x96, 0x00}, {0x97, 0x20}, {0x97, 0x20},
    {0x97, 0x20}, {0x97, 0x0A}, {0x97, 0x3F}, {0x97, 0x4A}, {0x97, 0x20}, {0x97, 0x15},
    {0x97, 0x0B}, {0x8E, 0x40}, {0x1F, 0x81}, {0x34, 0x05}, {0xE3, 0x04}, {0x88, 0x00},
    {0x89, 0x00}, {0x76, 0x00}, {0xE7, 0x2E}, {0x31, 0xF9}, {0x25, 0x42}, {0x21, 0xF0},
    {0x1C, 0x0A}, {0x1D, 0x08}, {0x1D, 0x0E},  // UVC header on
    {0xE5, 0x04},
};

// Sensor defaults after reset, after PS3EYEDriver's ov772x init (a shorter
// form of gspca's sensor_init_772x): clock, AEC/AGC window and limits, DSP
// defaults, de-noise off. IR settings override exposure, gain and the autos.
constexpr RegValue kSensorInit[] = {
    {0x3D, 0x00}, {0x11, 0x01}, {0x14, 0x40}, {0x15, 0x00}, {0x63, 0xAA},
    {0x64, 0x87}, {0x66, 0x00}, {0x20, 0x10}, {0x4E, 0x0F}, {0x3E, 0xF3},
    {0x0D, 0x41}, {0x32, 0x00}, {0x13, 0xF0}, {0x22, 0x7F}, {0x23, 0x03},
    {0x24, 0x40}, {0x25, 0x30}, {0x26, 0xA1}, {0x2A, 0x00}, {0x2B, 0x00},
    {0x13, 0xF7}, {0x0C, 0xC0}, {0x11, 0x00}, {0x0D, 0x41}, {0x8E, 0x00},
};

// Sensor window per resolution (HSTART, HSIZE, VSTART, VSIZE, HOutSize,
// VOutSize, 0x65), as gspca's sensor_start_{vga,qvga}_772x.
constexpr RegValue kSensorWindowVga[] = {{0x17, 0x26}, {0x18, 0xA0}, {0x19, 0x07}, {0x1A, 0xF0},
                                         {0x29, 0xA0}, {0x2C, 0xF0}, {0x65, 0x20}};
constexpr RegValue kSensorWindowQvga[] = {{0x17, 0x3F}, {0x18, 0x50}, {0x19, 0x03}, {0x1A, 0x78},
                                          {0x29, 0x50}, {0x2C, 0x78}, {0x65, 0x2F}};

// Frame rates, highest first: PS3EYEDriver's extended tables (which reach
// 75 fps VGA and 187 fps QVGA) without the entries it marks as corrupting the
// video (83 fps VGA, 205 and 290 fps QVGA).
constexpr FrameRateSetting kRatesVga[] = {
    {75, 0x01, 0x81, 0x02}, {60, 0x00, 0x41, 0x04}, {50, 0x01, 0x41, 0x02}, {40, 0x02, 0xC1, 0x04},
    {30, 0x04, 0x81, 0x02}, {25, 0x00, 0x01, 0x02}, {20, 0x04, 0x41, 0x02}, {15, 0x09, 0x81, 0x02},
    {10, 0x09, 0x41, 0x02}, {8, 0x02, 0x01, 0x02},  {5, 0x04, 0x01, 0x02},  {3, 0x06, 0x01, 0x02},
    {2, 0x09, 0x01, 0x02},
};
constexpr FrameRateSetting kRatesQvga[] = {
    {187, 0x01, 0x81, 0x02}, {150, 0x00, 0x41, 0x04}, {137, 0x02, 0xC1, 0x02},
    {125, 0x01, 0x41, 0x02}, {100, 0x02, 0xC1, 0x04}, {90, 0x03, 0x81, 0x02},
    {75, 0x04, 0x81, 0x02},  {60, 0x04, 0xC1, 0x04},  {50, 0x04, 0x41, 0x02},
    {40, 0x06, 0x81, 0x03},  {37, 0x00, 0x01, 0x04},  {30, 0x04, 0x41, 0x04},
    {17, 0x18, 0xC1, 0x02},  {15, 0x18, 0x81, 0x02},  {12, 0x02, 0x01, 0x04},
    {10, 0x18, 0x41, 0x02},  {7, 0x04, 0x01, 0x04},   {5, 0x06, 0x01, 0x04},
    {3, 0x09, 0x01, 0x04},   {2, 0x18, 0x01, 0x02},
};

void AppendBridge(RegisterSequence& out, std::span<const RegValue> table) {
  for (const auto& rv : table) out.push_back(BridgeWrite(rv.reg, rv.value));
}
void AppendSensor(RegisterSequence& out, std::span<const RegValue> table) {
  for (const auto& rv : table) out.push_back(SensorWrite(rv.reg, rv.value));
}

bool IsVga(const Mode& mode) { return mode.width_px == 640 && mode.height_px == 480; }
bool IsQvga(const Mode& mode) { return mode.width_px == 320 && mode.height_px == 240; }

std::string Hex(std::uint8_t v) {
  static constexpr char kDigits[] = "0123456789ABCDEF";
  return std::string("0x") + kDigits[v >> 4] + kDigits[v & 0xF];
}

// Polls the SCCB status register until the last operation has finished.
Status AwaitSccb(BridgeBus& bus, std::uint8_t reg, const char* what) {
  for (int attempt = 0; attempt < kSccbPollAttempts; ++attempt) {
    MOCAP_ASSIGN_OR_RETURN(const std::uint8_t status, bus.ReadRegister(kSccbStatus));
    if (status == kSccbStatusOk) return Status::Ok();
    if (status != kSccbStatusBusy) {
      return IoError(std::string("PS3 Eye: SCCB ") + what + " of sensor register " + Hex(reg) +
                     " failed (status " + Hex(status) + ")");
    }
    bus.Sleep(std::chrono::milliseconds(1));
  }
  return IoError(std::string("PS3 Eye: SCCB ") + what + " of sensor register " + Hex(reg) +
                 " still busy after " + std::to_string(kSccbPollAttempts) + " polls");
}

std::uint32_t ReadLe32(const std::uint8_t* p) {
  return static_cast<std::uint32_t>(p[0]) | (static_cast<std::uint32_t>(p[1]) << 8) |
         (static_cast<std::uint32_t>(p[2]) << 16) | (static_cast<std::uint32_t>(p[3]) << 24);
}

}  // namespace

RegisterWrite BridgeWrite(std::uint8_t reg, std::uint8_t value) {
  return {Op::kWrite, Target::kBridge, reg, value, 0xFF, {}};
}
RegisterWrite SensorWrite(std::uint8_t reg, std::uint8_t value) {
  return {Op::kWrite, Target::kSensor, reg, value, 0xFF, {}};
}
RegisterWrite SensorRead(std::uint8_t reg) {
  return {Op::kRead, Target::kSensor, reg, 0, 0xFF, {}};
}
RegisterWrite SensorUpdate(std::uint8_t reg, std::uint8_t keep_mask, std::uint8_t set_bits) {
  return {Op::kUpdate, Target::kSensor, reg, set_bits, keep_mask, {}};
}
RegisterWrite Wait(std::chrono::milliseconds wait) {
  return {Op::kWait, Target::kBridge, 0, 0, 0xFF, wait};
}

Result<FrameRateSetting> FrameRateFor(const Mode& mode) {
  if (mode.format != OutputFormat::kRawBayer && mode.format != OutputFormat::kYuyv) {
    return InvalidArgumentError("PS3 Eye: unknown output format");
  }
  std::span<const FrameRateSetting> table;
  int max_fps = 0;
  if (IsVga(mode)) {
    table = kRatesVga;
    max_fps = kMaxFpsVga;
  } else if (IsQvga(mode)) {
    table = kRatesQvga;
    max_fps = kMaxFpsQvga;
  } else {
    return InvalidArgumentError("PS3 Eye: mode " + std::to_string(mode.width_px) + "x" +
                                std::to_string(mode.height_px) +
                                " not supported (640x480 or 320x240)");
  }
  if (mode.fps < kMinFps || mode.fps > max_fps) {
    return InvalidArgumentError("PS3 Eye: " + std::to_string(mode.fps) + " fps not supported at " +
                                std::to_string(mode.width_px) + "x" +
                                std::to_string(mode.height_px) + " (" + std::to_string(kMinFps) +
                                " to " + std::to_string(max_fps) + " fps)");
  }
  for (const auto& entry : table) {
    if (mode.fps >= entry.fps) return entry;
  }
  return table.back();  // unreachable: the last entry is kMinFps
}

std::size_t FrameBytes(const Mode& mode) {
  const std::size_t bytes_per_pixel = mode.format == OutputFormat::kYuyv ? 2 : 1;
  return static_cast<std::size_t>(std::max(mode.width_px, 0)) *
         static_cast<std::size_t>(std::max(mode.height_px, 0)) * bytes_per_pixel;
}

RegisterSequence StartupSequence() {
  RegisterSequence out;
  // Bridge reset first: the SCCB port is only usable after it.
  out.push_back(BridgeWrite(kBridgeSysCtrl, 0x3A));
  out.push_back(BridgeWrite(kBridgeReset, 0x08));
  out.push_back(Wait(std::chrono::milliseconds(100)));
  out.push_back(BridgeWrite(kSccbAddress, kSensorBusAddress));
  out.push_back(SensorWrite(kSensorCom7, kSensorResetValue));
  out.push_back(Wait(std::chrono::milliseconds(10)));
  // The first read after reset can return stale data, so each id register is
  // read twice (as PS3EYEDriver does); RunSequence keeps the last value.
  out.push_back(SensorRead(kSensorIdHigh));
  out.push_back(SensorRead(kSensorIdHigh));
  out.push_back(SensorRead(kSensorIdLow));
  out.push_back(SensorRead(kSensorIdLow));
  AppendBridge(out, kBridgeInit);
  AppendSensor(out, kSensorInit);
  out.push_back(BridgeWrite(kBridgeReset, kBridgeStreamOff));
  return out;
}

Result<RegisterSequence> ModeSequence(const Mode& mode) {
  MOCAP_ASSIGN_OR_RETURN(const FrameRateSetting rate, FrameRateFor(mode));
  const bool raw = mode.format == OutputFormat::kRawBayer;
  const bool vga = IsVga(mode);
  RegisterSequence out;
  // Bridge video format (indirect registers through 0x1C/0x1D): input format,
  // payload size and frame size, both in units of 4 bytes, big-endian.
  const std::uint32_t payload_words = kPayloadBytes / 4;
  const auto frame_words = static_cast<std::uint32_t>(FrameBytes(mode) / 4);
  out.push_back(BridgeWrite(0x1C, 0x00));
  out.push_back(BridgeWrite(0x1D, raw ? 0x00 : 0x40));
  out.push_back(BridgeWrite(0x1D, static_cast<std::uint8_t>(payload_words >> 8)));
  out.push_back(BridgeWrite(0x1D, static_cast<std::uint8_t>(payload_words & 0xFF)));
  out.push_back(BridgeWrite(0x1D, static_cast<std::uint8_t>(frame_words >> 16)));
  out.push_back(BridgeWrite(0x1D, static_cast<std::uint8_t>((frame_words >> 8) & 0xFF)));
  out.push_back(BridgeWrite(0x1D, static_cast<std::uint8_t>(frame_words & 0xFF)));
  // Output window in units of 8 pixels.
  out.push_back(BridgeWrite(0xC0, static_cast<std::uint8_t>(mode.width_px / 8)));
  out.push_back(BridgeWrite(0xC1, static_cast<std::uint8_t>(mode.height_px / 8)));
  if (raw) {
    // Raw input, no colour processing in the bridge (PS3EYEDriver).
    AppendBridge(
        out,
        std::initializer_list<RegValue>{
            {0xC2, 0x01}, {0xC3, 0x01}, {0x50, 0x89}, {0x88, 0x08}, {0x8D, 0x00}, {0x8E, 0x00}});
  } else {
    // YUV input (gspca).
    AppendBridge(out, std::initializer_list<RegValue>{
                          {0xC2, 0x0C}, {0xC3, 0x69}, {0x8D, 0x1C}, {0x8E, 0x80}});
  }
  const std::uint8_t com7 = static_cast<std::uint8_t>((vga ? 0x00 : 0x40) | (raw ? 0x01 : 0x00));
  out.push_back(SensorWrite(kSensorCom7, com7));
  AppendSensor(out, vga ? std::span<const RegValue>(kSensorWindowVga)
                        : std::span<const RegValue>(kSensorWindowQvga));
  // DSP output select: raw data (0x02) or the YUV path (0x00).
  out.push_back(SensorWrite(0x67, raw ? 0x02 : 0x00));
  out.push_back(SensorWrite(kSensorClock, rate.clkrc));
  out.push_back(SensorWrite(kSensorCom4, rate.com4));
  out.push_back(BridgeWrite(kBridgeCameraClock, rate.bridge_clock));
  return out;
}

std::uint8_t GainRegisterValue(int gain) {
  const int g = std::clamp(gain, 0, 63);
  static constexpr std::uint8_t kStageBits[] = {0x00, 0x30, 0x70, 0xF0};
  return static_cast<std::uint8_t>(kStageBits[(g >> 4) & 3] | (g & 0x0F));
}

Result<RegisterSequence> IrSequence(const IrSettings& settings) {
  if (settings.exposure < 0 || settings.exposure > 255) {
    return InvalidArgumentError("PS3 Eye: exposure " + std::to_string(settings.exposure) +
                                " out of range (0 to 255)");
  }
  if (settings.gain < 0 || settings.gain > 63) {
    return InvalidArgumentError("PS3 Eye: gain " + std::to_string(settings.gain) +
                                " out of range (0 to 63)");
  }
  RegisterSequence out;
  out.push_back(SensorWrite(kSensorCom8, 0xF0));        // AGC, AEC, AWB off
  out.push_back(SensorUpdate(kSensorDsp, 0xFC, 0x00));  // clear bits 0-1
  out.push_back(SensorWrite(kSensorAwbControl, 0xAA));  // AWB off
  out.push_back(SensorWrite(kSensorGain, GainRegisterValue(settings.gain)));
  const auto e = static_cast<unsigned>(settings.exposure);
  out.push_back(SensorWrite(kSensorExposureHigh, static_cast<std::uint8_t>((e >> 7) & 0xFF)));
  out.push_back(SensorWrite(kSensorExposureLow, static_cast<std::uint8_t>((e << 1) & 0xFF)));
  return out;
}

RegisterSequence StreamStartSequence() { return {BridgeWrite(kBridgeReset, kBridgeStreamOn)}; }
RegisterSequence StreamStopSequence() { return {BridgeWrite(kBridgeReset, kBridgeStreamOff)}; }

Result<RegisterSequence> FullStartSequence(const Mode& mode, const IrSettings& ir) {
  MOCAP_ASSIGN_OR_RETURN(RegisterSequence mode_steps, ModeSequence(mode));
  MOCAP_ASSIGN_OR_RETURN(RegisterSequence ir_steps, IrSequence(ir));
  RegisterSequence out = StartupSequence();
  out.insert(out.end(), mode_steps.begin(), mode_steps.end());
  out.insert(out.end(), ir_steps.begin(), ir_steps.end());
  for (const auto& step : StreamStartSequence()) out.push_back(step);
  return out;
}

Status SensorWriteOverBus(BridgeBus& bus, std::uint8_t reg, std::uint8_t value) {
  MOCAP_RETURN_IF_ERROR(bus.WriteRegister(kSccbSubAddress, reg));
  MOCAP_RETURN_IF_ERROR(bus.WriteRegister(kSccbWriteData, value));
  MOCAP_RETURN_IF_ERROR(bus.WriteRegister(kSccbOperation, kSccbOpWrite));
  return AwaitSccb(bus, reg, "write");
}

Result<std::uint8_t> SensorReadOverBus(BridgeBus& bus, std::uint8_t reg) {
  MOCAP_RETURN_IF_ERROR(bus.WriteRegister(kSccbSubAddress, reg));
  MOCAP_RETURN_IF_ERROR(bus.WriteRegister(kSccbOperation, kSccbOpSetRegister));
  MOCAP_RETURN_IF_ERROR(AwaitSccb(bus, reg, "read (address phase)"));
  MOCAP_RETURN_IF_ERROR(bus.WriteRegister(kSccbOperation, kSccbOpRead));
  MOCAP_RETURN_IF_ERROR(AwaitSccb(bus, reg, "read (data phase)"));
  return bus.ReadRegister(kSccbReadData);
}

Status RunSequence(std::span<const RegisterWrite> sequence, BridgeBus& bus,
                   std::uint16_t* sensor_id) {
  for (std::size_t i = 0; i < sequence.size(); ++i) {
    const RegisterWrite& step = sequence[i];
    const bool sensor = step.target == Target::kSensor;
    Status status;
    switch (step.op) {
      case Op::kWait:
        bus.Sleep(step.wait);
        break;
      case Op::kWrite:
        status = sensor ? SensorWriteOverBus(bus, step.reg, step.value)
                        : bus.WriteRegister(step.reg, step.value);
        break;
      case Op::kRead:
      case Op::kUpdate: {
        Result<std::uint8_t> read =
            sensor ? SensorReadOverBus(bus, step.reg) : bus.ReadRegister(step.reg);
        if (!read.ok()) {
          status = read.status();
          break;
        }
        if (step.op == Op::kRead) {
          if (sensor && sensor_id != nullptr && step.reg == kSensorIdHigh) {
            *sensor_id = static_cast<std::uint16_t>((*sensor_id & 0x00FF) | (*read << 8));
          } else if (sensor && sensor_id != nullptr && step.reg == kSensorIdLow) {
            *sensor_id = static_cast<std::uint16_t>((*sensor_id & 0xFF00) | *read);
          }
          break;
        }
        const auto value = static_cast<std::uint8_t>((*read & step.keep_mask) | step.value);
        status =
            sensor ? SensorWriteOverBus(bus, step.reg, value) : bus.WriteRegister(step.reg, value);
        break;
      }
    }
    if (!status.ok()) {
      return status.WithContext("register sequence step " + std::to_string(i) + " (" +
                                (sensor ? "sensor " : "bridge ") + Hex(step.reg) + ")");
    }
  }
  return Status::Ok();
}

// --- PayloadAssembler --------------------------------------------------------

PayloadAssembler::PayloadAssembler(std::size_t image_bytes, std::size_t payload_bytes)
    : image_bytes_(image_bytes), payload_bytes_(std::max(payload_bytes, kHeaderBytes + 1)) {}

void PayloadAssembler::SetBuffer(std::span<std::uint8_t> buffer) {
  if (in_frame_ && buffer.data() != buffer_.data() && fault_ == Fault::kNone) {
    fault_ = Fault::kNoBuffer;  // the bytes so far went to the old buffer
  }
  buffer_ = buffer.size() >= image_bytes_ ? buffer : std::span<std::uint8_t>();
}

void PayloadAssembler::BeginFrame(std::uint8_t fid, std::uint32_t pts) {
  if (in_frame_) DropFrame(fault_);
  in_frame_ = true;
  fid_ = fid;
  pts_ = pts;
  filled_ = 0;
  fault_ = buffer_.empty() ? Fault::kNoBuffer : Fault::kNone;
  ++frames_begun_;
}

// Counts the frame in progress as dropped: for its fault, or (kNone) for
// having been cut off before its EOF.
void PayloadAssembler::DropFrame(Fault fault) {
  switch (fault) {
    case Fault::kNone:
      ++counters_.dropped_no_eof;
      break;
    case Fault::kError:
      ++counters_.dropped_error;
      break;
    case Fault::kLong:
      ++counters_.dropped_long;
      break;
    case Fault::kBadHeader:
      ++counters_.dropped_bad_header;
      break;
    case Fault::kNoBuffer:
      ++counters_.dropped_no_buffer;
      break;
  }
  in_frame_ = false;
}

std::optional<AssembledFrame> PayloadAssembler::EndFrame() {
  if (fault_ != Fault::kNone) {
    DropFrame(fault_);
    return std::nullopt;
  }
  if (filled_ != image_bytes_) {
    ++counters_.dropped_short;
    in_frame_ = false;
    return std::nullopt;
  }
  in_frame_ = false;
  ++counters_.frames_completed;
  AssembledFrame frame;
  frame.pixels = buffer_.first(image_bytes_);
  frame.pts = pts_;
  frame.sequence = frames_begun_ - 1;
  const std::uint64_t dropped = counters_.frames_dropped();
  frame.dropped_before = dropped - dropped_at_last_frame_;
  dropped_at_last_frame_ = dropped;
  buffer_ = {};  // handed out with the frame
  return frame;
}

std::optional<AssembledFrame> PayloadAssembler::Feed(std::span<const std::uint8_t> payload) {
  ++counters_.payloads;
  const std::uint8_t* p = payload.data();
  if (payload.size() < kHeaderBytes || payload.size() > payload_bytes_ || p[0] != kHeaderBytes ||
      (p[1] & kFlagPts) == 0) {
    // Without a readable header the payload cannot be placed: whatever frame
    // it belonged to has lost bytes.
    ++counters_.bad_headers;
    if (in_frame_ && fault_ == Fault::kNone) fault_ = Fault::kBadHeader;
    return std::nullopt;
  }
  const std::uint8_t flags = p[1];
  const std::uint8_t fid = flags & kFlagFid;
  const std::uint32_t pts = ReadLe32(p + 2);
  if (!in_frame_ || fid != fid_ || pts != pts_) BeginFrame(fid, pts);
  if ((flags & kFlagErr) != 0 && fault_ == Fault::kNone) fault_ = Fault::kError;
  const std::size_t data_bytes = payload.size() - kHeaderBytes;
  if (fault_ == Fault::kNone) {
    if (filled_ + data_bytes > image_bytes_) {
      fault_ = Fault::kLong;
    } else if (data_bytes > 0) {
      std::memcpy(buffer_.data() + filled_, p + kHeaderBytes, data_bytes);
      filled_ += data_bytes;
    }
  }
  if ((flags & kFlagEof) != 0) return EndFrame();
  return std::nullopt;
}

void PayloadAssembler::FeedTransfer(std::span<const std::uint8_t> transfer,
                                    const std::function<void(const AssembledFrame&)>& on_frame) {
  while (!transfer.empty()) {
    const std::size_t n = std::min(transfer.size(), payload_bytes_);
    if (auto frame = Feed(transfer.first(n)); frame.has_value() && on_frame) on_frame(*frame);
    transfer = transfer.subspan(n);
  }
}

// --- PtsClock ----------------------------------------------------------------

PtsClock::PtsClock(const Options& options)
    : options_(options),
      device_s_(static_cast<std::size_t>(options.window)),
      residual_s_(static_cast<std::size_t>(options.window)),
      min_x_(static_cast<std::size_t>(options.blocks)),
      min_y_(static_cast<std::size_t>(options.blocks)) {}

Result<PtsClock> PtsClock::Create(const Options& options) {
  if (!(options.ticks_per_second > 0.0) || !std::isfinite(options.ticks_per_second)) {
    return InvalidArgumentError("PtsClock: ticks_per_second must be positive");
  }
  if (options.window < 16 || options.window > 4096) {
    return InvalidArgumentError("PtsClock: window must be 16 to 4096 samples");
  }
  if (options.blocks < 2 || options.blocks > options.window / 2) {
    return InvalidArgumentError("PtsClock: blocks must be 2 to window/2");
  }
  return PtsClock(options);
}

std::int64_t PtsClock::Unwrap(std::uint32_t pts) {
  if (!have_pts_) {
    have_pts_ = true;
    last_pts_ = pts;
    last_ticks_ = 0;
    return 0;
  }
  // The difference modulo 2^32, read as signed: the nearest interpretation.
  const auto step = static_cast<std::int32_t>(pts - last_pts_);
  last_pts_ = pts;
  last_ticks_ += step;
  return last_ticks_;
}

HostTime PtsClock::Add(std::uint32_t pts, HostTime arrival) {
  const std::int64_t ticks = Unwrap(pts);
  if (!have_epoch_) {
    have_epoch_ = true;
    epoch_ = arrival;
  }
  const double x = static_cast<double>(ticks) / options_.ticks_per_second;
  const double y = std::chrono::duration<double>(arrival - epoch_).count();
  device_s_[static_cast<std::size_t>(next_)] = x;
  residual_s_[static_cast<std::size_t>(next_)] = y - x;
  next_ = (next_ + 1) % options_.window;
  count_ = std::min(count_ + 1, options_.window);
  Fit();
  return ToHost(ticks);
}

void PtsClock::Fit() {
  // Samples in arrival order: the oldest is at next_ once the ring is full.
  const int start = count_ < options_.window ? 0 : next_;
  const int blocks = std::min(options_.blocks, count_);
  int used = 0;
  for (int b = 0; b < blocks; ++b) {
    const int first = b * count_ / blocks;
    const int last = (b + 1) * count_ / blocks;
    if (last <= first) continue;
    int best = (start + first) % options_.window;
    for (int i = first + 1; i < last; ++i) {
      const int k = (start + i) % options_.window;
      if (residual_s_[static_cast<std::size_t>(k)] < residual_s_[static_cast<std::size_t>(best)]) {
        best = k;
      }
    }
    min_x_[static_cast<std::size_t>(used)] = device_s_[static_cast<std::size_t>(best)];
    min_y_[static_cast<std::size_t>(used)] = residual_s_[static_cast<std::size_t>(best)];
    ++used;
  }
  // Least squares line residual = offset + slope * x through the minima.
  double mean_x = 0.0, mean_y = 0.0;
  for (int i = 0; i < used; ++i) {
    mean_x += min_x_[static_cast<std::size_t>(i)];
    mean_y += min_y_[static_cast<std::size_t>(i)];
  }
  mean_x /= used;
  mean_y /= used;
  double sxx = 0.0, sxy = 0.0;
  for (int i = 0; i < used; ++i) {
    const double dx = min_x_[static_cast<std::size_t>(i)] - mean_x;
    sxx += dx * dx;
    sxy += dx * (min_y_[static_cast<std::size_t>(i)] - mean_y);
  }
  // Too short a baseline (under 10 ms of device time) gives no usable drift.
  slope_ = (used >= 2 && sxx > 1e-4 * used) ? sxy / sxx : 0.0;
  if (used < 2 || sxx <= 1e-4 * used) {
    double lowest = min_y_[0];
    for (int i = 1; i < used; ++i) lowest = std::min(lowest, min_y_[static_cast<std::size_t>(i)]);
    offset_s_ = lowest;
  } else {
    offset_s_ = mean_y - slope_ * mean_x;
  }
}

HostTime PtsClock::ToHost(std::int64_t ticks) const {
  const double x = static_cast<double>(ticks) / options_.ticks_per_second;
  const double host_s = x * (1.0 + slope_) + offset_s_;
  return epoch_ +
         std::chrono::duration_cast<HostClock::duration>(std::chrono::duration<double>(host_s));
}

SensorTime PtsClock::ToSensor(std::int64_t ticks) const {
  const double ns = static_cast<double>(ticks) * 1e9 / options_.ticks_per_second;
  return SensorTime(std::chrono::nanoseconds(static_cast<std::int64_t>(std::llround(ns))));
}

}  // namespace mocap::capture::ps3eye
