// The PS3 Eye (OV534 USB bridge + OV7725 sensor) protocol as data and pure
// logic, without libusb: register constants, the start-up / mode / IR register
// sequences, the SCCB handshake that carries sensor registers through the
// bridge, the bulk payload parser and the PTS-to-host clock mapping. The
// libusb frame source and the emulated camera of the tests both build on this,
// so what the driver writes and what the emulator checks come from one place.
//
// Sources for the register values (learned, not copied): the Linux kernel's
// gspca ov534.c (bridge_init_772x, sensor_init_772x, the start tables and the
// UVC header parsing in sd_pkt_scan) and inspirit/PS3EYEDriver (the raw Bayer
// bridge settings and the extended frame-rate tables up to 75 / 187 fps).
#pragma once

#include <array>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "mocap/core/status.h"
#include "mocap/core/time.h"

namespace mocap::capture::ps3eye {

// --- USB identity and bridge access ----------------------------------------
inline constexpr std::uint16_t kVendorId = 0x1415;
inline constexpr std::uint16_t kProductId = 0x2000;
inline constexpr int kVideoInterface = 0;
// Vendor control request that reads or writes one bridge register: wValue 0,
// wIndex = register, 1 data byte.
inline constexpr std::uint8_t kBridgeRequest = 0x01;
inline constexpr std::uint8_t kRequestTypeWrite = 0x40;  // host-to-device, vendor, device
inline constexpr std::uint8_t kRequestTypeRead = 0xC0;   // device-to-host, vendor, device

// --- SCCB port of the bridge (sensor registers) -----------------------------
inline constexpr std::uint8_t kSccbAddress = 0xF1;     // sensor's bus address
inline constexpr std::uint8_t kSccbSubAddress = 0xF2;  // sensor register
inline constexpr std::uint8_t kSccbWriteData = 0xF3;
inline constexpr std::uint8_t kSccbReadData = 0xF4;
inline constexpr std::uint8_t kSccbOperation = 0xF5;
inline constexpr std::uint8_t kSccbStatus = 0xF6;
inline constexpr std::uint8_t kSensorBusAddress = 0x42;   // OV7725 write address
inline constexpr std::uint8_t kSccbOpWrite = 0x37;        // 3-phase write: address, register, data
inline constexpr std::uint8_t kSccbOpSetRegister = 0x33;  // 2-phase write: register for a read
inline constexpr std::uint8_t kSccbOpRead = 0xF9;         // 2-phase read into 0xF4
inline constexpr std::uint8_t kSccbStatusOk = 0x00;
inline constexpr std::uint8_t kSccbStatusBusy = 0x03;
inline constexpr std::uint8_t kSccbStatusError = 0x04;

// --- bridge and sensor registers the sequences name --------------------------
inline constexpr std::uint8_t kBridgeReset = 0xE0;  // 0x08 reset, 0x09 stop, 0x00 stream
inline constexpr std::uint8_t kBridgeSysCtrl = 0xE7;
inline constexpr std::uint8_t kBridgeCameraClock = 0xE5;
inline constexpr std::uint8_t kBridgeStreamOn = 0x00;
inline constexpr std::uint8_t kBridgeStreamOff = 0x09;
inline constexpr std::uint8_t kSensorGain = 0x00;
inline constexpr std::uint8_t kSensorExposureHigh = 0x08;  // AEC[15:8]
inline constexpr std::uint8_t kSensorIdHigh = 0x0A;        // PID, 0x77 on an OV7725
inline constexpr std::uint8_t kSensorIdLow = 0x0B;         // VER, 0x21 on an OV7725
inline constexpr std::uint8_t kSensorCom4 = 0x0D;          // PLL
inline constexpr std::uint8_t kSensorExposureLow = 0x10;   // AEC[7:0]
inline constexpr std::uint8_t kSensorClock = 0x11;         // CLKRC, clock divider
inline constexpr std::uint8_t kSensorCom7 = 0x12;          // reset, resolution, output format
inline constexpr std::uint8_t kSensorCom8 = 0x13;          // AGC / AEC / AWB enables
inline constexpr std::uint8_t kSensorAwbControl = 0x63;
inline constexpr std::uint8_t kSensorDsp = 0x64;  // bits 0-1: auto gain/exposure aids
inline constexpr std::uint8_t kSensorResetValue = 0x80;
inline constexpr std::uint16_t kOv7725Id = 0x7721;

// --- register sequences -----------------------------------------------------
enum class Target { kBridge, kSensor };

// One step of a sequence. Sensor steps go through the SCCB port (RunSequence
// expands them); reads exist to probe (sensor id) and to read-modify-write.
struct RegisterWrite {
  enum class Op {
    kWrite,   // reg = value
    kRead,    // read reg (probe); the value is ignored
    kUpdate,  // reg = (reg & keep_mask) | value: a read followed by a write
    kWait,    // pause for `wait` (after a reset)
  };
  Op op = Op::kWrite;
  Target target = Target::kBridge;
  std::uint8_t reg = 0;
  std::uint8_t value = 0;
  std::uint8_t keep_mask = 0xFF;      // kUpdate only
  std::chrono::milliseconds wait{0};  // kWait only

  bool operator==(const RegisterWrite&) const = default;
};
using RegisterSequence = std::vector<RegisterWrite>;

RegisterWrite BridgeWrite(std::uint8_t reg, std::uint8_t value);
RegisterWrite SensorWrite(std::uint8_t reg, std::uint8_t value);
RegisterWrite SensorRead(std::uint8_t reg);
RegisterWrite SensorUpdate(std::uint8_t reg, std::uint8_t keep_mask, std::uint8_t set_bits);
RegisterWrite Wait(std::chrono::milliseconds wait);

enum class OutputFormat {
  kRawBayer,  // 8-bit GRBG mosaic, 1 byte per pixel (half the bandwidth of YUYV)
  kYuyv,      // YUV 4:2:2, 2 bytes per pixel
};

struct Mode {
  int width_px = 640;   // 640 (VGA) or 320 (QVGA)
  int height_px = 480;  // 480 or 240
  int fps = 60;         // wanted rate; the nearest supported rate at or below is used
  OutputFormat format = OutputFormat::kRawBayer;
};

// One entry of the frame-rate tables: sensor CLKRC (0x11) and COM4 (0x0D)
// and the bridge camera clock (0xE5).
struct FrameRateSetting {
  int fps = 0;
  std::uint8_t clkrc = 0;
  std::uint8_t com4 = 0;
  std::uint8_t bridge_clock = 0;
};

inline constexpr int kMaxFpsVga = 75;
inline constexpr int kMaxFpsQvga = 187;
inline constexpr int kMinFps = 2;

// Checks size, rate and format; returns the table entry used (the highest
// rate <= mode.fps). InvalidArgument naming the limits otherwise.
Result<FrameRateSetting> FrameRateFor(const Mode& mode);
// Bytes of one frame as the bridge sends it (1 or 2 bytes per pixel).
std::size_t FrameBytes(const Mode& mode);

// Bridge reset (E7=3A, E0=08, 100 ms), sensor address, sensor reset
// (12=80), sensor id probe (0A/0B), the bridge and sensor init tables, and
// the stream left stopped (E0=09).
RegisterSequence StartupSequence();
// Bridge payload/frame size and input format, sensor window and COM7
// (0x00 YUV VGA, 0x40 YUV QVGA, 0x01 raw VGA, 0x41 raw QVGA), frame rate.
Result<RegisterSequence> ModeSequence(const Mode& mode);

// Manual exposure and gain for IR use, with AGC/AEC/AWB off.
struct IrSettings {
  int exposure = 120;  // sensor exposure units, 0..255 (AEC = 2 * exposure rows)
  int gain = 0;        // 0..63, in the gspca scale (each 16 steps double the gain)
};
Result<RegisterSequence> IrSequence(const IrSettings& settings);
// The OV7725 GAIN register (0x00) value for a gain of 0..63: 4 fraction
// bits plus one doubling bit per 16 steps (as gspca's setgain).
std::uint8_t GainRegisterValue(int gain);

RegisterSequence StreamStartSequence();  // E0=00
RegisterSequence StreamStopSequence();   // E0=09

// Everything from power-on to streaming: startup, mode, IR, stream start
// (E0=00 last).
Result<RegisterSequence> FullStartSequence(const Mode& mode, const IrSettings& ir);

// --- executing a sequence ---------------------------------------------------
// What the bridge offers on the wire: single-register control transfers.
class BridgeBus {
 public:
  virtual ~BridgeBus() = default;
  virtual Status WriteRegister(std::uint8_t reg, std::uint8_t value) = 0;
  virtual Result<std::uint8_t> ReadRegister(std::uint8_t reg) = 0;
  virtual void Sleep(std::chrono::milliseconds duration) = 0;
};

// Sensor write: F2=reg, F3=value, F5=37, then poll F6. Sensor read: F2=reg,
// F5=33, poll, F5=F9, poll, read F4. The status poll retries while busy
// (0x03) up to `kSccbPollAttempts` times, sleeping 1 ms between tries;
// 0x04 or anything else fails with IoError naming the register.
inline constexpr int kSccbPollAttempts = 5;
Status SensorWriteOverBus(BridgeBus& bus, std::uint8_t reg, std::uint8_t value);
Result<std::uint8_t> SensorReadOverBus(BridgeBus& bus, std::uint8_t reg);
// Runs every step in order; stops at the first failure with the step index
// in the message. Reads of the sensor id are returned through `sensor_id`
// when given (high byte 0x0A, low byte 0x0B).
Status RunSequence(std::span<const RegisterWrite> sequence, BridgeBus& bus,
                   std::uint16_t* sensor_id = nullptr);

// --- bulk payloads -----------------------------------------------------------
inline constexpr std::size_t kPayloadBytes = 2048;
inline constexpr std::size_t kHeaderBytes = 12;
inline constexpr std::uint8_t kFlagFid = 1 << 0;
inline constexpr std::uint8_t kFlagEof = 1 << 1;
inline constexpr std::uint8_t kFlagPts = 1 << 2;
inline constexpr std::uint8_t kFlagScr = 1 << 3;
inline constexpr std::uint8_t kFlagErr = 1 << 6;
inline constexpr std::uint8_t kFlagEoh = 1 << 7;

// Why frames (or payloads) were thrown away.
struct PayloadCounters {
  std::uint64_t payloads = 0;          // payloads fed
  std::uint64_t bad_headers = 0;       // payloads: length byte != 12, shorter than a header, no PTS
  std::uint64_t frames_completed = 0;  // frames handed out
  std::uint64_t dropped_error = 0;     // frames with a payload flagged ERR
  std::uint64_t dropped_short = 0;     // EOF before the image was full
  std::uint64_t dropped_long = 0;      // more bytes than the image
  std::uint64_t dropped_no_eof = 0;    // a new frame began before this one's EOF
  std::uint64_t dropped_bad_header = 0;  // lost a payload to a bad header
  std::uint64_t dropped_no_buffer = 0;   // no buffer was set when the frame began
  std::uint64_t frames_dropped() const {
    return dropped_error + dropped_short + dropped_long + dropped_no_eof + dropped_bad_header +
           dropped_no_buffer;
  }
  bool operator==(const PayloadCounters&) const = default;
};

struct AssembledFrame {
  std::span<std::uint8_t> pixels;    // the caller's buffer, exactly image_bytes long
  std::uint32_t pts = 0;             // the device's PTS of the frame (raw, wrapping)
  std::int64_t sequence = 0;         // frames begun before this one, dropped ones included
  std::uint64_t dropped_before = 0;  // frames dropped since the previous completed one
};

// Reassembles frames from bulk payloads (gspca's sd_pkt_scan rules): a
// payload whose FID or PTS differs from the previous one begins a frame, EOF
// ends it, and only a frame of exactly `image_bytes` is kept. The frame is
// written straight into the buffer given with SetBuffer; a completed frame
// takes that buffer with it (the assembler then has none until the next
// SetBuffer), so a lent buffer is never overwritten. No allocation; any byte
// sequence is safe to feed.
class PayloadAssembler {
 public:
  explicit PayloadAssembler(std::size_t image_bytes, std::size_t payload_bytes = kPayloadBytes);

  // The buffer the next frame is written into (at least image_bytes long,
  // else it is not used). Replacing the buffer mid-frame drops that frame.
  void SetBuffer(std::span<std::uint8_t> buffer);
  bool has_buffer() const { return !buffer_.empty(); }

  // One payload (a header and up to payload_bytes - 12 data bytes).
  std::optional<AssembledFrame> Feed(std::span<const std::uint8_t> payload);
  // A whole bulk transfer: payload_bytes-sized payloads, the last one maybe
  // shorter. Calls `on_frame` for each frame completed.
  void FeedTransfer(std::span<const std::uint8_t> transfer,
                    const std::function<void(const AssembledFrame&)>& on_frame);

  const PayloadCounters& counters() const { return counters_; }
  std::size_t image_bytes() const { return image_bytes_; }

 private:
  enum class Fault { kNone, kError, kLong, kBadHeader, kNoBuffer };
  void BeginFrame(std::uint8_t fid, std::uint32_t pts);
  void DropFrame(Fault fault_or_none_for_no_eof);
  std::optional<AssembledFrame> EndFrame();

  std::size_t image_bytes_;
  std::size_t payload_bytes_;
  std::span<std::uint8_t> buffer_;
  PayloadCounters counters_;
  bool in_frame_ = false;
  Fault fault_ = Fault::kNone;
  std::size_t filled_ = 0;
  std::uint8_t fid_ = 0;
  std::uint32_t pts_ = 0;
  std::int64_t frames_begun_ = 0;
  std::uint64_t dropped_at_last_frame_ = 0;
};

// --- device PTS to host time ------------------------------------------------
// The PTS is a free-running 32-bit device counter. Its tick rate is not
// documented in the notes or gspca (gspca only compares PTS values), so it is
// a parameter; the fit below absorbs a rate error of a few hundred ppm.
//
// Host mapping: frames arrive at exposure + transfer latency, where the
// latency is never below some minimum and often above it (scheduling, USB
// bus sharing). Fitting arrivals with least squares would follow that
// one-sided jitter; instead the window of recent samples is cut into blocks,
// the sample of least (arrival - nominal time) is taken from each block (the
// lower envelope) and a line through those minima gives offset and drift.
// The result is the host time at which the frame would have arrived with
// minimum latency, a fixed delay after the device stamped it.
class PtsClock {
 public:
  struct Options {
    double ticks_per_second = 0.0;  // nominal PTS rate, > 0
    int window = 256;               // samples kept (16..4096)
    int blocks = 8;                 // lower-envelope blocks in the window (2..window/2)
  };
  static Result<PtsClock> Create(const Options& options);

  // Ticks since the first PTS seen, across wraps: each PTS is taken as the
  // nearest to the previous one modulo 2^32 (so a step of up to 2^31 ticks
  // either way is followed).
  std::int64_t Unwrap(std::uint32_t pts);
  // Unwraps `pts`, adds the (pts, arrival) sample and returns the fitted host
  // time of that PTS.
  HostTime Add(std::uint32_t pts, HostTime arrival);
  // Host time and device time of an unwrapped tick count, under the current
  // fit (before any sample: the epoch).
  HostTime ToHost(std::int64_t ticks) const;
  SensorTime ToSensor(std::int64_t ticks) const;
  // Fitted rate error of the device clock against the host, in ppm.
  double drift_ppm() const { return slope_ * 1e6; }
  int samples() const { return count_; }

 private:
  explicit PtsClock(const Options& options);
  void Fit();

  Options options_;
  bool have_pts_ = false;
  std::uint32_t last_pts_ = 0;
  std::int64_t last_ticks_ = 0;
  bool have_epoch_ = false;
  HostTime epoch_;
  // Ring of samples: device seconds (nominal) and arrival - device seconds.
  std::vector<double> device_s_;
  std::vector<double> residual_s_;
  int next_ = 0;
  int count_ = 0;
  std::vector<double> min_x_;  // scratch for the fit, sized once
  std::vector<double> min_y_;
  double offset_s_ = 0.0;
  double slope_ = 0.0;
};

}  // namespace mocap::capture::ps3eye
