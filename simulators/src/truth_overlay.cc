#include "mocap/simulators/truth_overlay.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace mocap::simulators {
namespace {

const cv::Scalar kGreen(80, 220, 80);
const cv::Scalar kRed(60, 60, 255);
constexpr int kShift = 4;  // sub-pixel drawing: coordinates in 1/16 px

int Fixed(double v) { return static_cast<int>(std::lround(v * (1 << kShift))); }

// --crop: the region around the markers and its magnification, so they can
// be seen; else the whole image at 1:1.
cv::Rect CropRegion(const std::vector<TruthImagePoint>& truth, const cv::Size& size, bool crop,
                    int* scale) {
  const cv::Rect whole(0, 0, size.width, size.height);
  *scale = 1;
  if (!crop || truth.empty()) return whole;
  double x0 = 1e18, y0 = 1e18, x1 = -1e18, y1 = -1e18;
  for (const TruthImagePoint& row : truth) {
    x0 = std::min(x0, row.centre_px.x());
    y0 = std::min(y0, row.centre_px.y());
    x1 = std::max(x1, row.centre_px.x());
    y1 = std::max(y1, row.centre_px.y());
  }
  constexpr int kMarginPx = 40;
  cv::Rect region =
      cv::Rect(cv::Point(static_cast<int>(x0) - kMarginPx, static_cast<int>(y0) - kMarginPx),
               cv::Point(static_cast<int>(x1) + kMarginPx, static_cast<int>(y1) + kMarginPx)) &
      whole;
  // At least as wide as high, so a tall performer is not a sliver.
  if (region.width < region.height) {
    const int grow = region.height - region.width;
    region.x -= grow / 2;
    region.width += grow;
    region &= whole;
  }
  *scale = std::clamp(960 / std::max(1, region.height), 1, 4);
  return region;
}

// Each true marker circled and named in green.
void DrawTruth(const std::vector<TruthImagePoint>& truth, const cv::Rect& region, int scale,
               cv::Mat& picture) {
  // Image pixel centre x sits at (x - region.x + 0.5) * scale - 0.5 in the
  // picture (OpenCV, like us, puts pixel centres at integer coordinates).
  auto to_picture = [&](double x, double y) {
    return cv::Point2d((x - region.x + 0.5) * scale - 0.5, (y - region.y + 0.5) * scale - 0.5);
  };
  for (const TruthImagePoint& row : truth) {
    const cv::Point2d at = to_picture(row.centre_px.x(), row.centre_px.y());
    cv::circle(picture, {Fixed(at.x), Fixed(at.y)}, Fixed((row.radius_px + 3.0) * scale), kGreen, 1,
               cv::LINE_AA, kShift);
    const double label_offset = (row.radius_px + 3.0) * scale + 2.0;
    cv::putText(picture, row.marker,
                {static_cast<int>(at.x + label_offset), static_cast<int>(at.y - label_offset)},
                cv::FONT_HERSHEY_SIMPLEX, 0.4, kGreen, 1, cv::LINE_AA);
  }
}

// The largest blob, magnified, with its true centre as a cross, beside
// the picture (not over it).
void AddInset(const cv::Mat& raw, const std::vector<TruthImagePoint>& truth, int zoom,
              cv::Mat& picture) {
  const TruthImagePoint& big = *std::max_element(
      truth.begin(), truth.end(),
      [](const TruthImagePoint& a, const TruthImagePoint& b) { return a.radius_px < b.radius_px; });
  const int half = std::max(6, static_cast<int>(std::ceil(big.radius_px * 2.0)));
  const cv::Rect window(static_cast<int>(std::lround(big.centre_px.x())) - half,
                        static_cast<int>(std::lround(big.centre_px.y())) - half, 2 * half + 1,
                        2 * half + 1);
  const cv::Rect inside = window & cv::Rect(0, 0, raw.cols, raw.rows);
  if (inside.area() <= 0) return;
  // Stretched to its own range: the blob's profile, not its brightness.
  cv::Mat crop;
  cv::normalize(raw(inside), crop, 0, 255, cv::NORM_MINMAX, CV_8U);
  cv::Mat magnified;
  cv::resize(crop, magnified, {}, zoom, zoom, cv::INTER_NEAREST);
  cv::Mat inset;
  cv::cvtColor(magnified, inset, cv::COLOR_GRAY2BGR);
  // Pixel centre (i, j) of the crop sits at zoom * (i + 0.5) in the inset.
  const double cx = (big.centre_px.x() - inside.x + 0.5) * zoom;
  const double cy = (big.centre_px.y() - inside.y + 0.5) * zoom;
  cv::line(inset, {Fixed(cx - 8), Fixed(cy)}, {Fixed(cx + 8), Fixed(cy)}, kRed, 1, cv::LINE_AA,
           kShift);
  cv::line(inset, {Fixed(cx), Fixed(cy - 8)}, {Fixed(cx), Fixed(cy + 8)}, kRed, 1, cv::LINE_AA,
           kShift);
  cv::putText(inset, big.marker + " x" + std::to_string(zoom), {4, 14}, cv::FONT_HERSHEY_SIMPLEX,
              0.45, kGreen, 1, cv::LINE_AA);
  cv::rectangle(inset, {0, 0}, {inset.cols - 1, inset.rows - 1}, kGreen, 1);
  cv::Mat canvas(std::max(picture.rows, inset.rows + 16), picture.cols + inset.cols + 16, CV_8UC3,
                 cv::Scalar(0, 0, 0));
  picture.copyTo(canvas(cv::Rect(0, 0, picture.cols, picture.rows)));
  inset.copyTo(canvas(cv::Rect(picture.cols + 8, 8, inset.cols, inset.rows)));
  picture = canvas;
}

Result<std::vector<std::uint8_t>> DrawAndEncode(const cv::Mat& raw, const std::string& camera,
                                                std::int64_t sequence,
                                                const std::vector<TruthImagePoint>& truth,
                                                const TruthOverlayOptions& options) {
  // Display: scale to 8 bits and brighten so the dark background and its
  // noise are visible.
  cv::Mat grey;
  const double to_8bit = raw.depth() == CV_16U ? 255.0 / 1023.0 : 1.0;
  raw.convertTo(grey, CV_8U, to_8bit * options.gain);
  int scale = 1;
  const cv::Rect region = CropRegion(truth, grey.size(), options.crop, &scale);
  cv::Mat scaled;
  cv::resize(grey(region), scaled, {}, scale, scale, cv::INTER_NEAREST);
  cv::Mat picture;
  cv::cvtColor(scaled, picture, cv::COLOR_GRAY2BGR);
  DrawTruth(truth, region, scale, picture);
  if (!truth.empty() && options.zoom > 1) AddInset(raw, truth, options.zoom, picture);
  cv::putText(picture,
              fmt::format("{} #{}: {} markers, truth in green{}", camera, sequence, truth.size(),
                          scale > 1 ? fmt::format(", x{}", scale) : ""),
              {6, picture.rows - 8}, cv::FONT_HERSHEY_SIMPLEX, 0.4, kGreen, 1, cv::LINE_AA);
  std::vector<std::uint8_t> png;
  if (!cv::imencode(".png", picture, png)) return IoError("cannot encode the PNG");
  return png;
}

}  // namespace

const capture::FrameIndexEntry* ChooseOverlayFrame(
    const std::vector<capture::FrameIndexEntry>& frames, const std::string& camera,
    std::int64_t sequence) {
  const capture::FrameIndexEntry* chosen = nullptr;
  for (const capture::FrameIndexEntry& entry : frames) {
    if (entry.camera.str() != camera || entry.image.empty()) continue;
    if (sequence >= 0 ? entry.sequence == sequence
                      : chosen == nullptr || entry.markers > chosen->markers) {
      chosen = &entry;
      if (sequence >= 0) break;
    }
  }
  return chosen;
}

Result<std::vector<TruthImagePoint>> ReadFrameTruth(const std::filesystem::path& take,
                                                    const std::string& camera,
                                                    std::int64_t sequence) {
  std::vector<TruthImagePoint> truth;
  const Status read = VisitTruthImagePoints(take, [&](const TruthImagePoint& point) {
    if (point.camera.str() == camera && point.sequence == sequence) truth.push_back(point);
  });
  if (!read.ok()) return read;
  return truth;
}

Result<std::vector<std::uint8_t>> DrawTruthOverlay(const std::filesystem::path& image,
                                                   const std::string& camera, std::int64_t sequence,
                                                   const std::vector<TruthImagePoint>& truth,
                                                   const TruthOverlayOptions& options) {
  try {
    const cv::Mat raw = cv::imread(image.string(), cv::IMREAD_UNCHANGED);
    if (raw.empty() || raw.channels() != 1) {
      return IoError("cannot read the grey image " + image.string());
    }
    return DrawAndEncode(raw, camera, sequence, truth, options);
  } catch (const cv::Exception& e) {
    return IoError(image.string() + ": " + e.what());
  }
}

}  // namespace mocap::simulators
