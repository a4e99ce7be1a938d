#include "mocap/capture/ps3eye_source.h"

#include <libusb.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <thread>

#include "mocap/capture/internal/pixel_conversion.h"

namespace mocap::capture {
namespace {

using ps3eye::OutputFormat;

std::string UsbErrorText(int error) {
  return std::string(libusb_error_name(error)) + ": " + libusb_strerror(error);
}

// The bridge's register port: one vendor control transfer per register.
class UsbBridge : public ps3eye::BridgeBus {
 public:
  UsbBridge(libusb_device_handle* handle, std::chrono::milliseconds timeout, std::string where)
      : handle_(handle),
        timeout_ms_(static_cast<unsigned>(timeout.count())),
        where_(std::move(where)) {}

  Status WriteRegister(std::uint8_t reg, std::uint8_t value) override {
    const int r = libusb_control_transfer(handle_, ps3eye::kRequestTypeWrite,
                                          ps3eye::kBridgeRequest, 0, reg, &value, 1, timeout_ms_);
    return r == 1 ? Status::Ok() : Failure("writing", reg, r);
  }
  Result<std::uint8_t> ReadRegister(std::uint8_t reg) override {
    std::uint8_t value = 0;
    const int r = libusb_control_transfer(handle_, ps3eye::kRequestTypeRead, ps3eye::kBridgeRequest,
                                          0, reg, &value, 1, timeout_ms_);
    if (r != 1) return Failure("reading", reg, r);
    return value;
  }
  void Sleep(std::chrono::milliseconds duration) override { std::this_thread::sleep_for(duration); }

 private:
  Status Failure(const char* what, std::uint8_t reg, int r) const {
    char text[8];
    std::snprintf(text, sizeof(text), "0x%02X", reg);
    const std::string message = where_ + ": " + what + " bridge register " + text + ": " +
                                (r < 0 ? UsbErrorText(r) : "short transfer");
    return Status(r == LIBUSB_ERROR_NO_DEVICE ? ErrorCode::kUnavailable : ErrorCode::kIoError,
                  message);
  }

  libusb_device_handle* handle_;
  unsigned timeout_ms_;
  std::string where_;
};

// Total sensor rows per frame (active + blanking) of the OV7725 at VGA and
// QVGA: the exposure register counts in rows, so this turns microseconds
// into register units at a given rate. From the datasheet's frame timing;
// approximate (the board's clock settings shift it by a few percent).
constexpr int kRowsPerFrameVga = 510;
constexpr int kRowsPerFrameQvga = 278;

// IrSettings::exposure for `exposure_us` (AEC = 2 * exposure rows).
int ExposureUnits(double exposure_us, const ps3eye::Mode& mode) {
  const int rows = mode.width_px == 640 ? kRowsPerFrameVga : kRowsPerFrameQvga;
  const double row_us = 1e6 / (static_cast<double>(mode.fps) * rows);
  return static_cast<int>(std::lround(exposure_us / (2.0 * row_us)));
}

// Transfers: 2-32 in flight, whole payloads of up to 4 MiB each.
bool TransferOptionsValid(const Ps3EyeOptions& options) {
  return options.transfers_in_flight >= 2 && options.transfers_in_flight <= 32 &&
         options.transfer_bytes >= static_cast<int>(ps3eye::kPayloadBytes) &&
         options.transfer_bytes % static_cast<int>(ps3eye::kPayloadBytes) == 0 &&
         options.transfer_bytes <= (1 << 22) && options.max_consecutive_transfer_errors >= 1;
}

// "BUS:ADDRESS" (e.g. 001:005) within USB's ranges.
bool ParseUsbAddress(const std::string& text, int* bus, int* address) {
  char tail = 0;
  return std::sscanf(text.c_str(), "%d:%d%c", bus, address, &tail) == 2 && *bus >= 1 &&
         *bus <= 255 && *address >= 1 && *address <= 127;
}

// The bulk IN endpoint of the video interface, into *endpoint when there is one.
void FindBulkInEndpoint(libusb_device* device, std::uint8_t* endpoint) {
  libusb_config_descriptor* config = nullptr;
  if (libusb_get_active_config_descriptor(device, &config) != 0 || config == nullptr) return;
  for (int i = 0; i < config->bNumInterfaces; ++i) {
    const libusb_interface& interface = config->interface[i];
    if (interface.num_altsetting < 1 ||
        interface.altsetting[0].bInterfaceNumber != ps3eye::kVideoInterface) {
      continue;
    }
    const libusb_interface_descriptor& alt = interface.altsetting[0];
    for (int e = 0; e < alt.bNumEndpoints; ++e) {
      const libusb_endpoint_descriptor& candidate = alt.endpoint[e];
      if ((candidate.bmAttributes & 0x03) == LIBUSB_TRANSFER_TYPE_BULK &&
          (candidate.bEndpointAddress & LIBUSB_ENDPOINT_IN) != 0) {
        *endpoint = candidate.bEndpointAddress;
      }
    }
  }
  libusb_free_config_descriptor(config);
}

}  // namespace

Ps3EyeSource::Ps3EyeSource(std::string usb_device, CameraId camera_id, int camera_index,
                           Ps3EyeOptions options)
    : FrameSource(std::move(camera_id)),
      usb_device_(std::move(usb_device)),
      camera_index_(camera_index),
      options_(options),
      mode_(options.mode),
      ir_(options.ir) {}

Ps3EyeSource::~Ps3EyeSource() {
  if (state() == SourceState::kStreaming) (void)Stop();
  if (state() != SourceState::kClosed) (void)Close();
}

std::string Ps3EyeSource::Where() const {
  return "camera " + id().str() + " (PS3 Eye at USB " + usb_device_ + ")";
}

Status Ps3EyeSource::UsbError(const char* what, int libusb_error) const {
  std::string message = Where() + ": " + what + ": " + UsbErrorText(libusb_error);
  ErrorCode code = ErrorCode::kIoError;
  switch (libusb_error) {
    case LIBUSB_ERROR_ACCESS:
      message += " (no permission: install the udev rules, scripts/install-udev-rules.sh)";
      code = ErrorCode::kUnavailable;
      break;
    case LIBUSB_ERROR_BUSY:
      message += " (another program or kernel driver holds the camera)";
      code = ErrorCode::kUnavailable;
      break;
    case LIBUSB_ERROR_NO_DEVICE:
      message += " (unplugged)";
      code = ErrorCode::kUnavailable;
      break;
    default:
      break;
  }
  return Status(code, message);
}

double Ps3EyeSource::drift_ppm() const { return pts_clock_ ? pts_clock_->drift_ppm() : 0.0; }

Status Ps3EyeSource::DoOpen() {
  int bus = 0;
  int address = 0;
  if (!ParseUsbAddress(usb_device_, &bus, &address)) {
    return InvalidArgumentError("camera " + id().str() + ": USB device '" + usb_device_ +
                                "' is not BUS:ADDRESS (e.g. 001:005)");
  }
  if (!TransferOptionsValid(options_)) {
    return InvalidArgumentError(Where() +
                                ": transfers_in_flight must be 2-32 and transfer_bytes a multiple "
                                "of 2048 up to 4 MiB");
  }
  if (int r = libusb_init(&context_); r != 0) {
    context_ = nullptr;
    return UsbError("libusb_init", r);
  }
  libusb_device** list = nullptr;
  const ssize_t count = libusb_get_device_list(context_, &list);
  if (count < 0) {
    const Status status = UsbError("listing USB devices", static_cast<int>(count));
    DoClose();
    return status;
  }
  libusb_device* found = nullptr;
  for (ssize_t i = 0; i < count; ++i) {
    if (libusb_get_bus_number(list[i]) == bus && libusb_get_device_address(list[i]) == address) {
      found = list[i];
    }
  }
  Status status;
  if (found == nullptr) {
    status = NotFoundError(Where() +
                           ": no USB device there (unplugged? run "
                           "`mocap cameras list`)");
  } else {
    libusb_device_descriptor descriptor{};
    (void)libusb_get_device_descriptor(found, &descriptor);
    if (descriptor.idVendor != ps3eye::kVendorId || descriptor.idProduct != ps3eye::kProductId) {
      char ids[16];
      std::snprintf(ids, sizeof(ids), "%04x:%04x", descriptor.idVendor, descriptor.idProduct);
      status = FailedPreconditionError(Where() + ": the device there is " + ids +
                                       ", not a PS3 Eye (1415:2000)");
    } else if (int r = libusb_open(found, &handle_); r != 0) {
      handle_ = nullptr;
      status = UsbError("opening", r);
    } else {
      FindBulkInEndpoint(found, &bulk_endpoint_);
    }
  }
  libusb_free_device_list(list, 1);
  if (!status.ok()) {
    DoClose();
    return status;
  }
  // The kernel's gspca_ov534 may have the interface: detach it for the
  // session (libusb re-attaches it on release).
  (void)libusb_set_auto_detach_kernel_driver(handle_, 1);
  if (int r = libusb_claim_interface(handle_, ps3eye::kVideoInterface); r != 0) {
    status = UsbError("claiming the video interface", r);
    DoClose();
    return status;
  }
  claimed_ = true;
  UsbBridge bridge(handle_, options_.control_timeout, Where());
  const ps3eye::RegisterSequence startup = ps3eye::StartupSequence();
  sensor_id_ = 0;
  status = ps3eye::RunSequence(startup, bridge, &sensor_id_);
  if (status.ok() && sensor_id_ != ps3eye::kOv7725Id) {
    char text[8];
    std::snprintf(text, sizeof(text), "0x%04X", sensor_id_);
    status = FailedPreconditionError(Where() + ": sensor id " + text +
                                     " is not an OV7725 (0x7721): not a PS3 Eye?");
  }
  if (!status.ok()) {
    DoClose();
    return status.WithContext("start-up");
  }
  return Status::Ok();
}

Status Ps3EyeSource::DoConfigure(StreamConfig& config) {
  ps3eye::Mode mode = options_.mode;
  if (config.format.width_px != 0 || config.format.height_px != 0) {
    mode.width_px = config.format.width_px;
    mode.height_px = config.format.height_px;
  }
  if (config.format.pixel_format != PixelFormat::kGrey8) {
    return InvalidArgumentError(Where() + ": delivers 8-bit grey frames only, not " +
                                std::string(PixelFormatName(config.format.pixel_format)));
  }
  if (config.frame_rate_hz > 0.0) {
    mode.fps = static_cast<int>(std::floor(config.frame_rate_hz + 1e-6));
  }
  auto rate = ps3eye::FrameRateFor(mode);
  if (!rate.ok()) return rate.status().WithContext(Where());
  if (config.frame_rate_hz > 0.0 && std::abs(rate.value().fps - config.frame_rate_hz) > 1e-6) {
    warnings_.push_back(Where() + ": " + std::to_string(config.frame_rate_hz) +
                        " fps is not in the PS3 Eye's rate table; using " +
                        std::to_string(rate.value().fps) + " fps");
  }
  mode.fps = rate.value().fps;
  ps3eye::IrSettings ir = options_.ir;
  if (config.exposure_us > 0.0) {
    const int units = ExposureUnits(config.exposure_us, mode);
    ir.exposure = std::clamp(units, 1, 255);
    if (ir.exposure != units) {
      warnings_.push_back(Where() + ": exposure " + std::to_string(config.exposure_us) +
                          " us is outside what " + std::to_string(mode.fps) +
                          " fps allows; clamped to register value " + std::to_string(ir.exposure));
    }
  }
  auto mode_sequence = ps3eye::ModeSequence(mode);
  if (!mode_sequence.ok()) return mode_sequence.status().WithContext(Where());
  auto ir_sequence = ps3eye::IrSequence(ir);
  if (!ir_sequence.ok()) return ir_sequence.status().WithContext(Where());
  if (config.buffer_count < 1 || config.buffer_count > 64) {
    return InvalidArgumentError(Where() + ": buffer_count must be 1-64");
  }
  UsbBridge bridge(handle_, options_.control_timeout, Where());
  MOCAP_RETURN_IF_ERROR(ps3eye::RunSequence(mode_sequence.value(), bridge).WithContext("mode"));
  MOCAP_RETURN_IF_ERROR(
      ps3eye::RunSequence(ir_sequence.value(), bridge).WithContext("IR settings"));
  mode_ = mode;
  ir_ = ir;
  config.format = FrameFormat{mode.width_px, mode.height_px, PixelFormat::kGrey8, mode.width_px};
  config.frame_rate_hz = mode.fps;
  const std::size_t grey_bytes = config.format.size_bytes();
  grey_.assign(static_cast<std::size_t>(config.buffer_count),
               std::vector<std::uint8_t>(grey_bytes));
  buffer_state_.assign(grey_.size(), BufferState::kFree);
  pending_.assign(grey_.size(), Frame{});
  ready_.clear();
  raw_.assign(ps3eye::FrameBytes(mode), 0);
  return Status::Ok();
}

Status Ps3EyeSource::DoStart() {
  assembler_.emplace(ps3eye::FrameBytes(mode_));
  assembler_->SetBuffer(raw_);
  ps3eye::PtsClock::Options clock;
  clock.ticks_per_second = options_.pts_ticks_per_second;
  auto pts_clock = ps3eye::PtsClock::Create(clock);
  if (!pts_clock.ok()) return pts_clock.status().WithContext(Where());
  pts_clock_.emplace(std::move(pts_clock).value());
  std::fill(buffer_state_.begin(), buffer_state_.end(), BufferState::kFree);
  ready_.clear();
  gone_ = false;
  failure_ = Status::Ok();
  consecutive_errors_ = 0;
  stats_ = Ps3EyeStats{};

  // Transfers go in before the bridge starts sending, so nothing is lost.
  const auto count = static_cast<std::size_t>(options_.transfers_in_flight);
  transfer_memory_.assign(
      count, std::vector<std::uint8_t>(static_cast<std::size_t>(options_.transfer_bytes)));
  streaming_ = true;
  for (std::size_t i = 0; i < count; ++i) {
    libusb_transfer* transfer = libusb_alloc_transfer(0);
    if (transfer == nullptr) {
      CancelTransfers();
      FreeTransfers();
      return InternalError(Where() + ": libusb_alloc_transfer failed");
    }
    transfers_.push_back(transfer);
    libusb_fill_bulk_transfer(transfer, handle_, bulk_endpoint_, transfer_memory_[i].data(),
                              options_.transfer_bytes, &Ps3EyeSource::OnTransferDone, this, 0);
    if (int r = libusb_submit_transfer(transfer); r != 0) {
      const Status status = UsbError("submitting bulk transfers", r);
      CancelTransfers();
      FreeTransfers();
      return status;
    }
    ++in_flight_;
  }
  UsbBridge bridge(handle_, options_.control_timeout, Where());
  const Status started = ps3eye::RunSequence(ps3eye::StreamStartSequence(), bridge);
  if (!started.ok()) {
    CancelTransfers();
    FreeTransfers();
    return started.WithContext("stream start");
  }
  return Status::Ok();
}

void Ps3EyeSource::OnTransferDone(libusb_transfer* transfer) {
  static_cast<Ps3EyeSource*>(transfer->user_data)->HandleTransfer(transfer);
}

void Ps3EyeSource::HandleTransfer(libusb_transfer* transfer) {
  // One given up on at a stop that libusb returns after all: not ours any more.
  if (std::find(transfers_.begin(), transfers_.end(), transfer) == transfers_.end()) return;
  switch (transfer->status) {
    case LIBUSB_TRANSFER_COMPLETED:
      consecutive_errors_ = 0;
      ++stats_.transfers;
      assembler_->FeedTransfer(
          std::span<const std::uint8_t>(transfer->buffer,
                                        static_cast<std::size_t>(transfer->actual_length)),
          [this](const ps3eye::AssembledFrame& frame) { OnFrame(frame); });
      stats_.payloads = assembler_->counters();
      Resubmit(transfer);
      return;
    case LIBUSB_TRANSFER_STALL: {
      // A halted endpoint: clear it and carry on (the frame in progress is
      // lost; the parser drops it).
      ++stats_.stalls;
      if (++consecutive_errors_ >= options_.max_consecutive_transfer_errors && failure_.ok()) {
        failure_ =
            IoError(Where() + ": the bulk endpoint stalled " + std::to_string(consecutive_errors_) +
                    " times in a row (check the cable, hub and USB bandwidth)");
        streaming_ = false;
      }
      const int r = libusb_clear_halt(handle_, bulk_endpoint_);
      if (r == LIBUSB_ERROR_NO_DEVICE) {
        gone_ = true;
        --in_flight_;
        return;
      }
      if (r != 0 && failure_.ok()) failure_ = UsbError("clearing a stalled endpoint", r);
      Resubmit(transfer);
      return;
    }
    case LIBUSB_TRANSFER_NO_DEVICE:
      gone_ = true;
      --in_flight_;
      return;
    case LIBUSB_TRANSFER_CANCELLED:
      --in_flight_;
      return;
    case LIBUSB_TRANSFER_ERROR:
    case LIBUSB_TRANSFER_TIMED_OUT:
    case LIBUSB_TRANSFER_OVERFLOW:
      ++stats_.transfer_errors;
      if (++consecutive_errors_ >= options_.max_consecutive_transfer_errors && failure_.ok()) {
        failure_ = IoError(Where() + ": " + std::to_string(consecutive_errors_) +
                           " bulk transfers in a row failed (check the cable, hub and USB "
                           "bandwidth)");
        streaming_ = false;
      }
      Resubmit(transfer);
      return;
  }
  --in_flight_;
}

void Ps3EyeSource::Resubmit(libusb_transfer* transfer) {
  if (!streaming_) {
    --in_flight_;
    return;
  }
  const int r = libusb_submit_transfer(transfer);
  if (r == 0) return;
  --in_flight_;
  if (r == LIBUSB_ERROR_NO_DEVICE) {
    gone_ = true;
  } else if (failure_.ok()) {
    failure_ = UsbError("resubmitting a bulk transfer", r);
  }
}

void Ps3EyeSource::OnFrame(const ps3eye::AssembledFrame& assembled) {
  const HostTime arrival = HostClock::now();
  // The assembler handed its buffer out with the frame: give it back first,
  // since the next frame may begin in this same transfer.
  const auto free = std::find(buffer_state_.begin(), buffer_state_.end(), BufferState::kFree);
  const std::int64_t ticks = pts_clock_->Unwrap(assembled.pts);
  (void)pts_clock_->Add(assembled.pts, arrival);
  if (free == buffer_state_.end()) {
    ++stats_.frames_no_buffer;
    assembler_->SetBuffer(raw_);
    return;
  }
  const auto slot = static_cast<std::size_t>(free - buffer_state_.begin());
  const ConstPlane raw{assembled.pixels, mode_.width_px, mode_.height_px,
                       mode_.width_px * (mode_.format == OutputFormat::kYuyv ? 2 : 1)};
  const MutablePlane grey{grey_[slot], mode_.width_px, mode_.height_px, mode_.width_px};
  // The OV7725 mosaic as the bridge sends it raw is GRBG (PS3EYEDriver).
  const Status converted = mode_.format == OutputFormat::kYuyv
                               ? YuyvToGrey(raw, grey)
                               : BayerToGrey(raw, BayerPattern::kGrbg, grey);
  assembler_->SetBuffer(raw_);
  if (!converted.ok()) {
    if (failure_.ok()) failure_ = converted.WithContext(Where());
    return;
  }
  Frame& frame = pending_[slot];
  frame.camera = camera_index_;
  frame.sequence = assembled.sequence;
  frame.exposure_start = pts_clock_->ToSensor(ticks);
  frame.arrival = arrival;
  frame.format = config().format;
  frame.pixels = std::span<const std::uint8_t>(grey_[slot].data(), grey_[slot].size());
  frame.buffer = static_cast<int>(slot);
  buffer_state_[slot] = BufferState::kReady;
  ready_.push_back(static_cast<int>(slot));
}

void Ps3EyeSource::HandleEvents(std::chrono::nanoseconds wait) {
  const auto us = std::max<std::int64_t>(
      0, std::chrono::duration_cast<std::chrono::microseconds>(wait).count());
  timeval tv{static_cast<time_t>(us / 1000000), static_cast<suseconds_t>(us % 1000000)};
  const int r = libusb_handle_events_timeout_completed(context_, &tv, nullptr);
  if (r == LIBUSB_ERROR_NO_DEVICE) gone_ = true;
  if (r != 0 && r != LIBUSB_ERROR_INTERRUPTED && r != LIBUSB_ERROR_TIMEOUT &&
      r != LIBUSB_ERROR_NO_DEVICE && failure_.ok()) {
    failure_ = UsbError("handling USB events", r);
  }
}

Result<Frame> Ps3EyeSource::DoNext(std::chrono::nanoseconds timeout) {
  const HostTime deadline = HostClock::now() + timeout;
  for (;;) {
    if (!ready_.empty()) {
      const int slot = ready_.front();
      ready_.pop_front();
      buffer_state_[static_cast<std::size_t>(slot)] = BufferState::kLent;
      return pending_[static_cast<std::size_t>(slot)];
    }
    // Frames complete before the fault are handed out first.
    if (gone_) return UnavailableError(Where() + ": unplugged");
    if (!failure_.ok()) return failure_;
    if (std::none_of(buffer_state_.begin(), buffer_state_.end(),
                     [](BufferState s) { return s == BufferState::kFree; })) {
      // Keep the transfers moving (frames are counted as dropped) while the
      // caller holds every buffer.
      HandleEvents(std::chrono::milliseconds(1));
      return FailedPreconditionError(Where() + ": all " + std::to_string(grey_.size()) +
                                     " buffers are lent out (Release frames)");
    }
    const auto remaining = deadline - HostClock::now();
    if (remaining <= HostClock::duration::zero()) {
      return TimeoutError(Where() + ": no frame within the timeout");
    }
    const std::uint64_t done_before = stats_.transfers + stats_.transfer_errors + stats_.stalls;
    HandleEvents(std::min<std::chrono::nanoseconds>(remaining, std::chrono::milliseconds(10)));
    // An event wait that came back with nothing done: a device node whose
    // poll() is always ready (emulated ones) would otherwise spin.
    if (stats_.transfers + stats_.transfer_errors + stats_.stalls == done_before) {
      std::this_thread::sleep_for(std::chrono::microseconds(200));
    }
  }
}

void Ps3EyeSource::DoRelease(int buffer) {
  if (buffer < 0 || buffer >= static_cast<int>(buffer_state_.size())) return;
  auto& state = buffer_state_[static_cast<std::size_t>(buffer)];
  if (state == BufferState::kLent) state = BufferState::kFree;
}

void Ps3EyeSource::CancelTransfers() {
  streaming_ = false;
  for (libusb_transfer* transfer : transfers_) (void)libusb_cancel_transfer(transfer);
  // Cancelled transfers come back through the event loop; a vanished
  // device returns them too, so this ends (the deadline guards a wedged one).
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(2);
  while (in_flight_ > 0 && std::chrono::steady_clock::now() < deadline) {
    HandleEvents(std::chrono::milliseconds(10));
  }
}

void Ps3EyeSource::FreeTransfers() {
  if (in_flight_ > 0) {
    // Still owned by libusb: freeing them would be a use after free. Leak
    // them and their memory instead (the context is torn down at close);
    // later starts do not wait for them again.
    transfers_.clear();
    for (auto& memory : transfer_memory_) abandoned_memory_.push_back(std::move(memory));
    transfer_memory_.clear();
    abandoned_transfers_ += in_flight_;
    in_flight_ = 0;
    return;
  }
  for (libusb_transfer* transfer : transfers_) libusb_free_transfer(transfer);
  transfers_.clear();
  transfer_memory_.clear();
}

Status Ps3EyeSource::DoStop() {
  CancelTransfers();
  FreeTransfers();
  ready_.clear();
  std::fill(buffer_state_.begin(), buffer_state_.end(), BufferState::kFree);
  if (gone_) return Status::Ok();  // nothing to tell a camera that is not there
  UsbBridge bridge(handle_, options_.control_timeout, Where());
  const Status stopped = ps3eye::RunSequence(ps3eye::StreamStopSequence(), bridge);
  if (stopped.code() == ErrorCode::kUnavailable) return Status::Ok();
  return stopped.WithContext("stream stop");
}

void Ps3EyeSource::DoClose() {
  if (handle_ != nullptr) {
    if (claimed_) (void)libusb_release_interface(handle_, ps3eye::kVideoInterface);
    libusb_close(handle_);
  }
  claimed_ = false;
  handle_ = nullptr;
  if (context_ != nullptr) libusb_exit(context_);
  context_ = nullptr;
  assembler_.reset();
  pts_clock_.reset();
}

}  // namespace mocap::capture
