// Emulated PS3 Eye cameras for driver tests, built on umockdev: USB devices
// 1415:2000 in a testbed whose usbdevfs ioctls are answered here, so the
// real libusb driver (capture/ps3eye_source.h) talks to them unchanged.
//
// Each camera has the OV534 bridge's register file and the OV7725 sensor's
// behind the SCCB port (F1-F6 handshake), logs every register write in the
// order the driver made it, and streams once the driver writes E0=00: the
// mode is read back from what the driver programmed (COM7 for size and
// raw/YUYV, CLKRC/COM4/E5 for the rate), frames are cut into 2048-byte
// payloads with 12-byte headers (FID, PTS, EOF, ERR) as the bridge sends
// them, and bulk URBs are filled when the driver reaps them, with the
// kernel's semantics: a short packet ends a URB; split transfers
// (BULK_CONTINUATION, SHORT_NOT_OK) end with -EREMOTEIO and the rest of the
// transfer is cancelled with -ECONNRESET; discarded URBs come back -ENOENT.
// The capabilities a device advertises choose libusb's code path.
//
// Frames are produced by count (Produce), never by wall time; PTS values
// come from a simulated clock. Fault injection: transfer errors, stalls,
// short frames, the ERR flag, unplugging.
//
// The test binary links -Wl,--no-as-needed -lumockdev-preload; one
// instance per process.
#pragma once
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace mocap::testing {

// usbdevfs capability bits (linux/usbdevice_fs.h) as the emulator offers them.
inline constexpr std::uint32_t kUsbCapZeroPacket = 0x01;
inline constexpr std::uint32_t kUsbCapBulkContinuation = 0x02;
inline constexpr std::uint32_t kUsbCapNoPacketSizeLimit = 0x04;
inline constexpr std::uint32_t kUsbCapBulkScatterGather = 0x08;
inline constexpr std::uint32_t kUsbCapReapAfterDisconnect = 0x10;
// A modern kernel: libusb submits each bulk transfer as one URB.
inline constexpr std::uint32_t kUsbCapsScatterGather =
    kUsbCapZeroPacket | kUsbCapBulkContinuation | kUsbCapNoPacketSizeLimit |
    kUsbCapBulkScatterGather | kUsbCapReapAfterDisconnect;
// No scatter-gather: libusb splits transfers into 16 KiB URBs chained with
// BULK_CONTINUATION.
inline constexpr std::uint32_t kUsbCapsContinuation =
    kUsbCapZeroPacket | kUsbCapBulkContinuation | kUsbCapReapAfterDisconnect;

// Grey image of frame `frame` (row-major, width * height bytes).
using FrameContent =
    std::function<void(std::int64_t frame, int width_px, int height_px, std::vector<std::uint8_t>& grey)>;

struct EmulatedPs3EyeConfig {
  std::string port = "1-1";  // sysfs name under the root hub of bus 1 ("1-2.3" for a hub port)
  int devnum = 2;            // USB address on bus 1
  std::uint32_t capabilities = kUsbCapsScatterGather;
  double pts_ticks_per_second = 1e6;
  std::uint32_t first_pts = 0xFFF00000u;  // near the 32-bit wrap, so streams cross it
  FrameContent content;                   // empty: Pattern()
};

class EmulatedPs3Eyes {
 public:
  EmulatedPs3Eyes();  // the testbed and the ioctl handler's thread; aborts with a message on failure
  ~EmulatedPs3Eyes();
  EmulatedPs3Eyes(const EmulatedPs3Eyes&) = delete;
  EmulatedPs3Eyes& operator=(const EmulatedPs3Eyes&) = delete;

  // Plugs in a camera; returns its index here.
  int Add(EmulatedPs3EyeConfig config);
  std::string root_dir() const;  // the testbed (UMOCKDEV_DIR for a child process)
  // "001:002": the USB device as camera discovery names it.
  std::string UsbDevice(int camera) const;

  // `frames` more frames are captured by the sensor and queued for the bus.
  void Produce(int camera, int frames);
  // The next `urbs` bulk URBs complete with -error (their data is lost).
  void FailTransfers(int camera, int urbs, int error);
  // The bulk endpoint halts: URBs complete with -EPIPE until CLEAR_HALT.
  void Stall(int camera);
  // The next frame produced ends (EOF) half-way through its image.
  void ShortFrame(int camera);
  // The next frame produced has the ERR flag on one of its payloads.
  void ErrorFlag(int camera);
  // Unplug: a "remove" uevent, and every later ioctl answers ENODEV.
  void Unplug(int camera);

  // The default content: a pattern that differs per pixel and frame.
  static void Pattern(std::int64_t frame, int width_px, int height_px, std::vector<std::uint8_t>& grey);
  // The bytes the bridge sends for frame `frame` of a camera whose content
  // is `content` (raw Bayer: the grey image as the mosaic; YUYV: Y = grey,
  // U = V = 128).
  static std::vector<std::uint8_t> RawImage(const FrameContent& content, std::int64_t frame,
                                            int width_px, int height_px, bool yuyv);

  struct RegisterWrite {
    bool sensor = false;  // through the SCCB port, else a bridge register
    std::uint8_t reg = 0;
    std::uint8_t value = 0;
    bool operator==(const RegisterWrite&) const = default;
  };
  struct State {
    bool claimed = false;
    bool streaming = false;            // E0=00 seen last
    int width_px = 0;                  // the mode read from the registers at stream start
    int height_px = 0;
    bool yuyv = false;
    int fps = 0;                       // 0: the rate registers match no table entry
    std::int64_t frames_produced = 0;
    std::int64_t frames_sent = 0;      // whose last payload reached a URB
    std::int64_t bulk_urbs = 0;        // bulk URBs submitted
    std::int64_t continuation_urbs = 0;  // of them flagged BULK_CONTINUATION
    int max_urb_bytes = 0;
    std::int64_t control_transfers = 0;
    int clear_halts = 0;
    std::vector<RegisterWrite> writes;  // bridge writes (SCCB port registers left out) and sensor writes, in order
    std::vector<std::string> errors;    // what the driver did that a real camera would not accept
  };
  State state(int camera) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace mocap::testing
