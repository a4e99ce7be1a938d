#include "mocap/testing/umockdev_handler_thread.h"

#include <cstdio>
#include <future>

namespace mocap::testing {

UmockdevHandlerThread::UmockdevHandlerThread()
    : context_(g_main_context_new()), loop_(g_main_loop_new(context_, FALSE)) {
  std::promise<void> running;
  thread_ = std::thread([this, &running] {
    g_main_context_push_thread_default(context_);
    running.set_value();
    g_main_loop_run(loop_);
    g_main_context_pop_thread_default(context_);
  });
  running.get_future().get();
}

UmockdevHandlerThread::~UmockdevHandlerThread() {
  // Quit from inside the loop: a g_main_loop_quit before the thread reaches
  // g_main_loop_run would be lost and the join would hang.
  GSource* quit = g_idle_source_new();
  g_source_set_callback(
      quit,
      [](gpointer loop) -> gboolean {
        g_main_loop_quit(static_cast<GMainLoop*>(loop));
        return G_SOURCE_REMOVE;
      },
      loop_, nullptr);
  g_source_attach(quit, context_);
  g_source_unref(quit);
  thread_.join();
  g_main_loop_unref(loop_);
  g_main_context_unref(context_);
}

bool UmockdevHandlerThread::AttachIoctl(UMockdevTestbed* testbed, const std::string& devnode,
                                        UMockdevIoctlBase* handler) {
  struct Attach {
    UMockdevTestbed* testbed;
    const char* devnode;
    UMockdevIoctlBase* handler;
    std::promise<bool> done;
  } attach{testbed, devnode.c_str(), handler, {}};
  g_main_context_invoke(
      context_,
      [](gpointer p) -> gboolean {
        auto* a = static_cast<Attach*>(p);
        GError* error = nullptr;
        const bool ok = umockdev_testbed_attach_ioctl(a->testbed, a->devnode, a->handler, &error);
        if (error != nullptr) {
          std::fprintf(stderr, "umockdev_testbed_attach_ioctl %s: %s\n", a->devnode, error->message);
          g_error_free(error);
        }
        a->done.set_value(ok);
        return G_SOURCE_REMOVE;
      },
      &attach);
  return attach.done.get_future().get();
}

}  // namespace mocap::testing
