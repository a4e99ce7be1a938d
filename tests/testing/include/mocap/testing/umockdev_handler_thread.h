// The thread umockdev ioctl handlers of the emulated devices run on: a GLib
// main loop on a context of its own, so a driver blocked in ioctl() on the
// test thread never waits for itself. Attaching a handler must happen on
// that thread (the handler's socket is served by its thread-default
// context), hence AttachIoctl.
#pragma once
#include <umockdev.h>

#include <string>
#include <thread>

namespace mocap::testing {

class UmockdevHandlerThread {
 public:
  UmockdevHandlerThread();   // starts the loop
  ~UmockdevHandlerThread();  // quits it from inside the loop and joins
  UmockdevHandlerThread(const UmockdevHandlerThread&) = delete;
  UmockdevHandlerThread& operator=(const UmockdevHandlerThread&) = delete;

  // umockdev_testbed_attach_ioctl for `devnode`, run on the loop's thread.
  // False (with the reason on stderr) when umockdev refuses.
  bool AttachIoctl(UMockdevTestbed* testbed, const std::string& devnode, UMockdevIoctlBase* handler);

 private:
  GMainContext* context_;
  GMainLoop* loop_;
  std::thread thread_;
};

}  // namespace mocap::testing
