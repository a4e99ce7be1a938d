#include "mocap/capture/camera_discovery.h"

#include <fcntl.h>
#include <linux/videodev2.h>
#include <sys/ioctl.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <system_error>

#include "mocap/capture/internal/ps3eye_protocol.h"

namespace mocap::capture {
namespace {

namespace fs = std::filesystem;

// First line of a sysfs attribute, trailing whitespace removed; nullopt when
// the attribute is absent or unreadable.
std::optional<std::string> ReadAttribute(const fs::path& path) {
  std::ifstream in(path);
  if (!in) return std::nullopt;
  std::string line;
  std::getline(in, line);
  if (in.bad()) return std::nullopt;
  while (!line.empty() && (line.back() == '\n' || line.back() == '\r' || line.back() == ' ' ||
                           line.back() == '\t')) {
    line.pop_back();
  }
  return line;
}

// sysfs class and bus entries are relative symlinks into /sys/devices; resolve
// them lexically (no realpath: it must also work inside a umockdev testbed).
fs::path ResolveLink(const fs::path& path) {
  std::error_code error;
  if (!fs::is_symlink(path, error)) return path;
  const fs::path target = fs::read_symlink(path, error);
  if (error) return path;
  return target.is_absolute() ? target : (path.parent_path() / target).lexically_normal();
}

// Device name from uevent's DEVNAME (relative to /dev), else the entry name.
std::string DeviceNode(const fs::path& sys_dir, const std::string& entry,
                       const std::string& dev_root) {
  std::ifstream in(sys_dir / "uevent");
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("DEVNAME=", 0) == 0) {
      std::string name = line.substr(8);
      if (name.rfind("/dev/", 0) == 0) name = name.substr(5);
      if (!name.empty()) return dev_root + "/" + name;
    }
  }
  return dev_root + "/" + entry;
}

struct UsbParent {
  fs::path dir;           // the USB device (has busnum, devnum, idVendor)
  std::string interface;  // the interface dir just below it ("1-2.3:1.0"), may be empty
};

std::optional<UsbParent> FindUsbParent(const fs::path& device_dir, const fs::path& sysfs_root) {
  std::string below;
  for (fs::path dir = device_dir; dir.has_relative_path() && dir != sysfs_root;
       dir = dir.parent_path()) {
    std::error_code error;
    if (fs::exists(dir / "idVendor", error) && fs::exists(dir / "busnum", error) &&
        fs::exists(dir / "devnum", error)) {
      UsbParent parent{dir, {}};
      if (below.find(':') != std::string::npos) parent.interface = below;
      return parent;
    }
    below = dir.filename().string();
  }
  return std::nullopt;
}

enum class CaptureCheck { kCapture, kNotCapture, kUnknown };

// Asks the driver whether the node captures video (uvcvideo's metadata nodes
// do not); kUnknown when it cannot be opened or queried.
CaptureCheck QueryCapture(const std::string& node) {
  const int fd = ::open(node.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) return CaptureCheck::kUnknown;
  v4l2_capability cap{};
  int rc;
  do {
    rc = ::ioctl(fd, VIDIOC_QUERYCAP, &cap);
  } while (rc < 0 && errno == EINTR);
  ::close(fd);
  if (rc < 0) return CaptureCheck::kUnknown;
  const std::uint32_t caps =
      (cap.capabilities & V4L2_CAP_DEVICE_CAPS) ? cap.device_caps : cap.capabilities;
  return (caps & (V4L2_CAP_VIDEO_CAPTURE | V4L2_CAP_VIDEO_CAPTURE_MPLANE))
             ? CaptureCheck::kCapture
             : CaptureCheck::kNotCapture;
}

struct Candidate {
  DiscoveredCamera camera;
  std::string interface;  // for telling apart two capture nodes of one USB device
};

std::string Hex4(std::uint16_t value) {
  char text[8];
  std::snprintf(text, sizeof(text), "%04x", value);
  return text;
}

std::string Lower(std::string text) {
  std::transform(text.begin(), text.end(), text.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return text;
}

void DiscoverV4l2(const DiscoveryOptions& options, std::vector<Candidate>& out,
                  std::vector<std::string>& warnings) {
  const fs::path class_dir = fs::path(options.sysfs_root) / "class" / "video4linux";
  std::error_code error;
  if (!fs::is_directory(class_dir, error)) return;  // no V4L2 driver loaded
  std::vector<std::string> entries;
  for (fs::directory_iterator it(class_dir, error), end; !error && it != end; it.increment(error)) {
    const std::string entry = it->path().filename().string();
    if (entry.rfind("video", 0) == 0) entries.push_back(entry);
  }
  if (error) warnings.push_back("cannot list " + class_dir.string() + ": " + error.message());
  std::sort(entries.begin(), entries.end());
  for (const std::string& entry : entries) {
    const fs::path dir = ResolveLink(class_dir / entry);
    const auto name = ReadAttribute(dir / "name");
    if (!name) {
      warnings.push_back(entry + ": skipped, cannot read " + (dir / "name").string());
      continue;
    }
    const std::string node = DeviceNode(dir, entry, options.dev_root);
    const CaptureCheck check = options.query_devices ? QueryCapture(node) : CaptureCheck::kUnknown;
    if (check == CaptureCheck::kNotCapture) continue;
    if (check == CaptureCheck::kUnknown) {
      // Secondary nodes of one interface (metadata) have index 1, 2, ...
      const auto index = ReadAttribute(dir / "index");
      if (index && *index != "0") continue;
    }
    Candidate candidate;
    DiscoveredCamera& camera = candidate.camera;
    camera.kind = "v4l2";
    camera.device = node;
    camera.name = *name;
    if (const auto usb = FindUsbParent(dir, fs::path(options.sysfs_root))) {
      camera.bus_path = "usb-" + usb->dir.filename().string();
      camera.serial = ReadAttribute(usb->dir / "serial").value_or("");
      candidate.interface = usb->interface;
      camera.id =
          camera.serial.empty() ? "v4l2:path:" + camera.bus_path : "v4l2:serial:" + camera.serial;
    } else {
      camera.id = "v4l2:dev:" + entry;
      warnings.push_back(entry + ": not on USB; id " + camera.id +
                         " is the device node and may change when re-plugged");
    }
    out.push_back(std::move(candidate));
  }
}

void DiscoverPs3Eye(const DiscoveryOptions& options, std::vector<Candidate>& out,
                    std::vector<std::string>& warnings) {
  const fs::path bus_dir = fs::path(options.sysfs_root) / "bus" / "usb" / "devices";
  std::error_code error;
  if (!fs::is_directory(bus_dir, error)) return;  // no USB
  std::vector<std::string> entries;
  for (fs::directory_iterator it(bus_dir, error), end; !error && it != end; it.increment(error)) {
    const std::string entry = it->path().filename().string();
    // Interfaces ("1-2:1.0") and root hubs ("usb1") are not cameras.
    if (entry.find(':') == std::string::npos && entry.rfind("usb", 0) != 0) {
      entries.push_back(entry);
    }
  }
  if (error) warnings.push_back("cannot list " + bus_dir.string() + ": " + error.message());
  std::sort(entries.begin(), entries.end());
  for (const std::string& entry : entries) {
    const fs::path dir = ResolveLink(bus_dir / entry);
    const auto vendor = ReadAttribute(dir / "idVendor");
    const auto product = ReadAttribute(dir / "idProduct");
    if (!vendor || !product) continue;  // not a USB device of interest (or vanished)
    if (Lower(*vendor) != Hex4(ps3eye::kVendorId) || Lower(*product) != Hex4(ps3eye::kProductId)) {
      continue;
    }
    const auto busnum = ReadAttribute(dir / "busnum");
    const auto devnum = ReadAttribute(dir / "devnum");
    int bus = 0;
    int address = 0;
    if (!busnum || !devnum || std::sscanf(busnum->c_str(), "%d", &bus) != 1 ||
        std::sscanf(devnum->c_str(), "%d", &address) != 1) {
      warnings.push_back("USB " + entry + ": PS3 Eye skipped, cannot read busnum/devnum");
      continue;
    }
    char device[16];
    std::snprintf(device, sizeof(device), "%03d:%03d", bus, address);
    Candidate candidate;
    DiscoveredCamera& camera = candidate.camera;
    camera.kind = "ps3eye";
    camera.device = device;
    camera.name = ReadAttribute(dir / "product").value_or("PlayStation Eye");
    camera.bus_path = "usb-" + entry;
    camera.serial = ReadAttribute(dir / "serial").value_or("");
    camera.id = "ps3eye:path:" + camera.bus_path;
    out.push_back(std::move(candidate));
  }
}

// Serials are not always unique (cheap cameras share one): such cameras fall
// back to path ids; two capture interfaces of one device get the interface
// appended to the path.
void MakeIdsUnique(std::vector<Candidate>& candidates, std::vector<std::string>& warnings) {
  std::map<std::string, int> count;
  for (const Candidate& c : candidates) ++count[c.camera.id];
  for (Candidate& c : candidates) {
    DiscoveredCamera& camera = c.camera;
    if (count[camera.id] > 1 && camera.id.rfind("v4l2:serial:", 0) == 0) {
      warnings.push_back(camera.device + ": serial '" + camera.serial +
                         "' is shared with another camera; identified by USB port instead");
      camera.id = "v4l2:path:" + camera.bus_path;
    }
  }
  count.clear();
  for (const Candidate& c : candidates) ++count[c.camera.id];
  for (Candidate& c : candidates) {
    if (count[c.camera.id] > 1 && c.camera.id.rfind("v4l2:path:", 0) == 0 && !c.interface.empty()) {
      c.camera.bus_path = "usb-" + c.interface;
      c.camera.id = "v4l2:path:" + c.camera.bus_path;
    }
  }
}

}  // namespace

Result<DiscoveryResult> DiscoverCameras(const DiscoveryOptions& options) {
  std::error_code error;
  if (!fs::is_directory(options.sysfs_root, error)) {
    return NotFoundError("camera discovery: sysfs root " + options.sysfs_root +
                         " is not a directory");
  }
  DiscoveryResult result;
  std::vector<Candidate> candidates;
  DiscoverV4l2(options, candidates, result.warnings);
  DiscoverPs3Eye(options, candidates, result.warnings);
  MakeIdsUnique(candidates, result.warnings);
  std::sort(candidates.begin(), candidates.end(),
            [](const Candidate& a, const Candidate& b) { return a.camera.id < b.camera.id; });
  for (std::size_t i = 0; i < candidates.size(); ++i) {
    if (i > 0 && candidates[i].camera.id == candidates[i - 1].camera.id) {
      result.warnings.push_back(candidates[i].camera.device + ": skipped, same id " +
                                candidates[i].camera.id + " as " + candidates[i - 1].camera.device);
      continue;
    }
    result.cameras.push_back(std::move(candidates[i].camera));
  }
  return result;
}

}  // namespace mocap::capture
