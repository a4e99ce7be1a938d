#include "overlay_command.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "cli_args.h"
#include "cli_output.h"
#include "mocap/capture/frame_files.h"
#include "mocap/core/file_io.h"
#include "mocap/core/status.h"
#include "mocap/simulators/take_reader.h"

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
  const capture::FrameIndexEntry* chosen = nullptr;
  for (const capture::FrameIndexEntry& entry : *frames) {
    if (entry.camera.str() != args.camera || entry.image.empty()) continue;
    if (args.sequence >= 0 ? entry.sequence == args.sequence
                           : chosen == nullptr || entry.markers > chosen->markers) {
      chosen = &entry;
      if (args.sequence >= 0) break;
    }
  }
  if (chosen == nullptr) {
    return fail(NotFoundError(
        fmt::format("{}: no image for camera '{}'{} (a take made with --no-frames has none)",
                    (take / "frames.csv").string(), args.camera,
                    args.sequence >= 0 ? fmt::format(" sequence {}", args.sequence) : "")));
  }
  const long long sequence = chosen->sequence;
  const std::string image_name = chosen->image;
  std::vector<simulators::TruthImagePoint> truth;
  if (Status s = simulators::VisitTruthImagePoints(take,
                                                   [&](const simulators::TruthImagePoint& point) {
                                                     if (point.camera.str() == args.camera &&
                                                         point.sequence == sequence) {
                                                       truth.push_back(point);
                                                     }
                                                   });
      !s.ok()) {
    return fail(s);
  }

  cv::Mat raw;
  try {
    raw = cv::imread((take / image_name).string(), cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {
    return fail(IoError((take / image_name).string() + ": " + e.what()));
  }
  if (raw.empty() || raw.channels() != 1) {
    return fail(IoError("cannot read the grey image " + (take / image_name).string()));
  }
  // Display: scale to 8 bits and brighten so the dark background and its
  // noise are visible; the truth in green, a zoomed inset of one marker.
  cv::Mat grey;
  const double to_8bit = raw.depth() == CV_16U ? 255.0 / 1023.0 : 1.0;
  raw.convertTo(grey, CV_8U, to_8bit * args.gain);
  // --crop: the region around the markers, magnified, so they can be seen.
  cv::Rect region(0, 0, grey.cols, grey.rows);
  int scale = 1;
  if (args.crop && !truth.empty()) {
    double x0 = 1e18, y0 = 1e18, x1 = -1e18, y1 = -1e18;
    for (const simulators::TruthImagePoint& row : truth) {
      x0 = std::min(x0, row.centre_px.x());
      y0 = std::min(y0, row.centre_px.y());
      x1 = std::max(x1, row.centre_px.x());
      y1 = std::max(y1, row.centre_px.y());
    }
    constexpr int kMarginPx = 40;
    region =
        cv::Rect(cv::Point(static_cast<int>(x0) - kMarginPx, static_cast<int>(y0) - kMarginPx),
                 cv::Point(static_cast<int>(x1) + kMarginPx, static_cast<int>(y1) + kMarginPx)) &
        cv::Rect(0, 0, grey.cols, grey.rows);
    // At least as wide as high, so a tall performer is not a sliver.
    if (region.width < region.height) {
      const int grow = region.height - region.width;
      region.x -= grow / 2;
      region.width += grow;
      region &= cv::Rect(0, 0, grey.cols, grey.rows);
    }
    scale = std::clamp(960 / std::max(1, region.height), 1, 4);
  }
  cv::Mat scaled;
  cv::resize(grey(region), scaled, {}, scale, scale, cv::INTER_NEAREST);
  cv::Mat picture;
  cv::cvtColor(scaled, picture, cv::COLOR_GRAY2BGR);
  const cv::Scalar green(80, 220, 80);
  constexpr int kShift = 4;  // sub-pixel drawing: coordinates in 1/16 px
  auto fixed = [](double v) { return static_cast<int>(std::lround(v * (1 << kShift))); };
  // Image pixel centre x sits at (x - region.x + 0.5) * scale - 0.5 in the
  // picture (OpenCV, like us, puts pixel centres at integer coordinates).
  auto to_picture = [&](double x, double y) {
    return cv::Point2d((x - region.x + 0.5) * scale - 0.5, (y - region.y + 0.5) * scale - 0.5);
  };
  for (const simulators::TruthImagePoint& row : truth) {
    const cv::Point2d at = to_picture(row.centre_px.x(), row.centre_px.y());
    cv::circle(picture, {fixed(at.x), fixed(at.y)}, fixed((row.radius_px + 3.0) * scale), green, 1,
               cv::LINE_AA, kShift);
    const double label_offset = (row.radius_px + 3.0) * scale + 2.0;
    cv::putText(picture, row.marker,
                {static_cast<int>(at.x + label_offset), static_cast<int>(at.y - label_offset)},
                cv::FONT_HERSHEY_SIMPLEX, 0.4, green, 1, cv::LINE_AA);
  }
  if (!truth.empty() && args.zoom > 1) {
    // The largest blob, magnified, with its true centre as a cross.
    const simulators::TruthImagePoint& big = *std::max_element(
        truth.begin(), truth.end(),
        [](const simulators::TruthImagePoint& a, const simulators::TruthImagePoint& b) {
          return a.radius_px < b.radius_px;
        });
    const int half = std::max(6, static_cast<int>(std::ceil(big.radius_px * 2.0)));
    const cv::Rect window(static_cast<int>(std::lround(big.centre_px.x())) - half,
                          static_cast<int>(std::lround(big.centre_px.y())) - half, 2 * half + 1,
                          2 * half + 1);
    const cv::Rect inside = window & cv::Rect(0, 0, grey.cols, grey.rows);
    if (inside.area() > 0) {
      // Stretched to its own range: the blob's profile, not its brightness.
      cv::Mat crop;
      cv::normalize(raw(inside), crop, 0, 255, cv::NORM_MINMAX, CV_8U);
      cv::Mat magnified;
      cv::resize(crop, magnified, {}, args.zoom, args.zoom, cv::INTER_NEAREST);
      cv::Mat inset;
      cv::cvtColor(magnified, inset, cv::COLOR_GRAY2BGR);
      // Pixel centre (i, j) of the crop sits at zoom * (i + 0.5) in the inset.
      const double cx = (big.centre_px.x() - inside.x + 0.5) * args.zoom;
      const double cy = (big.centre_px.y() - inside.y + 0.5) * args.zoom;
      const cv::Scalar red(60, 60, 255);
      cv::line(inset, {fixed(cx - 8), fixed(cy)}, {fixed(cx + 8), fixed(cy)}, red, 1, cv::LINE_AA,
               kShift);
      cv::line(inset, {fixed(cx), fixed(cy - 8)}, {fixed(cx), fixed(cy + 8)}, red, 1, cv::LINE_AA,
               kShift);
      cv::putText(inset, big.marker + " x" + std::to_string(args.zoom), {4, 14},
                  cv::FONT_HERSHEY_SIMPLEX, 0.45, green, 1, cv::LINE_AA);
      cv::rectangle(inset, {0, 0}, {inset.cols - 1, inset.rows - 1}, green, 1);
      // Beside the picture, not over it.
      cv::Mat canvas(std::max(picture.rows, inset.rows + 16), picture.cols + inset.cols + 16,
                     CV_8UC3, cv::Scalar(0, 0, 0));
      picture.copyTo(canvas(cv::Rect(0, 0, picture.cols, picture.rows)));
      inset.copyTo(canvas(cv::Rect(picture.cols + 8, 8, inset.cols, inset.rows)));
      picture = canvas;
    }
  }
  cv::putText(picture,
              fmt::format("{} #{}: {} markers, truth in green{}", args.camera, sequence,
                          truth.size(), scale > 1 ? fmt::format(", x{}", scale) : ""),
              {6, picture.rows - 8}, cv::FONT_HERSHEY_SIMPLEX, 0.4, green, 1, cv::LINE_AA);
  try {
    std::vector<std::uint8_t> png;
    if (!cv::imencode(".png", picture, png))
      return fail(IoError(args.out + ": cannot encode the PNG"));
    const Status written = WriteFileAtomically(
        args.out, std::string_view(reinterpret_cast<const char*>(png.data()), png.size()));
    if (!written.ok()) return fail(written);
  } catch (const cv::Exception& e) {
    return fail(IoError("cannot write " + args.out + ": " + e.what()));
  }
  std::cout << fmt::format("wrote {}: camera {} sequence {}, {} markers\n", args.out, args.camera,
                           sequence, truth.size());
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
