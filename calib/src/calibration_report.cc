#include "mocap/calib/calibration_report.h"

#include <fmt/format.h>
#include <fmt/printf.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <set>
#include <string_view>
#include <system_error>
#include <vector>

#include "mocap/core/file_io.h"
#include "mocap/core/json_text.h"

namespace mocap::calib {
namespace {

// The coverage grid of CameraCalibrationQuality::coverage_fraction.
constexpr int kCoverageGrid = 8;
constexpr int kMinCoverageWidthPx = 32;
constexpr int kCaptionHeightPx = 18;

// Colours, OpenCV's B, G, R order.
const cv::Scalar kBackground(28, 28, 28);
const cv::Scalar kEmptyCell(30, 30, 95);  // dim red: no inlier in this cell
const cv::Scalar kGridLine(80, 80, 80);
const cv::Scalar kInlier(0, 210, 0);
const cv::Scalar kOutlier(0, 0, 255);
const cv::Scalar kUnused(140, 140, 140);  // not used by the solve (not judged)
const cv::Scalar kCaption(255, 255, 255);

// The grade scale of GradeCalibration: the worse of the mean ray error and
// (with a wand) the wand-length standard deviation, millimetres.
struct GradeStep {
  CalibrationGrade grade;
  double below_mm;
};
constexpr GradeStep kGradeScale[] = {
    {CalibrationGrade::kExceptional, 0.3}, {CalibrationGrade::kExcellent, 0.6},
    {CalibrationGrade::kGreat, 1.0},       {CalibrationGrade::kGood, 1.5},
    {CalibrationGrade::kFair, 3.0},        {CalibrationGrade::kPoor, 0.0}};

std::string Fixed(double value, int digits) {
  if (!std::isfinite(value)) return "n/a";
  return fmt::sprintf("%.*f", digits, value);
}

// Markdown table cells: a '|' would end the cell, a newline the row.
std::string Cell(std::string_view text) {
  std::string out;
  for (const char c : text) {
    if (c == '|') {
      out += "\\|";
    } else if (c == '\n' || c == '\r') {
      out += ' ';
    } else {
      out += c;
    }
  }
  return out;
}

std::string GradeMeaning(CalibrationGrade grade) {
  if (grade == CalibrationGrade::kUngraded) return "not graded";
  double previous_mm = 0.0;
  for (const GradeStep& step : kGradeScale) {
    if (grade == step.grade) {
      if (step.below_mm == 0.0) {
        return fmt::sprintf(
            "the mean ray error or the wand-length standard deviation is %.1f mm or more",
            previous_mm);
      }
      return fmt::sprintf(
          "the mean ray error (and, with a wand, the wand-length standard deviation) is under "
          "%.1f mm",
          step.below_mm);
    }
    previous_mm = step.below_mm;
  }
  return "not graded";
}

std::string GradeScaleText() {
  std::string text;
  for (const GradeStep& step : kGradeScale) {
    if (!text.empty()) text += ", ";
    text += CalibrationGradeName(step.grade);
    text +=
        step.below_mm > 0.0 ? fmt::sprintf(" < %.1f mm", step.below_mm) : std::string(" otherwise");
  }
  return text;
}

// Anything but [A-Za-z0-9._-] becomes '_' (camera ids are bus paths, serials).
std::string SafeFileName(std::string_view id) {
  std::string out;
  for (const char c : id) {
    const bool safe = (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') ||
                      c == '.' || c == '_' || c == '-';
    out += safe ? c : '_';
  }
  if (out.empty() || out == "." || out == "..") out = "camera";
  return out;
}

Status CheckCamera(const RigCalibrationResult& result, int camera, std::size_t observation_count) {
  if (camera < 0 || static_cast<std::size_t>(camera) >= result.rig.cameras.size() ||
      static_cast<std::size_t>(camera) >= result.cameras.size()) {
    return InvalidArgumentError(
        fmt::sprintf("coverage image: camera index %d is not one of the result's %zu cameras",
                     camera, result.cameras.size()));
  }
  if (result.outlier.size() != observation_count) {
    return InvalidArgumentError(
        fmt::sprintf("coverage image: %zu observations given, but the result flags %zu: pass the "
                     "observations it was solved from",
                     observation_count, result.outlier.size()));
  }
  return Status::Ok();
}

}  // namespace

nlohmann::json CalibrationReportJson(const RigCalibrationResult& result) {
  nlohmann::json j;
  j["rms_reprojection_px"] = result.rms_reprojection_px;
  j["mean_ray_error_mm"] = result.mean_ray_error_mm;
  if (result.wand_length_nominal_mm || result.wand_length_mean_mm || result.wand_length_std_mm) {
    nlohmann::json wand = nlohmann::json::object();
    if (result.wand_length_nominal_mm) wand["nominal_mm"] = *result.wand_length_nominal_mm;
    if (result.wand_length_mean_mm) wand["mean_mm"] = *result.wand_length_mean_mm;
    if (result.wand_length_std_mm) wand["std_mm"] = *result.wand_length_std_mm;
    j["wand_length"] = std::move(wand);
  }
  j["grade"] = std::string(CalibrationGradeName(result.grade));
  j["frames_used"] = result.frames_used;
  j["rounds"] = result.rounds;
  j["iterations"] = result.iterations;
  j["solve_seconds"] = result.solve_seconds;
  j["metric"] = result.metric;
  j["warnings"] = result.warnings;
  nlohmann::json cameras = nlohmann::json::array();
  for (const CameraCalibrationQuality& q : result.cameras) {
    cameras.push_back({{"id", q.id.str()},
                       {"frames", q.frames},
                       {"observations", q.observations},
                       {"inliers", q.inliers},
                       {"outliers", q.outliers},
                       {"rms_reprojection_px", q.rms_reprojection_px},
                       {"coverage_fraction", q.coverage_fraction}});
  }
  j["cameras"] = std::move(cameras);
  return j;
}

std::string CalibrationReportMarkdown(const RigCalibrationResult& result,
                                      std::span<const std::string> coverage_images) {
  // Lengths of a rig without metric scale are in its arbitrary units.
  const std::string length_unit = result.metric ? "mm" : "units (no metric scale)";
  std::string md = "# Rig calibration report\n\n";
  md += "**Grade: " + std::string(CalibrationGradeName(result.grade)) +
        "**: " + GradeMeaning(result.grade) + ".\n\n";
  md +=
      "Grade scale (the worse of the mean ray error and, with a wand, the wand-length standard "
      "deviation): " +
      GradeScaleText() + ".\n\n";

  md += "## Summary\n\n| figure | value |\n|---|---|\n";
  md += "| RMS reprojection error | " + Fixed(result.rms_reprojection_px, 3) + " px |\n";
  md += "| Mean ray error | " + Fixed(result.mean_ray_error_mm, 3) + " " + length_unit + " |\n";
  if (result.wand_length_mean_mm) {
    std::string wand = Fixed(*result.wand_length_mean_mm, 2) + " " + length_unit;
    if (result.wand_length_std_mm) wand += ", std " + Fixed(*result.wand_length_std_mm, 3);
    if (result.wand_length_nominal_mm) {
      wand += " (nominal " + Fixed(*result.wand_length_nominal_mm, 2) + ")";
    }
    md += "| Wand length | " + wand + " |\n";
  }
  md += "| Frames used | " + std::to_string(result.frames_used) + " |\n";
  md += "| Rounds | " + std::to_string(result.rounds) + " |\n";
  md += "| Iterations | " + std::to_string(result.iterations) + " |\n";
  md += "| Solve time | " + Fixed(result.solve_seconds, 2) + " s |\n";
  md += std::string("| Metric scale | ") +
        (result.metric ? "yes" : "no: set it with the floor step (L-frame)") + " |\n\n";

  md += "## Cameras\n\n";
  md += "| camera | frames | observations | inliers | outliers | RMS (px) | coverage |\n";
  md += "|---|---:|---:|---:|---:|---:|---:|\n";
  for (const CameraCalibrationQuality& q : result.cameras) {
    md += "| " + Cell(q.id.str()) + " | " + std::to_string(q.frames) + " | " +
          std::to_string(q.observations) + " | " + std::to_string(q.inliers) + " | " +
          std::to_string(q.outliers) + " | " + Fixed(q.rms_reprojection_px, 3) + " | " +
          Fixed(100.0 * q.coverage_fraction, 0) + "% |\n";
  }
  md += "\n";

  if (!result.warnings.empty()) {
    md += "## Warnings\n\n";
    for (const std::string& w : result.warnings) md += "- " + w + "\n";
    md += "\n";
  }

  const std::size_t images = std::min(coverage_images.size(), result.cameras.size());
  if (images > 0) {
    md += "## Coverage\n\n";
    md +=
        "Where in each image the prop was seen: inliers green, outliers red; grid cells "
        "without an inlier are shaded red.\n\n";
    for (std::size_t i = 0; i < images; ++i) {
      std::string alt = result.cameras[i].id.str();
      std::replace(alt.begin(), alt.end(), ']', ')');
      std::replace(alt.begin(), alt.end(), '[', '(');
      md += "![camera " + alt + "](" + coverage_images[i] + ")\n\n";
    }
  }
  return md;
}

namespace {

// How an observation is drawn: outliers as flagged; inliers those the solve
// judged (finite residual) and kept.
enum class DotKind { kInlierDot, kOutlierDot, kUnusedDot };

struct CoverageDots {
  std::vector<std::pair<Eigen::Vector2d, DotKind>> dots;
  std::set<int> occupied;  // grid cells (cy * kCoverageGrid + cx) holding an inlier
};

CoverageDots ClassifyDots(const RigCalibrationResult& result, int camera,
                          std::span<const MarkerObservation> observations,
                          const CameraModel& model) {
  const bool have_residuals = result.residual_px.size() == observations.size();
  CoverageDots out;
  for (std::size_t i = 0; i < observations.size(); ++i) {
    const MarkerObservation& o = observations[i];
    if (o.camera != camera || !o.pixel_px.allFinite()) continue;
    DotKind kind = DotKind::kInlierDot;
    if (result.outlier[i]) {
      kind = DotKind::kOutlierDot;
    } else if (have_residuals && !result.residual_px[i].allFinite()) {
      kind = DotKind::kUnusedDot;
    }
    out.dots.emplace_back(o.pixel_px, kind);
    if (kind == DotKind::kInlierDot) {
      // Clamped while a double: casting one beyond int's range is undefined.
      const int cx = static_cast<int>(
          std::clamp(std::floor((o.pixel_px.x() + 0.5) * kCoverageGrid / model.width_px()), 0.0,
                     kCoverageGrid - 1.0));
      const int cy = static_cast<int>(
          std::clamp(std::floor((o.pixel_px.y() + 0.5) * kCoverageGrid / model.height_px()), 0.0,
                     kCoverageGrid - 1.0));
      out.occupied.insert(cy * kCoverageGrid + cx);
    }
  }
  return out;
}

// Empty cells shaded, grid lines and the frame.
void DrawCoverageGrid(cv::Mat& image, const std::set<int>& occupied) {
  const int width = image.cols;
  const int height = image.rows;
  const auto cell_edge = [](int k, int size) {
    return static_cast<int>(std::lround(static_cast<double>(k) * size / kCoverageGrid));
  };
  for (int cy = 0; cy < kCoverageGrid; ++cy) {
    for (int cx = 0; cx < kCoverageGrid; ++cx) {
      if (occupied.count(cy * kCoverageGrid + cx)) continue;
      const cv::Point top_left(cell_edge(cx, width), cell_edge(cy, height));
      const cv::Point bottom_right(cell_edge(cx + 1, width) - 1, cell_edge(cy + 1, height) - 1);
      cv::rectangle(image, top_left, bottom_right, kEmptyCell, cv::FILLED);
    }
  }
  for (int k = 1; k < kCoverageGrid; ++k) {
    cv::line(image, {cell_edge(k, width), 0}, {cell_edge(k, width), height - 1}, kGridLine);
    cv::line(image, {0, cell_edge(k, height)}, {width - 1, cell_edge(k, height)}, kGridLine);
  }
  cv::rectangle(image, cv::Point(0, 0), cv::Point(width - 1, height - 1), kGridLine);
}

// Pixel centres map to pixel centres: u = (x + 0.5) s - 0.5. Outliers last,
// so they stay visible among many inliers.
void DrawDots(cv::Mat& image, const CoverageDots& dots, double scale) {
  const int width = image.cols;
  const int height = image.rows;
  for (const DotKind pass : {DotKind::kUnusedDot, DotKind::kInlierDot, DotKind::kOutlierDot}) {
    for (const auto& [pixel, kind] : dots.dots) {
      if (kind != pass) continue;
      const double u = (pixel.x() + 0.5) * scale - 0.5;
      const double v = (pixel.y() + 0.5) * scale - 0.5;
      if (!(u > -3.0 && u < width + 3.0 && v > -3.0 && v < height + 3.0))
        continue;  // not in the picture
      const cv::Point at(static_cast<int>(std::lround(u)), static_cast<int>(std::lround(v)));
      const cv::Scalar colour = kind == DotKind::kInlierDot    ? kInlier
                                : kind == DotKind::kOutlierDot ? kOutlier
                                                               : kUnused;
      cv::circle(image, at, kind == DotKind::kOutlierDot ? 2 : 1, colour, cv::FILLED, cv::LINE_8);
    }
  }
}

// Caption on a darkened band along the top.
void DrawCaption(cv::Mat& image, const CameraCalibrationQuality& quality) {
  const int band = std::min(image.rows, kCaptionHeightPx);
  cv::Mat top = image(cv::Rect(0, 0, image.cols, band));
  top.convertTo(top, -1, 0.35);
  const std::string caption = fmt::sprintf(
      "%s: %lld inliers, RMS %s px, coverage %.0f%%", quality.id.str().c_str(),
      static_cast<long long>(quality.inliers), Fixed(quality.rms_reprojection_px, 2).c_str(),
      100.0 * quality.coverage_fraction);
  cv::putText(image, caption, cv::Point(4, band - 5), cv::FONT_HERSHEY_SIMPLEX, 0.42, kCaption, 1,
              cv::LINE_AA);
}

}  // namespace

Result<CoverageImage> RenderCoverageImage(const RigCalibrationResult& result, int camera,
                                          std::span<const MarkerObservation> observations,
                                          int max_width_px) {
  MOCAP_RETURN_IF_ERROR(CheckCamera(result, camera, observations.size()));
  if (max_width_px < kMinCoverageWidthPx) {
    return InvalidArgumentError(
        fmt::sprintf("coverage image: max_width_px must be at least %d, got %d",
                     kMinCoverageWidthPx, max_width_px));
  }
  const CameraModel& model = result.rig.cameras[static_cast<std::size_t>(camera)].model;
  const CameraCalibrationQuality& quality = result.cameras[static_cast<std::size_t>(camera)];
  if (model.width_px() <= 0 || model.height_px() <= 0) {
    return InvalidArgumentError("coverage image: camera " + quality.id.str() +
                                " has no image size");
  }
  const double scale = std::min(1.0, static_cast<double>(max_width_px) / model.width_px());
  const int width = std::max(1, static_cast<int>(std::lround(model.width_px() * scale)));
  const int height = std::max(1, static_cast<int>(std::lround(model.height_px() * scale)));
  const CoverageDots dots = ClassifyDots(result, camera, observations, model);

  try {
    cv::Mat image(height, width, CV_8UC3, kBackground);
    DrawCoverageGrid(image, dots.occupied);
    DrawDots(image, dots, scale);
    DrawCaption(image, quality);

    CoverageImage out;
    out.width_px = width;
    out.height_px = height;
    out.rgb.resize(static_cast<std::size_t>(width) * static_cast<std::size_t>(height) * 3);
    cv::Mat rgb(height, width, CV_8UC3, out.rgb.data());
    cv::cvtColor(image, rgb, cv::COLOR_BGR2RGB);
    if (rgb.data != out.rgb.data()) {
      return InternalError("coverage image: colour conversion reallocated");
    }
    return out;
  } catch (const cv::Exception& e) {
    return InternalError("coverage image of camera " + quality.id.str() + ": " + e.what());
  }
}

Status WriteCoverageImage(const RigCalibrationResult& result, int camera,
                          std::span<const MarkerObservation> observations,
                          const std::filesystem::path& png_path, int max_width_px) {
  MOCAP_ASSIGN_OR_RETURN(CoverageImage picture,
                         RenderCoverageImage(result, camera, observations, max_width_px));
  std::vector<unsigned char> png;
  try {
    const cv::Mat rgb(picture.height_px, picture.width_px, CV_8UC3, picture.rgb.data());
    cv::Mat bgr;
    cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
    if (!cv::imencode(".png", bgr, png)) {
      return InternalError("coverage image: PNG encoding failed");
    }
  } catch (const cv::Exception& e) {
    return InternalError(std::string("coverage image: PNG encoding failed: ") + e.what());
  }
  // Encoded in memory and written atomically: no half-written picture.
  return WriteFileAtomically(
      png_path, std::string_view(reinterpret_cast<const char*>(png.data()), png.size()));
}

Status WriteCalibrationReport(const RigCalibrationResult& result,
                              std::span<const MarkerObservation> observations,
                              const std::filesystem::path& dir) {
  if (result.cameras.size() != result.rig.cameras.size()) {
    return InvalidArgumentError(
        fmt::sprintf("calibration report: the result has %zu camera figures for %zu cameras",
                     result.cameras.size(), result.rig.cameras.size()));
  }
  if (result.outlier.size() != observations.size()) {
    return InvalidArgumentError(
        fmt::sprintf("calibration report: %zu observations given, but the result flags %zu: pass "
                     "the observations it was solved from",
                     observations.size(), result.outlier.size()));
  }
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec || !std::filesystem::is_directory(dir)) {
    return IoError("cannot create report directory '" + dir.string() + "'" +
                   (ec ? ": " + ec.message() : ""));
  }

  std::vector<std::string> images;
  std::set<std::string> taken;
  for (std::size_t c = 0; c < result.cameras.size(); ++c) {
    // Two ids can map to one safe name ("usb/1" and "usb_1"): number the later.
    const std::string base = "coverage_" + SafeFileName(result.cameras[c].id.str());
    std::string name = base + ".png";
    for (int k = 2; taken.count(name); ++k) name = base + "-" + std::to_string(k) + ".png";
    taken.insert(name);
    MOCAP_RETURN_IF_ERROR(WriteCoverageImage(result, static_cast<int>(c), observations, dir / name)
                              .WithContext("calibration report"));
    images.push_back(name);
  }
  MOCAP_RETURN_IF_ERROR(
      // Camera ids are bytes from a rig file: made valid UTF-8 (DumpJson).
      WriteFileAtomically(dir / "report.json", DumpJson(CalibrationReportJson(result)).text)
          .WithContext("calibration report"));
  return WriteFileAtomically(dir / "report.md", CalibrationReportMarkdown(result, images))
      .WithContext("calibration report");
}

std::string CalibrationSummaryText(const RigCalibrationResult& result) {
  std::string text = fmt::format("{:<16} {:>7} {:>8} {:>8} {:>9} {:>9}\n", "camera", "frames",
                                 "inliers", "outliers", "rms px", "coverage");
  for (const auto& c : result.cameras) {
    text += fmt::format("{:<16} {:>7} {:>8} {:>8} {:>9.4f} {:>8.0f}%\n", c.id.str(), c.frames,
                        c.inliers, c.outliers, c.rms_reprojection_px, 100.0 * c.coverage_fraction);
  }
  text += fmt::format("reprojection RMS {:.4f} px, mean ray error {:.3f} mm",
                      result.rms_reprojection_px, result.mean_ray_error_mm);
  if (result.wand_length_mean_mm) {
    text += fmt::format(", wand length {:.3f} +- {:.3f} mm (nominal {:.1f})",
                        *result.wand_length_mean_mm, *result.wand_length_std_mm,
                        *result.wand_length_nominal_mm);
  }
  text += fmt::format("\ngrade: {}; {} frames, {} rounds, {} iterations, {:.2f} s\n",
                      CalibrationGradeName(result.grade), result.frames_used, result.rounds,
                      result.iterations, result.solve_seconds);
  if (!result.metric) {
    text += "scale: unknown (single marker without --scale): set it with `mocap calibrate floor`\n";
  }
  for (const std::string& warning : result.warnings) text += "warning: " + warning + "\n";
  return text;
}

nlohmann::json WandIdentificationJson(const WandIdentification& found,
                                      std::span<const CameraId> ids) {
  nlohmann::json json = nlohmann::json::array();
  for (std::size_t c = 0; c < ids.size() && c < found.cameras.size(); ++c) {
    const WandIdentificationStats& s = found.cameras[c];
    json.push_back({{"camera", ids[c].str()},
                    {"frames", s.frames},
                    {"identified", s.identified},
                    {"too_few_blobs", s.too_few},
                    {"no_wand", s.no_wand},
                    {"ambiguous", s.ambiguous},
                    {"too_many_blobs", s.too_many}});
  }
  return json;
}

std::string WandIdentificationText(const WandIdentification& found, std::span<const CameraId> ids) {
  std::string text;
  for (std::size_t c = 0; c < ids.size() && c < found.cameras.size(); ++c) {
    const WandIdentificationStats& s = found.cameras[c];
    text += fmt::format(
        "camera {}: wand found in {} of {} frames ({} ambiguous, {} without the wand)\n",
        ids[c].str(), s.identified, s.frames, s.ambiguous, s.no_wand + s.too_few);
  }
  return text;
}

}  // namespace mocap::calib
