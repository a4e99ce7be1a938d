// An emulated V4L2 capture device for driver tests, built on umockdev: a
// testbed with a video4linux node whose ioctls are answered here, with the
// kernel's buffer-queue semantics, for MMAP and USERPTR streaming. umockdev
// cannot intercept mmap of the device fd, so MMAP buffers live in a backing
// file that clients map through the preload shim (v4l2_mmap_shim.h; the
// emulator announces the file in the shim's environment variable) and that the
// emulator writes each frame into. Frames are produced by count, not by wall time:
// Produce(n) makes n frames available; each fills the oldest queued buffer
// when the client calls DQBUF (EAGAIN when none is available). Timestamps come
// from a simulated clock (sequence * frame interval, monotonic, start of
// exposure).
//
// Poll readiness: the node is a umockdev pty, so poll() on it only reports
// what is written to the pty, not the emulated queue. Clients poll with a
// short slice and then try DQBUF (V4l2Options::poll_slice); MarkReadable
// makes the node permanently readable for clients that wait in select()
// before DQBUF (v4l2-ctl).
//
// The test binary must be linked with -Wl,--no-as-needed -lumockdev-preload
// (or run under umockdev-wrapper), and for MMAP clients with the shim
// (mocap_v4l2_mmap_shim) as well; one testbed per process.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace mocap::testing {

constexpr std::uint32_t V4l2Fourcc(char a, char b, char c, char d) {
  return static_cast<std::uint32_t>(static_cast<unsigned char>(a)) |
         (static_cast<std::uint32_t>(static_cast<unsigned char>(b)) << 8) |
         (static_cast<std::uint32_t>(static_cast<unsigned char>(c)) << 16) |
         (static_cast<std::uint32_t>(static_cast<unsigned char>(d)) << 24);
}

struct EmulatedV4l2Config {
  std::string devnode = "/dev/video0";
  int minor = 0;                     // the node's dev attribute is 81:<minor>
  std::string card = "Emulated IR camera";
  std::vector<std::uint32_t> formats = {V4l2Fourcc('G', 'R', 'E', 'Y'),
                                        V4l2Fourcc('Y', '1', '6', ' ')};
  int width_px = 640;                // the format in force until S_FMT
  int height_px = 480;
  int max_width_px = 1280;           // S_FMT clamps to this and rounds width down
  int max_height_px = 1024;          // to a multiple of width_step_px
  int width_step_px = 16;
  int row_alignment_bytes = 64;      // bytesperline is padded to this
  int frame_rate_hz = 60;            // default interval 1/rate; S_PARM clamps to max
  int max_frame_rate_hz = 120;
  bool has_exposure = true;          // exposure_auto + exposure_absolute controls
  bool has_gain = true;
  bool streaming_capability = true;  // V4L2_CAP_STREAMING advertised
  bool supports_mmap = true;         // REQBUFS accepts V4L2_MEMORY_MMAP
  bool supports_userptr = true;      // REQBUFS accepts V4L2_MEMORY_USERPTR
  // GREY frames' image (width * height bytes) instead of Pattern(), e.g.
  // markers for tests that go on to detections.
  std::function<void(std::uint32_t sequence, int width_px, int height_px, std::vector<std::uint8_t>& grey)>
      grey_content;
};

class EmulatedV4l2 {
 public:
  // Sets up the testbed and the node; aborts with a message if umockdev fails.
  explicit EmulatedV4l2(EmulatedV4l2Config config = {});
  ~EmulatedV4l2();
  EmulatedV4l2(const EmulatedV4l2&) = delete;
  EmulatedV4l2& operator=(const EmulatedV4l2&) = delete;

  // n more frames become available to DQBUF.
  void Produce(int n);
  // The next produced frame's sequence jumps by `frames` (frames the sensor
  // captured but the driver dropped).
  void Drop(int frames);
  // Unplug: a "remove" uevent, and every later ioctl answers ENODEV.
  void Unplug();
  // Makes poll()/select() on the node report readable from now on.
  void MarkReadable();

  // Pixel content of frame `sequence` as it lands in a buffer: row y, byte x
  // of the pattern (rows padded with zeros to `stride_bytes`). GREY, Y10, Y16
  // and the 8-bit Bayer formats (BA81, GBRG, GRBG, RGGB) hold a ramp of one
  // value per pixel (Bayer with an offset per site of the 2x2 cell); YUYV holds
  // that ramp as luma and a different one as chroma, so a converter that reads
  // the wrong bytes shows.
  static std::vector<std::uint8_t> Pattern(std::uint32_t fourcc, int width_px, int height_px,
                                           int stride_bytes, std::uint32_t sequence);
  // Simulated exposure start of frame `sequence`, in ns on CLOCK_MONOTONIC.
  std::int64_t TimestampNs(std::uint32_t sequence) const;

  std::string root_dir() const;  // the testbed (UMOCKDEV_DIR)
  const std::string& devnode() const;
  // Row pitch of the format in force (what G_FMT reports as bytesperline).
  int BytesPerLine() const;

  // What the client made of the device (thread-safe snapshots).
  struct State {
    bool streaming = false;
    int buffers = 0;             // REQBUFS count in force
    std::uint32_t memory = 0;    // V4L2_MEMORY_* of the last REQBUFS with buffers
    int frees = 0;               // REQBUFS(0) calls seen
    int queued = 0;              // buffers owned by the driver
    std::int64_t delivered = 0;  // frames returned by DQBUF
    std::uint32_t fourcc = 0;
    int width_px = 0;
    int height_px = 0;
    int interval_num = 0;        // time per frame numerator/denominator, s
    int interval_den = 0;
    int exposure_auto = -1;      // V4L2_EXPOSURE_* value
    int exposure_absolute = -1;  // 100 us units
    int gain = -1;
    int streamon_count = 0;
  };
  State state() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace mocap::testing
