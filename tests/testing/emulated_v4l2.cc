#include "mocap/testing/umockdev_handler_thread.h"
#include "mocap/testing/emulated_v4l2.h"

#include <fcntl.h>
#include <linux/videodev2.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <unistd.h>
#include <umockdev.h>

#include <algorithm>
#include <cerrno>
#include <cstddef>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <mutex>
#include <optional>
#include <thread>

#include "mocap/testing/v4l2_mmap_shim.h"

namespace mocap::testing {
namespace {

[[noreturn]] void Fail(const std::string& what) {
  std::fprintf(stderr, "EmulatedV4l2: %s\n", what.c_str());
  std::abort();
}

bool IsBayer8(std::uint32_t fourcc) {
  return fourcc == V4L2_PIX_FMT_SGRBG8 || fourcc == V4L2_PIX_FMT_SBGGR8 ||
         fourcc == V4L2_PIX_FMT_SGBRG8 || fourcc == V4L2_PIX_FMT_SRGGB8;
}

int BytesPerPixel(std::uint32_t fourcc) {
  return fourcc == V4L2_PIX_FMT_GREY || IsBayer8(fourcc) ? 1 : 2;
}

std::uint32_t Mask(std::uint32_t fourcc) {
  if (BytesPerPixel(fourcc) == 1 || fourcc == V4L2_PIX_FMT_YUYV) return 0xff;
  if (fourcc == V4L2_PIX_FMT_Y10) return 0x3ff;
  return 0xffff;
}

std::size_t PageSize() { return static_cast<std::size_t>(sysconf(_SC_PAGESIZE)); }

}  // namespace

struct EmulatedV4l2::Impl {
  struct Slot {
    unsigned long userptr = 0;  // USERPTR: client address
    std::uint32_t offset = 0;   // MMAP: where the buffer lies in the backing file
    std::uint32_t length = 0;
    bool queued = false;
    bool done = false;
    v4l2_buffer result{};
  };

  EmulatedV4l2Config config;
  UMockdevTestbed* testbed = nullptr;
  UMockdevIoctlBase* handler = nullptr;
  std::optional<UmockdevHandlerThread> handler_thread;
  std::string syspath;
  // MMAP buffers: a file in the testbed that clients map through the shim,
  // mapped here too (shared) so DQBUF writes the frame where they read it.
  std::string backing_path;
  int backing_fd = -1;
  std::uint8_t* backing = nullptr;
  std::size_t backing_bytes = 0;
  std::string shim_env_before;  // the shim's variable before this device
  bool had_shim_env = false;

  mutable std::mutex mutex;
  bool unplugged = false;
  std::int64_t pending = 0;
  std::uint32_t next_sequence = 0;
  std::vector<Slot> slots;
  std::deque<int> queue;  // queued, in QBUF order
  std::deque<int> done;   // filled, in fill order
  State state;

  v4l2_pix_format Format() const {
    v4l2_pix_format pix{};
    pix.width = static_cast<std::uint32_t>(state.width_px);
    pix.height = static_cast<std::uint32_t>(state.height_px);
    pix.pixelformat = state.fourcc;
    pix.field = V4L2_FIELD_NONE;
    const int align = std::max(1, config.row_alignment_bytes);
    const int row = state.width_px * BytesPerPixel(state.fourcc);
    pix.bytesperline = static_cast<std::uint32_t>((row + align - 1) / align * align);
    pix.sizeimage = pix.bytesperline * pix.height;
    pix.colorspace = V4L2_COLORSPACE_RAW;
    return pix;
  }

  void Adjust(v4l2_pix_format& pix) const {
    if (std::find(config.formats.begin(), config.formats.end(), pix.pixelformat) ==
        config.formats.end()) {
      pix.pixelformat = config.formats.front();  // as the kernel: replace, never fail
    }
    const int step = std::max(1, config.width_step_px);
    int w = std::clamp(static_cast<int>(pix.width), step, config.max_width_px);
    w = w / step * step;
    int h = std::clamp(static_cast<int>(pix.height), 1, config.max_height_px);
    if (IsBayer8(pix.pixelformat) && h > 1) h = h / 2 * 2;  // whole 2x2 cells
    pix.width = static_cast<std::uint32_t>(w);
    pix.height = static_cast<std::uint32_t>(h);
  }

  // Returns errno (0: success). `data` holds the ioctl's struct, already
  // resolved; DQBUF also writes the pixels through `data`.
  int Handle(unsigned long request, UMockdevIoctlData* data) {
    std::lock_guard<std::mutex> lock(mutex);
    if (unplugged) return ENODEV;
    void* arg = data ? data->data : nullptr;
    switch (request) {
      case VIDIOC_QUERYCAP: {
        auto* cap = static_cast<v4l2_capability*>(arg);
        *cap = {};
        std::snprintf(reinterpret_cast<char*>(cap->driver), sizeof(cap->driver), "mocap_emul");
        std::snprintf(reinterpret_cast<char*>(cap->card), sizeof(cap->card), "%s",
                      config.card.c_str());
        std::snprintf(reinterpret_cast<char*>(cap->bus_info), sizeof(cap->bus_info),
                      "platform:emulated-%d", config.minor);
        cap->version = 0x060100;
        cap->device_caps =
            V4L2_CAP_VIDEO_CAPTURE | (config.streaming_capability ? V4L2_CAP_STREAMING : 0);
        cap->capabilities = cap->device_caps | V4L2_CAP_DEVICE_CAPS;
        return 0;
      }
      case VIDIOC_ENUM_FMT: {
        auto* desc = static_cast<v4l2_fmtdesc*>(arg);
        if (desc->type != V4L2_BUF_TYPE_VIDEO_CAPTURE || desc->index >= config.formats.size()) {
          return EINVAL;
        }
        const std::uint32_t index = desc->index;
        *desc = {};
        desc->index = index;
        desc->type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
        desc->pixelformat = config.formats[index];
        std::snprintf(reinterpret_cast<char*>(desc->description), sizeof(desc->description),
                      "%.4s", reinterpret_cast<const char*>(&config.formats[index]));
        return 0;
      }
      case VIDIOC_G_FMT:
      case VIDIOC_S_FMT:
      case VIDIOC_TRY_FMT: {
        auto* format = static_cast<v4l2_format*>(arg);
        if (format->type != V4L2_BUF_TYPE_VIDEO_CAPTURE) return EINVAL;
        if (request == VIDIOC_G_FMT) {
          format->fmt.pix = Format();
          return 0;
        }
        v4l2_pix_format pix = format->fmt.pix;
        Adjust(pix);
        if (request == VIDIOC_S_FMT) {
          if (state.buffers > 0) return EBUSY;  // as vb2: no format change with buffers
          state.fourcc = pix.pixelformat;
          state.width_px = static_cast<int>(pix.width);
          state.height_px = static_cast<int>(pix.height);
          format->fmt.pix = Format();
        } else {
          const State saved = state;
          state.fourcc = pix.pixelformat;
          state.width_px = static_cast<int>(pix.width);
          state.height_px = static_cast<int>(pix.height);
          format->fmt.pix = Format();
          state = saved;
        }
        return 0;
      }
      case VIDIOC_G_PARM:
      case VIDIOC_S_PARM: {
        auto* parm = static_cast<v4l2_streamparm*>(arg);
        if (parm->type != V4L2_BUF_TYPE_VIDEO_CAPTURE) return EINVAL;
        if (request == VIDIOC_S_PARM) {
          const v4l2_fract want = parm->parm.capture.timeperframe;
          if (want.numerator != 0 && want.denominator != 0) {
            // Whole frames per second, at most the maximum.
            const double hz = static_cast<double>(want.denominator) / want.numerator;
            const int rate = std::clamp(static_cast<int>(hz + 0.5), 1, config.max_frame_rate_hz);
            state.interval_num = 1;
            state.interval_den = rate;
          }
        }
        parm->parm.capture = {};
        parm->parm.capture.capability = V4L2_CAP_TIMEPERFRAME;
        parm->parm.capture.timeperframe.numerator = static_cast<std::uint32_t>(state.interval_num);
        parm->parm.capture.timeperframe.denominator =
            static_cast<std::uint32_t>(state.interval_den);
        parm->parm.capture.readbuffers = 0;
        return 0;
      }
      case VIDIOC_QUERYCTRL: {
        auto* query = static_cast<v4l2_queryctrl*>(arg);
        const std::uint32_t id = query->id;
        *query = {};
        query->id = id;
        query->type = V4L2_CTRL_TYPE_INTEGER;
        query->step = 1;
        if (id == V4L2_CID_EXPOSURE_AUTO && config.has_exposure) {
          query->type = V4L2_CTRL_TYPE_MENU;
          query->maximum = V4L2_EXPOSURE_APERTURE_PRIORITY;
          query->default_value = V4L2_EXPOSURE_APERTURE_PRIORITY;
          std::snprintf(reinterpret_cast<char*>(query->name), sizeof(query->name), "Auto Exposure");
        } else if (id == V4L2_CID_EXPOSURE_ABSOLUTE && config.has_exposure) {
          query->minimum = 1;
          query->maximum = 5000;
          query->default_value = 156;
          std::snprintf(reinterpret_cast<char*>(query->name), sizeof(query->name), "Exposure");
        } else if (id == V4L2_CID_GAIN && config.has_gain) {
          query->maximum = 255;
          query->default_value = 32;
          std::snprintf(reinterpret_cast<char*>(query->name), sizeof(query->name), "Gain");
        } else {
          return EINVAL;
        }
        return 0;
      }
      case VIDIOC_G_CTRL:
      case VIDIOC_S_CTRL: {
        auto* control = static_cast<v4l2_control*>(arg);
        int* value = nullptr;
        int maximum = 0;
        int minimum = 0;
        if (control->id == V4L2_CID_EXPOSURE_AUTO && config.has_exposure) {
          value = &state.exposure_auto;
          maximum = V4L2_EXPOSURE_APERTURE_PRIORITY;
        } else if (control->id == V4L2_CID_EXPOSURE_ABSOLUTE && config.has_exposure) {
          value = &state.exposure_absolute;
          minimum = 1;
          maximum = 5000;
        } else if (control->id == V4L2_CID_GAIN && config.has_gain) {
          value = &state.gain;
          maximum = 255;
        } else {
          return EINVAL;
        }
        if (request == VIDIOC_S_CTRL) {
          if (control->value < minimum || control->value > maximum) return ERANGE;
          *value = control->value;
        } else {
          control->value = *value;
        }
        return 0;
      }
      case VIDIOC_REQBUFS: {
        auto* req = static_cast<v4l2_requestbuffers*>(arg);
        if (req->type != V4L2_BUF_TYPE_VIDEO_CAPTURE) return EINVAL;
        const bool mmap = req->memory == V4L2_MEMORY_MMAP;
        if (!(mmap && config.supports_mmap) &&
            !(req->memory == V4L2_MEMORY_USERPTR && config.supports_userptr)) {
          return EINVAL;
        }
        if (state.streaming) return EBUSY;
        const std::uint32_t count = std::min<std::uint32_t>(req->count, 32);
        // QUERYBUF reports the plane size the format needs, as vb2 does;
        // USERPTR clients (v4l2-ctl) allocate that much.
        Slot fresh;
        fresh.length = Format().sizeimage;
        UnmapBacking();
        slots.assign(count, fresh);
        if (mmap && count > 0) {
          // Buffer i at i * (plane size rounded up to pages), as the shim expects.
          const std::size_t stride = (fresh.length + PageSize() - 1) / PageSize() * PageSize();
          if (!MapBacking(stride * count)) return ENOMEM;
          for (std::uint32_t i = 0; i < count; ++i) {
            slots[i].offset = static_cast<std::uint32_t>(i * stride);
          }
        }
        queue.clear();
        done.clear();
        state.buffers = static_cast<int>(count);
        state.queued = 0;
        if (count == 0) {
          ++state.frees;
        } else {
          state.memory = req->memory;
        }
        req->count = count;
        req->capabilities = (config.supports_mmap ? V4L2_BUF_CAP_SUPPORTS_MMAP : 0u) |
                            (config.supports_userptr ? V4L2_BUF_CAP_SUPPORTS_USERPTR : 0u);
        return 0;
      }
      case VIDIOC_QUERYBUF:
      case VIDIOC_QBUF:
      case VIDIOC_DQBUF:
        return HandleBuffer(request, data);
      case VIDIOC_STREAMON:
      case VIDIOC_STREAMOFF: {
        if (*static_cast<int*>(arg) != V4L2_BUF_TYPE_VIDEO_CAPTURE) return EINVAL;
        if (request == VIDIOC_STREAMON) {
          if (slots.empty()) return EINVAL;
          if (!state.streaming) ++state.streamon_count;
          state.streaming = true;
        } else {
          // As vb2: every buffer returns to userspace, filled or not.
          state.streaming = false;
          for (Slot& s : slots) s.queued = s.done = false;
          queue.clear();
          done.clear();
          state.queued = 0;
        }
        return 0;
      }
      default:
        return ENOTTY;
    }
  }

  void Describe(int index, v4l2_buffer& buf) const {
    const Slot& s = slots[static_cast<std::size_t>(index)];
    buf = s.result;  // as vb2: the last fill's fields stay until the next QBUF
    buf.index = static_cast<std::uint32_t>(index);
    buf.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    buf.memory = state.memory;
    if (state.memory == V4L2_MEMORY_MMAP) {
      buf.m.offset = s.offset;
    } else {
      buf.m.userptr = s.userptr;
    }
    buf.length = s.length;
    buf.flags |= V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC | V4L2_BUF_FLAG_TSTAMP_SRC_SOE;
    if (s.queued) buf.flags |= V4L2_BUF_FLAG_QUEUED;
    if (s.done) buf.flags |= V4L2_BUF_FLAG_DONE;
  }

  int HandleBuffer(unsigned long request, UMockdevIoctlData* data) {
    auto* buf = static_cast<v4l2_buffer*>(static_cast<void*>(data->data));
    // As vb2: the memory type must be the one the buffers were requested with.
    if (buf->type != V4L2_BUF_TYPE_VIDEO_CAPTURE || slots.empty() ||
        buf->memory != state.memory) {
      return EINVAL;
    }
    if (request == VIDIOC_QUERYBUF) {
      if (buf->index >= slots.size()) return EINVAL;
      Describe(static_cast<int>(buf->index), *buf);
      return 0;
    }
    if (request == VIDIOC_QBUF) {
      if (buf->index >= slots.size()) return EINVAL;
      Slot& s = slots[buf->index];
      if (s.queued || s.done) return EINVAL;
      if (state.memory == V4L2_MEMORY_USERPTR) {
        if (buf->m.userptr == 0 || buf->length < Format().sizeimage) return EINVAL;
        s.userptr = buf->m.userptr;
        s.length = buf->length;
      }
      s.result = {};
      s.queued = true;
      queue.push_back(static_cast<int>(buf->index));
      ++state.queued;
      Describe(static_cast<int>(buf->index), *buf);
      return 0;
    }
    // DQBUF: a filled buffer, else fill the oldest queued one if a frame is due.
    if (!state.streaming) return EINVAL;
    if (done.empty()) {
      if (pending <= 0 || queue.empty()) return EAGAIN;
      const int index = queue.front();
      queue.pop_front();
      Slot& s = slots[static_cast<std::size_t>(index)];
      s.queued = false;
      s.done = true;
      --state.queued;
      --pending;
      const v4l2_pix_format pix = Format();
      v4l2_buffer& r = s.result;
      r = {};
      r.bytesused = pix.sizeimage;
      r.field = V4L2_FIELD_NONE;
      r.sequence = next_sequence++;
      const std::int64_t ns = TimestampNs(r.sequence);
      r.timestamp.tv_sec = ns / 1000000000;
      r.timestamp.tv_usec = (ns % 1000000000) / 1000;
      done.push_back(index);
    }
    const int index = done.front();
    done.pop_front();
    Slot& s = slots[static_cast<std::size_t>(index)];
    s.done = false;
    Describe(index, *buf);
    buf->flags &= ~static_cast<std::uint32_t>(V4L2_BUF_FLAG_DONE);
    ++state.delivered;
    const v4l2_pix_format pix = Format();
    std::vector<std::uint8_t> pixels =
        Pattern(pix.pixelformat, static_cast<int>(pix.width), static_cast<int>(pix.height),
                static_cast<int>(pix.bytesperline), buf->sequence);
    if (config.grey_content && pix.pixelformat == V4l2Fourcc('G', 'R', 'E', 'Y')) {
      std::vector<std::uint8_t> grey;
      config.grey_content(buf->sequence, static_cast<int>(pix.width), static_cast<int>(pix.height), grey);
      grey.resize(static_cast<std::size_t>(pix.width) * pix.height);
      for (std::size_t y = 0; y < pix.height; ++y) {
        std::memcpy(pixels.data() + y * pix.bytesperline, grey.data() + y * pix.width, pix.width);
      }
    }
    if (state.memory == V4L2_MEMORY_MMAP) {
      // Into the backing file, which the client maps through the shim.
      if (s.offset + pixels.size() > backing_bytes) Fail("MMAP buffer outside the backing file");
      std::memcpy(backing + s.offset, pixels.data(), pixels.size());
      return 0;
    }
    // USERPTR: the pixels go straight into the client's buffer: resolve its pointer.
    GError* error = nullptr;
    UMockdevIoctlData* memory =
        umockdev_ioctl_data_resolve(data, offsetof(v4l2_buffer, m.userptr), pixels.size(), &error);
    if (memory == nullptr) {
      std::string what = error ? error->message : "null pointer";
      if (error) g_error_free(error);
      Fail("cannot resolve the client's buffer: " + what);
    }
    umockdev_ioctl_data_update(memory, 0, pixels.data(), static_cast<gint>(pixels.size()));
    g_object_unref(memory);
    return 0;
  }

  // Sizes the backing file to `bytes` and maps it here.
  bool MapBacking(std::size_t bytes) {
    if (::ftruncate(backing_fd, static_cast<off_t>(bytes)) != 0) return false;
    void* mapped = ::mmap(nullptr, bytes, PROT_READ | PROT_WRITE, MAP_SHARED, backing_fd, 0);
    if (mapped == MAP_FAILED) return false;
    backing = static_cast<std::uint8_t*>(mapped);
    backing_bytes = bytes;
    return true;
  }

  // Frees the MMAP buffers: clients that still map them get an empty file.
  void UnmapBacking() {
    if (backing != nullptr) ::munmap(backing, backing_bytes);
    backing = nullptr;
    backing_bytes = 0;
    if (backing_fd >= 0 && ::ftruncate(backing_fd, 0) != 0) {
      Fail("cannot truncate " + backing_path + ": " + std::strerror(errno));
    }
  }

  std::int64_t TimestampNs(std::uint32_t sequence) const {
    // 1000 s into the monotonic clock, one interval per frame.
    const std::int64_t num = std::max(1, state.interval_num);
    const std::int64_t den = std::max(1, state.interval_den);
    return 1000LL * 1000000000LL + static_cast<std::int64_t>(sequence) * num * 1000000000LL / den;
  }

  static gboolean OnIoctl(UMockdevIoctlBase*, UMockdevIoctlClient* client, gpointer self_ptr) {
    auto* self = static_cast<Impl*>(self_ptr);
    const unsigned long request = umockdev_ioctl_client_get_request(client);
    UMockdevIoctlData* arg = umockdev_ioctl_client_get_arg(client);
    const std::size_t size = _IOC_SIZE(request);
    UMockdevIoctlData* data = nullptr;
    if (size > 0 && (_IOC_DIR(request) != _IOC_NONE)) {
      GError* error = nullptr;
      data = umockdev_ioctl_data_resolve(arg, 0, size, &error);
      if (data == nullptr) {
        if (error) g_error_free(error);
        umockdev_ioctl_client_complete(client, -1, EFAULT);
        return TRUE;
      }
    }
    if (data == nullptr) {
      umockdev_ioctl_client_complete(client, -1, ENOTTY);
      return TRUE;
    }
    // Handle writes into data->data (and resolved children); complete() writes
    // back to the client whatever differs from what was loaded.
    const int e = self->Handle(request, data);
    umockdev_ioctl_client_complete(client, e == 0 ? 0 : -1, e);
    g_object_unref(data);
    return TRUE;
  }
};

EmulatedV4l2::EmulatedV4l2(EmulatedV4l2Config config) : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.config = std::move(config);
  if (m.config.formats.empty()) Fail("no formats configured");
  m.state.fourcc = m.config.formats.front();
  m.state.width_px = m.config.width_px;
  m.state.height_px = m.config.height_px;
  m.state.interval_num = 1;
  m.state.interval_den = m.config.frame_rate_hz;
  m.testbed = umockdev_testbed_new();
  const std::string name = m.config.devnode.substr(m.config.devnode.rfind('/') + 1);
  // MMAP: the backing file, announced to the shim as "<node>=<file>" before
  // any other thread runs (getenv in the shim's mmap races with setenv).
  const std::string root = root_dir();
  m.backing_path = root + "/mmap-" + name;
  m.backing_fd = ::open(m.backing_path.c_str(), O_RDWR | O_CREAT | O_TRUNC | O_CLOEXEC, 0600);
  if (m.backing_fd < 0) Fail("cannot create " + m.backing_path + ": " + std::strerror(errno));
  const char* before = std::getenv(kV4l2MmapShimEnv);
  m.had_shim_env = before != nullptr;
  m.shim_env_before = before ? before : "";
  const std::string entry = root + m.config.devnode + "=" + m.backing_path;
  const std::string value = m.shim_env_before.empty() ? entry : m.shim_env_before + ";" + entry;
  if (::setenv(kV4l2MmapShimEnv, value.c_str(), 1) != 0) Fail("setenv failed");

  m.handler = umockdev_ioctl_base_new();
  g_signal_connect(m.handler, "handle-ioctl", G_CALLBACK(&Impl::OnIoctl), &m);
  m.handler_thread.emplace();
  if (!m.handler_thread->AttachIoctl(m.testbed, m.config.devnode, m.handler)) {
    Fail("umockdev_testbed_attach_ioctl failed");
  }
  const std::string dev = "81:" + std::to_string(m.config.minor);
  // "N:" creates the node itself (add_device with DEVNAME only records it).
  const std::string record = "P: /devices/virtual/video4linux/" + name + "\nN: " +
                             m.config.devnode.substr(5) + "\nE: SUBSYSTEM=video4linux\nE: DEVNAME=" +
                             m.config.devnode + "\nE: MAJOR=81\nE: MINOR=" +
                             std::to_string(m.config.minor) + "\nA: dev=" + dev + "\nA: name=" +
                             m.config.card + "\nA: index=0\n";
  GError* add_error = nullptr;
  if (!umockdev_testbed_add_from_string(m.testbed, record.c_str(), &add_error)) {
    const std::string what = add_error ? add_error->message : "?";
    if (add_error) g_error_free(add_error);
    Fail("umockdev_testbed_add_from_string failed: " + what);
  }
  m.syspath = "/sys/devices/virtual/video4linux/" + name;
}

EmulatedV4l2::~EmulatedV4l2() {
  Impl& m = *impl_;
  m.handler_thread.reset();
  m.UnmapBacking();
  if (m.backing_fd >= 0) ::close(m.backing_fd);
  if (m.had_shim_env) {
    ::setenv(kV4l2MmapShimEnv, m.shim_env_before.c_str(), 1);
  } else {
    ::unsetenv(kV4l2MmapShimEnv);
  }
  // umockdev 0.17's preload maps the fd of every open() under /dev, even a
  // failed one (-1), and only unmaps it in close(fd); its table has 50 slots,
  // so a process that opens missing nodes (BadDevicePath under
  // --gtest_repeat) would abort with "fd_map_add(): overflow". close(-1)
  // unmaps one such entry (and is EBADF otherwise).
  for (int i = 0; i < 50; ++i) (void)::close(-1);
  g_object_unref(m.testbed);
  g_object_unref(m.handler);
}

void EmulatedV4l2::Produce(int n) {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  impl_->pending += n;
}

void EmulatedV4l2::Drop(int frames) {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  impl_->next_sequence += static_cast<std::uint32_t>(frames);
}

void EmulatedV4l2::Unplug() {
  {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    impl_->unplugged = true;
  }
  umockdev_testbed_uevent(impl_->testbed, impl_->syspath.c_str(), "remove");
}

void EmulatedV4l2::MarkReadable() {
  const int fd = umockdev_testbed_get_dev_fd(impl_->testbed, impl_->config.devnode.c_str());
  if (fd < 0) Fail("the node " + impl_->config.devnode + " is not a pty");
  const char byte = 0;
  if (::write(fd, &byte, 1) != 1) Fail(std::string("write to the pty: ") + std::strerror(errno));
}

std::vector<std::uint8_t> EmulatedV4l2::Pattern(std::uint32_t fourcc, int width_px, int height_px,
                                                int stride_bytes, std::uint32_t sequence) {
  std::vector<std::uint8_t> pixels(static_cast<std::size_t>(stride_bytes) *
                                   static_cast<std::size_t>(height_px));
  const int bytes = BytesPerPixel(fourcc);
  const std::uint32_t mask = Mask(fourcc);
  const bool bayer = IsBayer8(fourcc);
  const bool yuyv = fourcc == V4L2_PIX_FMT_YUYV;
  for (int y = 0; y < height_px; ++y) {
    std::uint8_t* row = pixels.data() + static_cast<std::size_t>(y) * stride_bytes;
    for (int x = 0; x < width_px; ++x) {
      const auto ux = static_cast<std::uint32_t>(x);
      const auto uy = static_cast<std::uint32_t>(y);
      std::uint32_t v = ux * 7u + uy * 131u + sequence * 1009u;
      if (bayer) v += ((uy & 1u) * 2u + (ux & 1u)) * 61u;  // the four sites of a cell differ
      v &= mask;
      if (yuyv) {
        // Y at even bytes; U (even x) and V (odd x) shared by a pixel pair.
        row[2 * x] = static_cast<std::uint8_t>(v);
        row[2 * x + 1] =
            static_cast<std::uint8_t>((ux / 2u) * 29u + uy * 17u + sequence * 5u + (ux & 1u) * 128u);
      } else if (bytes == 1) {
        row[x] = static_cast<std::uint8_t>(v);
      } else {
        row[2 * x] = static_cast<std::uint8_t>(v & 0xff);
        row[2 * x + 1] = static_cast<std::uint8_t>(v >> 8);
      }
    }
  }
  return pixels;
}

std::int64_t EmulatedV4l2::TimestampNs(std::uint32_t sequence) const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->TimestampNs(sequence);
}

std::string EmulatedV4l2::root_dir() const {
  gchar* root = umockdev_testbed_get_root_dir(impl_->testbed);
  std::string result = root;
  g_free(root);
  return result;
}

const std::string& EmulatedV4l2::devnode() const { return impl_->config.devnode; }

int EmulatedV4l2::BytesPerLine() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return static_cast<int>(impl_->Format().bytesperline);
}

EmulatedV4l2::State EmulatedV4l2::state() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->state;
}

}  // namespace mocap::testing
