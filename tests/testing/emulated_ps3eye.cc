#include "mocap/testing/emulated_ps3eye.h"

#include <linux/usbdevice_fs.h>
#include <sys/ioctl.h>
#include <umockdev.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <map>
#include <mutex>
#include <optional>
#include <thread>

#include "mocap/capture/internal/ps3eye_protocol.h"
#include "mocap/testing/umockdev_handler_thread.h"

namespace mocap::testing {
namespace {

namespace ps3 = capture::ps3eye;

[[noreturn]] void Fail(const std::string& what) {
  std::fprintf(stderr, "EmulatedPs3Eyes: %s\n", what.c_str());
  std::abort();
}

// Full-speed bulk packets of a high-speed device: a payload whose size is
// not a multiple of this ends in a short packet, which ends the URB.
constexpr std::size_t kBulkPacketBytes = 512;
constexpr std::uint8_t kBulkEndpoint = 0x81;

// Device descriptor (18 bytes) and one configuration: interface 0, vendor
// class, one bulk IN endpoint 0x81 of 512 bytes.
constexpr char kDescriptorsHex[] =
    "12010002000000401514002000010102"
    "0001"
    "09021900010100"
    "80fa"
    "090400000"
    "1ff000000"
    "07058102000200";

struct Urb {
  UMockdevIoctlData* urb = nullptr;     // the resolved usbdevfs_urb (a reference held)
  UMockdevIoctlData* buffer = nullptr;  // its data buffer (a reference held)
  usbdevfs_urb* get() const { return reinterpret_cast<usbdevfs_urb*>(urb->data); }
  void Release() {
    if (buffer != nullptr) umockdev_ioctl_data_unref(buffer);
    if (urb != nullptr) umockdev_ioctl_data_unref(urb);
    buffer = urb = nullptr;
  }
};

struct Camera {
  EmulatedPs3EyeConfig config;
  std::string devnode;
  std::string syspath;
  bool unplugged = false;
  std::array<std::uint8_t, 256> bridge{};
  std::array<std::uint8_t, 256> sensor{};
  std::deque<Urb> control_done;  // answered, waiting to be reaped
  std::deque<Urb> bulk;          // submitted, oldest first
  std::deque<Urb> discarded;
  bool halted = false;
  bool cancel_continuation = false;  // after a short URB of a split transfer
  int fail_urbs = 0;
  int fail_error = 0;
  bool short_next = false;
  bool error_next = false;
  std::int64_t budget = 0;               // produced frames not yet on the bus
  std::int64_t next_frame = 0;           // index of the next frame to put on the bus
  std::vector<std::uint8_t> stream;      // payloads of the frame on the bus
  std::vector<std::size_t> packet_ends;  // offsets in `stream` where a short packet ends
  std::size_t position = 0;
  EmulatedPs3Eyes::State state;

  void ResetSensor() {
    sensor.fill(0);
    sensor[ps3::kSensorIdHigh] = 0x77;
    sensor[ps3::kSensorIdLow] = 0x21;
  }
};

}  // namespace

struct EmulatedPs3Eyes::Impl {
  UMockdevTestbed* testbed = nullptr;
  UMockdevIoctlBase* handler = nullptr;
  std::optional<UmockdevHandlerThread> handler_thread;
  mutable std::mutex mutex;
  std::vector<std::unique_ptr<Camera>> cameras;
  std::map<std::string, Camera*> by_devnode;

  Camera& At(int camera) const {
    if (camera < 0 || camera >= static_cast<int>(cameras.size()))
      Fail("no camera " + std::to_string(camera));
    return *cameras[static_cast<std::size_t>(camera)];
  }

  // --- registers -----------------------------------------------------------

  void StartStream(Camera& cam) {
    const std::uint8_t com7 = cam.sensor[ps3::kSensorCom7];
    ps3::Mode mode;
    mode.width_px = (com7 & 0x40) != 0 ? 320 : 640;
    mode.height_px = (com7 & 0x40) != 0 ? 240 : 480;
    mode.format = (com7 & 0x01) != 0 ? ps3::OutputFormat::kRawBayer : ps3::OutputFormat::kYuyv;
    int fps = 0;
    const int max_fps = mode.width_px == 640 ? ps3::kMaxFpsVga : ps3::kMaxFpsQvga;
    for (int f = ps3::kMinFps; f <= max_fps; ++f) {
      mode.fps = f;
      auto rate = ps3::FrameRateFor(mode);
      if (rate.ok() && rate.value().fps == f &&
          rate.value().clkrc == cam.sensor[ps3::kSensorClock] &&
          rate.value().com4 == cam.sensor[ps3::kSensorCom4] &&
          rate.value().bridge_clock == cam.bridge[ps3::kBridgeCameraClock]) {
        fps = f;
      }
    }
    if (fps == 0)
      cam.state.errors.push_back("stream started with rate registers that match no table entry");
    cam.state.width_px = mode.width_px;
    cam.state.height_px = mode.height_px;
    cam.state.yuyv = mode.format == ps3::OutputFormat::kYuyv;
    cam.state.fps = fps;
    cam.state.streaming = true;
  }

  void WriteBridge(Camera& cam, std::uint8_t reg, std::uint8_t value) {
    cam.bridge[reg] = value;
    if (reg == ps3::kSccbSubAddress || reg == ps3::kSccbWriteData)
      return;  // port, logged as sensor writes
    if (reg != ps3::kSccbOperation) {
      cam.state.writes.push_back({false, reg, value});
      if (reg == ps3::kBridgeReset) {
        if (value == ps3::kBridgeStreamOn) {
          StartStream(cam);
        } else {
          cam.state.streaming = false;
        }
      }
      return;
    }
    std::uint8_t& status = cam.bridge[ps3::kSccbStatus];
    if (cam.bridge[ps3::kSccbAddress] != ps3::kSensorBusAddress) {
      cam.state.errors.push_back("SCCB operation with sensor address " +
                                 std::to_string(cam.bridge[ps3::kSccbAddress]));
      status = ps3::kSccbStatusError;
      return;
    }
    const std::uint8_t sensor_reg = cam.bridge[ps3::kSccbSubAddress];
    status = ps3::kSccbStatusOk;
    if (value == ps3::kSccbOpWrite) {
      const std::uint8_t data = cam.bridge[ps3::kSccbWriteData];
      cam.state.writes.push_back({true, sensor_reg, data});
      if (sensor_reg == ps3::kSensorCom7 && (data & ps3::kSensorResetValue) != 0) {
        cam.ResetSensor();
      } else {
        cam.sensor[sensor_reg] = data;
      }
    } else if (value == ps3::kSccbOpRead) {
      cam.bridge[ps3::kSccbReadData] = cam.sensor[sensor_reg];
    } else if (value != ps3::kSccbOpSetRegister) {
      cam.state.errors.push_back("unknown SCCB operation " + std::to_string(value));
      status = ps3::kSccbStatusError;
    }
  }

  // A control URB is answered when submitted (the bridge replies at once).
  void AnswerControl(Camera& cam, Urb urb) {
    usbdevfs_urb* u = urb.get();
    ++cam.state.control_transfers;
    std::uint8_t* b = urb.buffer->data;
    const std::uint8_t request_type = b[0];
    const std::uint8_t request = b[1];
    const unsigned index = b[4] | (b[5] << 8);
    const unsigned length = b[6] | (b[7] << 8);
    u->actual_length = 0;
    u->status = 0;
    if (request != ps3::kBridgeRequest || length != 1 || index > 0xFF || u->buffer_length < 9 ||
        (request_type != ps3::kRequestTypeWrite && request_type != ps3::kRequestTypeRead)) {
      cam.state.errors.push_back("unsupported control request type " +
                                 std::to_string(request_type) + " request " +
                                 std::to_string(request) + " length " + std::to_string(length));
      u->status = -EPIPE;  // the device stalls requests it does not know
    } else if (request_type == ps3::kRequestTypeWrite) {
      WriteBridge(cam, static_cast<std::uint8_t>(index), b[8]);
      u->actual_length = 1;
    } else {
      b[8] = cam.bridge[index];
      u->actual_length = 1;
    }
    cam.control_done.push_back(urb);
  }

  // --- the stream ------------------------------------------------------------

  void NextFrameOnBus(Camera& cam) {
    const std::int64_t k = cam.next_frame++;
    --cam.budget;
    const int w = cam.state.width_px;
    const int h = cam.state.height_px;
    std::vector<std::uint8_t> raw = RawImage(cam.config.content, k, w, h, cam.state.yuyv);
    if (cam.short_next) raw.resize(raw.size() / 2);
    const bool error_flag = cam.error_next;
    cam.short_next = cam.error_next = false;
    const double fps = cam.state.fps > 0 ? cam.state.fps : 30.0;
    const auto pts = static_cast<std::uint32_t>(
        (static_cast<std::uint64_t>(cam.config.first_pts) +
         static_cast<std::uint64_t>(static_cast<double>(k) * cam.config.pts_ticks_per_second /
                                    fps)) &
        0xFFFFFFFFu);
    cam.stream.clear();
    cam.packet_ends.clear();
    cam.position = 0;
    const std::size_t per_payload = ps3::kPayloadBytes - ps3::kHeaderBytes;
    std::size_t offset = 0;
    int payload = 0;
    while (offset < raw.size()) {
      const std::size_t n = std::min(per_payload, raw.size() - offset);
      std::uint8_t flags = ps3::kFlagPts | ps3::kFlagEoh | static_cast<std::uint8_t>(k & 1);
      if (offset + n == raw.size()) flags |= ps3::kFlagEof;
      if (error_flag && payload == 3) flags |= ps3::kFlagErr;
      const std::uint8_t header[ps3::kHeaderBytes] = {static_cast<std::uint8_t>(ps3::kHeaderBytes),
                                                      flags,
                                                      static_cast<std::uint8_t>(pts),
                                                      static_cast<std::uint8_t>(pts >> 8),
                                                      static_cast<std::uint8_t>(pts >> 16),
                                                      static_cast<std::uint8_t>(pts >> 24),
                                                      0,
                                                      0,
                                                      0,
                                                      0,
                                                      0,
                                                      0};
      cam.stream.insert(cam.stream.end(), header, header + ps3::kHeaderBytes);
      cam.stream.insert(cam.stream.end(), raw.begin() + static_cast<std::ptrdiff_t>(offset),
                        raw.begin() + static_cast<std::ptrdiff_t>(offset + n));
      if ((n + ps3::kHeaderBytes) % kBulkPacketBytes != 0)
        cam.packet_ends.push_back(cam.stream.size());
      offset += n;
      ++payload;
    }
  }

  // Copies what the device sends next into `out` (at most `capacity`):
  // until the URB is full or a short packet ends it. Returns bytes copied;
  // `ended` is set when a short packet (or the end of data) ended it.
  std::size_t Fill(Camera& cam, std::uint8_t* out, std::size_t capacity, bool& ended) {
    std::size_t copied = 0;
    ended = false;
    while (copied < capacity) {
      if (cam.position >= cam.stream.size()) {
        if (cam.budget <= 0 || !cam.state.streaming) {
          ended = copied > 0;  // the device idles: what came so far completes the URB
          return copied;
        }
        NextFrameOnBus(cam);
      }
      std::size_t until = cam.stream.size();
      for (std::size_t end : cam.packet_ends) {
        if (end > cam.position) {
          until = end;
          break;
        }
      }
      const std::size_t n = std::min(capacity - copied, until - cam.position);
      if (out != nullptr) std::memcpy(out + copied, cam.stream.data() + cam.position, n);
      copied += n;
      cam.position += n;
      if (cam.position == cam.stream.size()) ++cam.state.frames_sent;
      if (cam.position == until && until != cam.stream.size() + 1 &&
          std::find(cam.packet_ends.begin(), cam.packet_ends.end(), until) !=
              cam.packet_ends.end()) {
        ended = true;
        return copied;
      }
    }
    return copied;
  }

  bool DataWaiting(const Camera& cam) const {
    return cam.state.streaming && (cam.position < cam.stream.size() || cam.budget > 0);
  }

  // Completes the oldest bulk URB if the device has something for it.
  bool CompleteBulk(Camera& cam) {
    if (cam.bulk.empty()) return false;
    Urb& urb = cam.bulk.front();
    usbdevfs_urb* u = urb.get();
    const bool continuation = (u->flags & USBDEVFS_URB_BULK_CONTINUATION) != 0;
    u->actual_length = 0;
    if (continuation && cam.cancel_continuation) {
      u->status = -ECONNRESET;  // the kernel cancels the rest of a transfer cut short
    } else {
      cam.cancel_continuation = false;
      if (cam.halted) {
        u->status = -EPIPE;
      } else if (!DataWaiting(cam)) {
        return false;
      } else if (cam.fail_urbs > 0) {
        --cam.fail_urbs;
        bool ended = false;
        (void)Fill(cam, nullptr, static_cast<std::size_t>(u->buffer_length),
                   ended);  // lost on the wire
        u->status = -cam.fail_error;
      } else {
        bool ended = false;
        const std::size_t n =
            Fill(cam, urb.buffer->data, static_cast<std::size_t>(u->buffer_length), ended);
        u->actual_length = static_cast<int>(n);
        u->status = 0;
        if (static_cast<int>(n) < u->buffer_length && (u->flags & USBDEVFS_URB_SHORT_NOT_OK) != 0) {
          u->status = -EREMOTEIO;
          cam.cancel_continuation = true;
        }
      }
    }
    return true;
  }

  // --- ioctls ----------------------------------------------------------------

  static gboolean OnIoctl(UMockdevIoctlBase*, UMockdevIoctlClient* client, gpointer self) {
    return static_cast<Impl*>(self)->Handle(client);
  }

  gboolean Handle(UMockdevIoctlClient* client) {
    std::lock_guard<std::mutex> lock(mutex);
    const auto found = by_devnode.find(umockdev_ioctl_client_get_devnode(client));
    if (found == by_devnode.end()) return FALSE;
    Camera& cam = *found->second;
    const unsigned long request = umockdev_ioctl_client_get_request(client);
    UMockdevIoctlData* arg = umockdev_ioctl_client_get_arg(client);
    const bool reap = request == USBDEVFS_REAPURB || request == USBDEVFS_REAPURBNDELAY;
    if (cam.unplugged && !reap) {
      umockdev_ioctl_client_complete(client, -1, ENODEV);
      return TRUE;
    }
    GError* error = nullptr;
    auto resolve = [&](UMockdevIoctlData* data, std::size_t offset, std::size_t size) {
      UMockdevIoctlData* out = umockdev_ioctl_data_resolve(data, offset, size, &error);
      if (error != nullptr) {
        cam.state.errors.push_back(std::string("resolving ioctl data: ") + error->message);
        g_clear_error(&error);
      }
      return out;
    };
    int result = 0;
    switch (request) {
      case USBDEVFS_GET_CAPABILITIES: {
        UMockdevIoctlData* caps = resolve(arg, 0, sizeof(std::uint32_t));
        if (caps == nullptr) {
          result = EFAULT;
          break;
        }
        std::memcpy(caps->data, &cam.config.capabilities, sizeof(std::uint32_t));
        umockdev_ioctl_data_unref(caps);
        break;
      }
      case USBDEVFS_CLAIMINTERFACE:
      case USBDEVFS_DISCONNECT_CLAIM:
        cam.state.claimed = true;
        break;
      case USBDEVFS_RELEASEINTERFACE:
        cam.state.claimed = false;
        break;
      case USBDEVFS_GETDRIVER:
      case USBDEVFS_IOCTL:
        result = ENODATA;  // no kernel driver bound
        break;
      case USBDEVFS_CLEAR_HALT:
        cam.halted = false;
        ++cam.state.clear_halts;
        break;
      case USBDEVFS_SETINTERFACE:
      case USBDEVFS_SETCONFIGURATION:
      case USBDEVFS_RESET:
      case USBDEVFS_RESETEP:
        break;
      case USBDEVFS_SUBMITURB: {
        Urb urb;
        urb.urb = resolve(arg, 0, sizeof(usbdevfs_urb));
        if (urb.urb == nullptr) {
          result = EFAULT;
          break;
        }
        usbdevfs_urb* u = urb.get();
        if (u->buffer_length <= 0 || u->buffer_length > (1 << 24)) {
          urb.Release();
          result = EINVAL;
          break;
        }
        urb.buffer = resolve(urb.urb, offsetof(usbdevfs_urb, buffer),
                             static_cast<std::size_t>(u->buffer_length));
        if (urb.buffer == nullptr) {
          urb.Release();
          result = EFAULT;
          break;
        }
        if (u->type == USBDEVFS_URB_TYPE_CONTROL && u->endpoint == 0) {
          AnswerControl(cam, urb);
        } else if (u->type == USBDEVFS_URB_TYPE_BULK && u->endpoint == kBulkEndpoint) {
          ++cam.state.bulk_urbs;
          if ((u->flags & USBDEVFS_URB_BULK_CONTINUATION) != 0) ++cam.state.continuation_urbs;
          cam.state.max_urb_bytes = std::max(cam.state.max_urb_bytes, u->buffer_length);
          cam.bulk.push_back(urb);
        } else {
          cam.state.errors.push_back("URB of type " + std::to_string(u->type) + " to endpoint " +
                                     std::to_string(u->endpoint));
          urb.Release();
          result = EINVAL;
        }
        break;
      }
      case USBDEVFS_REAPURB:
      case USBDEVFS_REAPURBNDELAY: {
        Urb done;
        if (!cam.discarded.empty()) {
          done = cam.discarded.front();
          cam.discarded.pop_front();
          done.get()->status = -ENOENT;
          done.get()->actual_length = 0;
        } else if (!cam.control_done.empty()) {
          done = cam.control_done.front();
          cam.control_done.pop_front();
          if (cam.unplugged) done.get()->status = -ESHUTDOWN;
        } else if (cam.unplugged && !cam.bulk.empty()) {
          // As the kernel after a disconnect (REAP_AFTER_DISCONNECT): URBs
          // still queued come back killed, then reaping answers ENODEV.
          done = cam.bulk.front();
          cam.bulk.pop_front();
          done.get()->status = -ESHUTDOWN;
          done.get()->actual_length = 0;
        } else if (cam.unplugged) {
          result = ENODEV;
          break;
        } else if (CompleteBulk(cam)) {
          done = cam.bulk.front();
          cam.bulk.pop_front();
        } else {
          result = EAGAIN;
          break;
        }
        UMockdevIoctlData* where = resolve(arg, 0, sizeof(void*));
        if (where == nullptr) {
          done.Release();
          result = EFAULT;
          break;
        }
        umockdev_ioctl_data_set_ptr(where, 0, done.urb);
        umockdev_ioctl_data_unref(where);
        done.Release();
        break;
      }
      case USBDEVFS_DISCARDURB: {
        gulong address = 0;
        std::memcpy(&address, arg->data, sizeof(address));
        result = EINVAL;
        for (std::deque<Urb>* queue : {&cam.bulk, &cam.control_done}) {
          for (auto it = queue->begin(); it != queue->end(); ++it) {
            if (it->urb->client_addr == address) {
              cam.discarded.push_back(*it);
              queue->erase(it);
              result = 0;
              break;
            }
          }
          if (result == 0) break;
        }
        break;
      }
      default:
        result = ENOTTY;
        break;
    }
    umockdev_ioctl_client_complete(client, result == 0 ? 0 : -1, result);
    return TRUE;
  }
};

EmulatedPs3Eyes::EmulatedPs3Eyes() : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.testbed = umockdev_testbed_new();
  m.handler = umockdev_ioctl_base_new();
  g_signal_connect(m.handler, "handle-ioctl", G_CALLBACK(&Impl::OnIoctl), &m);
  m.handler_thread.emplace();
}

EmulatedPs3Eyes::~EmulatedPs3Eyes() {
  Impl& m = *impl_;
  m.handler_thread.reset();
  for (auto& cam : m.cameras) {
    for (std::deque<Urb>* queue : {&cam->bulk, &cam->control_done, &cam->discarded}) {
      for (Urb& urb : *queue) urb.Release();
    }
  }
  for (int i = 0; i < 50; ++i) (void)::close(-1);  // see EmulatedV4l2's destructor
  g_object_unref(m.testbed);
  g_object_unref(m.handler);
}

int EmulatedPs3Eyes::Add(EmulatedPs3EyeConfig config) {
  Impl& m = *impl_;
  auto cam = std::make_unique<Camera>();
  cam->config = std::move(config);
  if (cam->config.devnum < 1 || cam->config.devnum > 127) Fail("devnum must be 1-127");
  char devnode[32];
  std::snprintf(devnode, sizeof(devnode), "/dev/bus/usb/001/%03d", cam->config.devnum);
  cam->devnode = devnode;
  cam->syspath = "/sys/devices/pci0000:00/0000:00:14.0/usb1/" + cam->config.port;
  cam->ResetSensor();
  Camera* raw = cam.get();
  {
    std::lock_guard<std::mutex> lock(m.mutex);
    m.by_devnode[raw->devnode] = raw;
    m.cameras.push_back(std::move(cam));
  }
  // Attached before the device exists, so the first open already reaches us.
  if (!m.handler_thread->AttachIoctl(m.testbed, raw->devnode, m.handler)) {
    Fail("umockdev_testbed_attach_ioctl failed for " + raw->devnode);
  }
  const std::string record =
      "P: /devices/pci0000:00/0000:00:14.0/usb1/" + raw->config.port +
      "\nN: " + raw->devnode.substr(5) +
      "\nE: SUBSYSTEM=usb\nE: DEVTYPE=usb_device\nE: DRIVER=usb\nE: BUSNUM=001\nE: DEVNUM=" +
      raw->devnode.substr(raw->devnode.size() - 3) + "\nE: DEVNAME=" + raw->devnode +
      "\nE: PRODUCT=1415/2000/100\nA: idVendor=1415\nA: idProduct=2000\nA: busnum=1\nA: devnum=" +
      std::to_string(raw->config.devnum) +
      "\nA: speed=480\nA: bConfigurationValue=1\nA: bNumInterfaces= 1\nA: product=USB "
      "Camera-B4.09.24.1"
      "\nA: manufacturer=OmniVision Technologies, Inc.\nH: descriptors=" +
      std::string(kDescriptorsHex) + "\n";
  GError* error = nullptr;
  if (!umockdev_testbed_add_from_string(m.testbed, record.c_str(), &error)) {
    const std::string what = error != nullptr ? error->message : "?";
    if (error != nullptr) g_error_free(error);
    Fail("umockdev_testbed_add_from_string failed: " + what);
  }
  return static_cast<int>(m.cameras.size()) - 1;
}

std::string EmulatedPs3Eyes::root_dir() const {
  gchar* root = umockdev_testbed_get_root_dir(impl_->testbed);
  std::string out = root;
  g_free(root);
  return out;
}

std::string EmulatedPs3Eyes::UsbDevice(int camera) const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  char text[16];
  std::snprintf(text, sizeof(text), "001:%03d", impl_->At(camera).config.devnum);
  return text;
}

void EmulatedPs3Eyes::Produce(int camera, int frames) {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  Camera& cam = impl_->At(camera);
  cam.budget += frames;
  cam.state.frames_produced += frames;
}

void EmulatedPs3Eyes::FailTransfers(int camera, int urbs, int error) {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  Camera& cam = impl_->At(camera);
  cam.fail_urbs += urbs;
  cam.fail_error = error;
}

void EmulatedPs3Eyes::Stall(int camera) {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  impl_->At(camera).halted = true;
}

void EmulatedPs3Eyes::ShortFrame(int camera) {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  impl_->At(camera).short_next = true;
}

void EmulatedPs3Eyes::ErrorFlag(int camera) {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  impl_->At(camera).error_next = true;
}

void EmulatedPs3Eyes::Unplug(int camera) {
  std::string syspath;
  {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    Camera& cam = impl_->At(camera);
    cam.unplugged = true;
    syspath = cam.syspath;
  }
  umockdev_testbed_uevent(impl_->testbed, syspath.c_str(), "remove");
}

void EmulatedPs3Eyes::Pattern(std::int64_t frame, int width_px, int height_px,
                              std::vector<std::uint8_t>& grey) {
  grey.resize(static_cast<std::size_t>(width_px) * static_cast<std::size_t>(height_px));
  for (int y = 0; y < height_px; ++y) {
    for (int x = 0; x < width_px; ++x) {
      grey[static_cast<std::size_t>(y) * static_cast<std::size_t>(width_px) +
           static_cast<std::size_t>(x)] =
          static_cast<std::uint8_t>((x * 7 + y * 13 + frame * 29) & 0xFF);
    }
  }
}

std::vector<std::uint8_t> EmulatedPs3Eyes::RawImage(const FrameContent& content, std::int64_t frame,
                                                    int width_px, int height_px, bool yuyv) {
  std::vector<std::uint8_t> grey;
  if (content) {
    content(frame, width_px, height_px, grey);
  } else {
    Pattern(frame, width_px, height_px, grey);
  }
  grey.resize(static_cast<std::size_t>(width_px) * static_cast<std::size_t>(height_px));
  if (!yuyv) return grey;  // under IR light every site of the mosaic sees the same
  std::vector<std::uint8_t> out(grey.size() * 2);
  for (std::size_t i = 0; i < grey.size(); ++i) {
    out[2 * i] = grey[i];
    out[2 * i + 1] = 128;
  }
  return out;
}

EmulatedPs3Eyes::State EmulatedPs3Eyes::state(int camera) const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->At(camera).state;
}

}  // namespace mocap::testing
