#include "overlay_command.h"

#include <fmt/format.h>

#include <cstdint>
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>
#include <string_view>

#include "cli_args.h"
#include "cli_output.h"
#include "mocap/capture/frame_files.h"
#include "mocap/core/file_io.h"
#include "mocap/core/status.h"
#include "mocap/simulators/truth_overlay.h"

namespace mocap::apps {
namespace {

namespace fs = std::filesystem;

struct OverlayArgs {
  std::string take;
  std::string camera = "sim-0";
  long long sequence = -1;  // -1: the frame of this camera with the most markers
  std::string out;
  double gain = 4.0;
  int zoom = 8;
  bool crop = false;
};

int RunOverlay(const OverlayArgs& args) {
  const auto fail = [](const Status& status) { return Fail("mocap overlay", status); };
  const fs::path take(args.take);
  if (Status s = CheckOutputPath(args.out, {.extensions = {".png"}, .input_folders = {take}}, "-o");
      !s.ok()) {
    return fail(s);
  }
  auto frames = capture::ReadFrameIndex(take);
  if (!frames.ok()) return fail(frames.status());
  // The frame asked for, else this camera's frame with the most markers.
  const capture::FrameIndexEntry* chosen =
      simulators::ChooseOverlayFrame(*frames, args.camera, args.sequence);
  if (chosen == nullptr) {
    return fail(NotFoundError(
        fmt::format("{}: no image for camera '{}'{} (a take made with --no-frames has none)",
                    (take / "frames.csv").string(), args.camera,
                    args.sequence >= 0 ? fmt::format(" sequence {}", args.sequence) : "")));
  }
  const std::int64_t sequence = chosen->sequence;
  auto truth = simulators::ReadFrameTruth(take, args.camera, sequence);
  if (!truth.ok()) return fail(truth.status());
  auto png =
      simulators::DrawTruthOverlay(take / chosen->image, args.camera, sequence, *truth,
                                   {.gain = args.gain, .zoom = args.zoom, .crop = args.crop});
  if (!png.ok()) return fail(png.status());
  const Status written = WriteFileAtomically(
      args.out, std::string_view(reinterpret_cast<const char*>(png->data()), png->size()));
  if (!written.ok()) return fail(written);
  std::cout << fmt::format("wrote {}: camera {} sequence {}, {} markers\n", args.out, args.camera,
                           sequence, truth->size());
  return 0;
}

}  // namespace

void AddOverlayCommand(CLI::App& app, int* exit_code) {
  auto args = std::make_shared<OverlayArgs>();
  CLI::App* cmd = app.add_subcommand(
      "overlay", "Draw a simulated take's 2-D truth over one of its frames (PNG), for looking at");
  cmd->add_option("take", args->take, "take folder written by mocap simulate")
      ->required()
      ->check(InputFolder());
  cmd->add_option("--camera", args->camera, "camera id")->capture_default_str();
  cmd->add_option("--sequence", args->sequence,
                  "frame sequence number (default: the frame with the most markers)");
  cmd->add_option("-o,--out", args->out, "PNG to write")->required();
  cmd->add_option("--gain", args->gain, "display brightness factor")
      ->check(CLI::Range(0.1, 100.0))
      ->capture_default_str();
  cmd->add_option("--zoom", args->zoom, "magnification of the inset (1 = no inset)")
      ->check(CLI::Range(1, 32))
      ->capture_default_str();
  cmd->add_flag("--crop", args->crop, "show only the region around the markers, magnified");
  cmd->callback([args, exit_code] { *exit_code = RunOverlay(*args); });
}

}  // namespace mocap::apps
