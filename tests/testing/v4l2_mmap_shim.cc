// MMAP for emulated V4L2 nodes: see mocap/testing/v4l2_mmap_shim.h.
//
// mmap is called from everywhere (allocators, loaders, libraries' start-up),
// so this file allocates nothing, takes no lock on the common path and talks
// to the kernel through syscall() directly: no recursion into this shim or into
// umockdev's preload (which wraps stat, open and close).
#include "mocap/testing/v4l2_mmap_shim.h"

#include <fcntl.h>
#include <limits.h>
#include <pthread.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstddef>
#include <cstdlib>
#include <cstring>

namespace {

void* RealMmap(void* addr, std::size_t length, int prot, int flags, int fd, off_t offset) {
  // The raw syscall returns -1 (MAP_FAILED) with errno set on failure.
  return reinterpret_cast<void*>(syscall(SYS_mmap, addr, length, prot, flags, fd, offset));
}

int RealMunmap(void* addr, std::size_t length) {
  return static_cast<int>(syscall(SYS_munmap, addr, length));
}

bool StatPath(const char* path, struct stat* st) {
  return syscall(SYS_newfstatat, AT_FDCWD, path, st, 0) == 0;  // follows the pty symlink
}

bool StatFd(int fd, struct stat* st) { return syscall(SYS_fstat, fd, st) == 0; }

// The mappings this shim made, so munmap can count them away. Exact starts
// only: clients unmap each buffer whole.
struct Mapping {
  void* addr;
  std::size_t length;
};
constexpr int kMaxMappings = 256;
Mapping g_mappings[kMaxMappings];
std::atomic<int> g_live{0};
std::atomic<int> g_total{0};
pthread_mutex_t g_mutex = PTHREAD_MUTEX_INITIALIZER;

// When `fd` is one of the emulated nodes named in the environment, copies its
// backing file's path into `backing` and returns true.
bool FindBacking(int fd, char* backing, std::size_t backing_size) {
  const char* spec = std::getenv(mocap::testing::kV4l2MmapShimEnv);
  if (spec == nullptr || *spec == '\0') return false;
  struct stat fd_stat;
  if (!StatFd(fd, &fd_stat)) return false;
  char node[PATH_MAX];
  while (*spec != '\0') {
    const char* end = std::strchr(spec, ';');
    if (end == nullptr) end = spec + std::strlen(spec);
    const auto* eq = static_cast<const char*>(std::memchr(spec, '=', static_cast<std::size_t>(end - spec)));
    if (eq != nullptr) {
      const auto node_length = static_cast<std::size_t>(eq - spec);
      const auto backing_length = static_cast<std::size_t>(end - eq - 1);
      if (node_length < sizeof(node) && backing_length < backing_size) {
        std::memcpy(node, spec, node_length);
        node[node_length] = '\0';
        struct stat node_stat;
        if (StatPath(node, &node_stat) && node_stat.st_dev == fd_stat.st_dev &&
            node_stat.st_ino == fd_stat.st_ino) {
          std::memcpy(backing, eq + 1, backing_length);
          backing[backing_length] = '\0';
          return true;
        }
      }
    }
    spec = *end == '\0' ? end : end + 1;
  }
  return false;
}

void* Refuse(int error) {
  errno = error;
  return MAP_FAILED;
}

// What vb2 would check, for the emulator's layout: buffer i of a plane of
// `length` bytes lies at i * (length rounded up to whole pages), so a valid
// request is a shared mapping of a whole buffer at such an offset.
void* MapEmulated(const char* backing, void* addr, std::size_t length, int prot, int flags,
                  off_t offset) {
  if ((flags & MAP_TYPE) != MAP_SHARED) return Refuse(EINVAL);  // vb2 wants VM_SHARED
  const long page = sysconf(_SC_PAGESIZE);
  if (length == 0 || offset < 0 || page <= 0) return Refuse(EINVAL);
  const std::size_t stride = (length + static_cast<std::size_t>(page) - 1) /
                             static_cast<std::size_t>(page) * static_cast<std::size_t>(page);
  if (static_cast<std::size_t>(offset) % stride != 0) return Refuse(EINVAL);
  const int open_flags = ((prot & PROT_WRITE) ? O_RDWR : O_RDONLY) | O_CLOEXEC;
  const int fd = static_cast<int>(syscall(SYS_openat, AT_FDCWD, backing, open_flags));
  if (fd < 0) return Refuse(ENODEV);
  struct stat st;
  if (!StatFd(fd, &st) ||
      static_cast<std::size_t>(offset) + length > static_cast<std::size_t>(st.st_size)) {
    syscall(SYS_close, fd);
    return Refuse(EINVAL);  // no buffer there (or buffers already freed)
  }
  void* mapped = RealMmap(addr, length, prot, flags, fd, offset);
  const int error = errno;
  syscall(SYS_close, fd);  // the mapping keeps the file
  if (mapped == MAP_FAILED) return Refuse(error);
  pthread_mutex_lock(&g_mutex);
  const int live = g_live.load();
  if (live == kMaxMappings) {
    pthread_mutex_unlock(&g_mutex);
    RealMunmap(mapped, length);
    return Refuse(ENOMEM);
  }
  g_mappings[live] = Mapping{mapped, length};
  g_live.store(live + 1);
  g_total.fetch_add(1);
  pthread_mutex_unlock(&g_mutex);
  return mapped;
}

}  // namespace

extern "C" {

void* mmap(void* addr, std::size_t length, int prot, int flags, int fd, off_t offset) noexcept {
  if (fd >= 0 && (flags & MAP_ANONYMOUS) == 0) {
    char backing[PATH_MAX];
    if (FindBacking(fd, backing, sizeof(backing))) {
      return MapEmulated(backing, addr, length, prot, flags, offset);
    }
  }
  return RealMmap(addr, length, prot, flags, fd, offset);
}

void* mmap64(void* addr, std::size_t length, int prot, int flags, int fd, off64_t offset) noexcept {
  return mmap(addr, length, prot, flags, fd, static_cast<off_t>(offset));
}

int munmap(void* addr, std::size_t length) noexcept {
  const int result = RealMunmap(addr, length);
  if (result == 0 && g_live.load() > 0) {
    pthread_mutex_lock(&g_mutex);
    const int live = g_live.load();
    for (int i = 0; i < live; ++i) {
      if (g_mappings[i].addr == addr) {
        g_mappings[i] = g_mappings[live - 1];
        g_live.store(live - 1);
        break;
      }
    }
    pthread_mutex_unlock(&g_mutex);
  }
  return result;
}

int mocap_v4l2_mmap_shim_live_mappings(void) { return g_live.load(); }

int mocap_v4l2_mmap_shim_total_mappings(void) { return g_total.load(); }

}  // extern "C"
