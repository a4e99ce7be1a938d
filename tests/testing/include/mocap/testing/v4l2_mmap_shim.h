// A preload shim that gives emulated V4L2 nodes (tests/testing/emulated_v4l2.h)
// MMAP streaming. umockdev forwards a node's ioctls to the emulator but not
// mmap() of its fd (the fd is a pty), so this library interposes mmap/munmap:
// an mmap of an fd that is one of the emulated nodes maps the node's backing
// file at the same offset instead, and the emulator writes each frame into
// that file through its own shared mapping when the buffer is dequeued.
//
// The emulator announces its nodes in the environment variable
// kV4l2MmapShimEnv as "<node>=<backing file>" entries separated by ';', where
// <node> is the testbed's node (UMOCKDEV_DIR/dev/videoN, a symlink to the pty).
// An fd matches a node when both name the same inode. The offsets are those
// the emulator hands out in VIDIOC_QUERYBUF: buffer i of a plane of L bytes at
// i * (L rounded up to whole pages); as vb2 would, the shim refuses (EINVAL) a
// private mapping, an offset that is no buffer's, and a range past the buffers
// in force. Every other mmap goes straight to the kernel.
//
// Use: link the test binary with -Wl,--no-as-needed mocap_v4l2_mmap_shim (as
// umockdev-preload), or LD_PRELOAD the library into a client process (with
// libumockdev-preload.so.0) such as `v4l2-ctl --stream-mmap`.
#pragma once

extern "C" {
// Mappings of emulated nodes made in this process and not yet unmapped.
int mocap_v4l2_mmap_shim_live_mappings(void);
// Mappings of emulated nodes made in this process since it started.
int mocap_v4l2_mmap_shim_total_mappings(void);
}

namespace mocap::testing {
inline constexpr char kV4l2MmapShimEnv[] = "MOCAP_V4L2_MMAP";
}  // namespace mocap::testing
