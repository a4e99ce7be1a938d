// A PS3 Eye camera (OV534 bridge + OV7725 sensor, USB 1415:2000) driven
// directly over libusb as a frame source: bridge and sensor start-up, the
// mode (640x480 up to 75 fps, 320x240 up to 187 fps, raw Bayer or YUYV), IR
// settings (automatic gain / exposure / white balance off, manual exposure
// and gain), asynchronous bulk streaming with several transfers in flight,
// the payload parser of ps3eye_protocol.h, and the grey image the pipeline
// wants (Bayer or YUYV converted).
//
// Timing: Frame::exposure_start is the device's PTS (unwrapped, converted
// at Ps3EyeOptions::pts_ticks_per_second), Frame::arrival the host time the
// frame was complete; the synchroniser maps one onto the other. Frames the
// bridge flagged or cut short are dropped and counted (stats()).
//
// Events are handled on the thread that calls Next (libusb's event loop
// runs inside it), so a source is used from one thread, as FrameSource
// says. An unplugged camera reports kUnavailable naming the camera and the
// USB address after the frames already complete have been handed out.
//
// External trigger: with the FSIN hardware modification (docs/hardware.md, "Capturing
// with real cameras") the sensor starts each frame on the trigger and the
// driver streams exactly as here; run the session with --sync hardware.
#pragma once
#include <chrono>
#include <cstdint>
#include <deque>
#include <optional>
#include <string>
#include <vector>

#include "mocap/capture/frame_source.h"
#include "mocap/capture/internal/ps3eye_protocol.h"

struct libusb_context;
struct libusb_device_handle;
struct libusb_transfer;

namespace mocap::capture {

// The PTS tick rate is not documented for the OV534 (gspca only compares
// PTS values); the synchroniser fits rate errors of a few hundred ppm, a
// wrong guess by a larger factor would need this option. Unverified on
// hardware: check `drift_ppm` of a real camera before trusting it.
inline constexpr double kPs3EyeAssumedPtsTicksPerSecond = 1e6;

struct Ps3EyeOptions {
  // Size and output format; the rate is StreamConfig::frame_rate_hz when that
  // is given, else mode.fps.
  ps3eye::Mode mode;
  ps3eye::IrSettings ir;        // StreamConfig::exposure_us, when given, sets ir.exposure
  int transfers_in_flight = 4;  // bulk transfers queued at once (2..32)
  int transfer_bytes = 16 * static_cast<int>(ps3eye::kPayloadBytes);  // each (a payload multiple)
  double pts_ticks_per_second = kPs3EyeAssumedPtsTicksPerSecond;
  std::chrono::milliseconds control_timeout{1000};  // one register access
  // Bulk transfers failing in a row before the camera is reported broken.
  int max_consecutive_transfer_errors = 64;
};

struct Ps3EyeStats {
  ps3eye::PayloadCounters payloads;    // parser: frames completed and dropped by reason
  std::uint64_t transfers = 0;         // bulk transfers completed with data
  std::uint64_t transfer_errors = 0;   // completed with an error (data lost)
  std::uint64_t stalls = 0;            // endpoint halted, cleared and resumed
  std::uint64_t frames_no_buffer = 0;  // complete, but every frame buffer was lent out
};

class Ps3EyeSource : public FrameSource {
 public:
  // `usb_device` is "BUS:ADDRESS" ("001:005", DiscoveredCamera::device).
  Ps3EyeSource(std::string usb_device, CameraId camera_id, int camera_index,
               Ps3EyeOptions options = {});
  ~Ps3EyeSource() override;

  const std::string& usb_device() const { return usb_device_; }
  std::uint16_t sensor_id() const { return sensor_id_; }  // from open on; 0x7721 for an OV7725
  const ps3eye::Mode& mode() const { return mode_; }      // in force from configured on
  const ps3eye::IrSettings& ir() const { return ir_; }
  const Ps3EyeStats& stats() const { return stats_; }
  // Device clock rate error against the host as fitted so far, ppm.
  double drift_ppm() const;
  // Settings adjusted to what the camera can do (warnings, not errors).
  std::vector<std::string> warnings() const override { return warnings_; }
  std::string kind() const override { return "ps3eye"; }
  std::string device() const override { return usb_device_; }

 private:
  enum class BufferState { kFree, kReady, kLent };

  Status DoOpen() override;
  Status DoConfigure(StreamConfig& config) override;
  Status DoStart() override;
  Result<Frame> DoNext(std::chrono::nanoseconds timeout) override;
  void DoRelease(int buffer) override;
  Status DoStop() override;
  void DoClose() override;

  static void OnTransferDone(libusb_transfer* transfer);
  void HandleTransfer(libusb_transfer* transfer);
  void OnFrame(const ps3eye::AssembledFrame& assembled);
  void Resubmit(libusb_transfer* transfer);
  void HandleEvents(std::chrono::nanoseconds wait);
  void CancelTransfers();
  void FreeTransfers();
  std::string Where() const;  // "camera c (PS3 Eye at USB 001:005)"
  Status UsbError(const char* what, int libusb_error) const;

  std::string usb_device_;
  int camera_index_;
  Ps3EyeOptions options_;
  libusb_context* context_ = nullptr;
  libusb_device_handle* handle_ = nullptr;
  bool claimed_ = false;
  std::uint8_t bulk_endpoint_ = 0x81;
  std::uint16_t sensor_id_ = 0;
  ps3eye::Mode mode_;
  ps3eye::IrSettings ir_;
  std::vector<std::string> warnings_;

  std::vector<libusb_transfer*> transfers_;
  std::vector<std::vector<std::uint8_t>> transfer_memory_;
  std::vector<std::vector<std::uint8_t>> abandoned_memory_;  // of transfers libusb never returned
  int in_flight_ = 0;
  int abandoned_transfers_ = 0;  // never returned by a wedged device (freed with the context)
  bool streaming_ = false;
  bool gone_ = false;
  Status failure_;  // fatal streaming error, reported by Next
  int consecutive_errors_ = 0;

  std::optional<ps3eye::PayloadAssembler> assembler_;
  std::optional<ps3eye::PtsClock> pts_clock_;
  std::vector<std::uint8_t> raw_;  // the frame being assembled (Bayer or YUYV)
  std::vector<std::vector<std::uint8_t>> grey_;
  std::vector<BufferState> buffer_state_;
  std::vector<Frame> pending_;  // per buffer: the frame it holds
  std::deque<int> ready_;       // buffers with a frame, oldest first
  Ps3EyeStats stats_;
};

}  // namespace mocap::capture
