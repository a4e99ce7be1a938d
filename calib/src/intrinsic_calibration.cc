#include "mocap/calib/intrinsic_calibration.h"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <iomanip>
#include <opencv2/aruco.hpp>
#include <opencv2/aruco/charuco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

namespace mocap::calib {
namespace {

namespace fs = std::filesystem;

// Message text from pieces (this module does not link fmt).
template <typename... Parts>
std::string Cat(const Parts&... parts) {
  std::ostringstream out;
  (out << ... << parts);
  return out.str();
}

std::string Fixed(double value, int digits) {
  std::ostringstream out;
  out << std::fixed << std::setprecision(digits) << value;
  return out.str();
}

struct DictionaryInfo {
  std::string_view name;
  int id;       // cv::aruco::PREDEFINED_DICTIONARY_NAME
  int markers;  // how many markers it has
};

constexpr std::array<DictionaryInfo, 21> kDictionaries = {{
    {"DICT_4X4_50", cv::aruco::DICT_4X4_50, 50},
    {"DICT_4X4_100", cv::aruco::DICT_4X4_100, 100},
    {"DICT_4X4_250", cv::aruco::DICT_4X4_250, 250},
    {"DICT_4X4_1000", cv::aruco::DICT_4X4_1000, 1000},
    {"DICT_5X5_50", cv::aruco::DICT_5X5_50, 50},
    {"DICT_5X5_100", cv::aruco::DICT_5X5_100, 100},
    {"DICT_5X5_250", cv::aruco::DICT_5X5_250, 250},
    {"DICT_5X5_1000", cv::aruco::DICT_5X5_1000, 1000},
    {"DICT_6X6_50", cv::aruco::DICT_6X6_50, 50},
    {"DICT_6X6_100", cv::aruco::DICT_6X6_100, 100},
    {"DICT_6X6_250", cv::aruco::DICT_6X6_250, 250},
    {"DICT_6X6_1000", cv::aruco::DICT_6X6_1000, 1000},
    {"DICT_7X7_50", cv::aruco::DICT_7X7_50, 50},
    {"DICT_7X7_100", cv::aruco::DICT_7X7_100, 100},
    {"DICT_7X7_250", cv::aruco::DICT_7X7_250, 250},
    {"DICT_7X7_1000", cv::aruco::DICT_7X7_1000, 1000},
    {"DICT_ARUCO_ORIGINAL", cv::aruco::DICT_ARUCO_ORIGINAL, 1024},
    {"DICT_APRILTAG_16h5", cv::aruco::DICT_APRILTAG_16h5, 30},
    {"DICT_APRILTAG_25h9", cv::aruco::DICT_APRILTAG_25h9, 35},
    {"DICT_APRILTAG_36h10", cv::aruco::DICT_APRILTAG_36h10, 2320},
    {"DICT_APRILTAG_36h11", cv::aruco::DICT_APRILTAG_36h11, 587},
}};

// Fewest ChArUco corners a view needs to count (pose plus some redundancy).
constexpr int kMinCharucoCorners = 6;
// Largest board accepted (squares or inner corners per side).
constexpr int kMaxBoardSide = 100;

const DictionaryInfo* FindDictionary(std::string_view name) {
  for (const DictionaryInfo& info : kDictionaries) {
    if (info.name == name) return &info;
  }
  return nullptr;
}

std::string PatternName(const CalibrationPattern& pattern) {
  return Cat(pattern.kind == CalibrationPattern::Kind::kChessboard ? "chessboard" : "charuco", " ",
             pattern.columns, "x", pattern.rows);
}

Status ValidatePattern(const CalibrationPattern& pattern) {
  // OpenCV's chessboard finder needs at least 3 inner corners a side; a
  // ChArUco board of 3x3 squares has 4 corners.
  constexpr int kSmallest = 3;
  if (pattern.columns < kSmallest || pattern.rows < kSmallest || pattern.columns > kMaxBoardSide ||
      pattern.rows > kMaxBoardSide) {
    return InvalidArgumentError(
        Cat(PatternName(pattern), ": each side must have ", kSmallest, " to ", kMaxBoardSide, " ",
            pattern.kind == CalibrationPattern::Kind::kChessboard ? "inner corners" : "squares"));
  }
  if (!std::isfinite(pattern.square_m) || pattern.square_m <= 0.0) {
    return InvalidArgumentError(
        Cat(PatternName(pattern), ": square size must be positive, got ", pattern.square_m, " m"));
  }
  if (pattern.kind == CalibrationPattern::Kind::kCharuco) {
    if (!std::isfinite(pattern.marker_m) || pattern.marker_m < 0.0 ||
        pattern.marker_m >= pattern.square_m) {
      return InvalidArgumentError(Cat(PatternName(pattern),
                                      ": marker side must be 0 (automatic) or between 0 and the "
                                      "square size ",
                                      pattern.square_m, " m, got ", pattern.marker_m, " m"));
    }
    const DictionaryInfo* dictionary = FindDictionary(pattern.dictionary);
    if (dictionary == nullptr) {
      return InvalidArgumentError(Cat(PatternName(pattern), ": unknown ArUco dictionary '",
                                      pattern.dictionary,
                                      "' (expected an OpenCV predefined one such as DICT_4X4_50, "
                                      "DICT_5X5_100, DICT_6X6_250, DICT_ARUCO_ORIGINAL)"));
    }
    // One marker in every other square.
    const int markers = pattern.columns * pattern.rows / 2;
    if (markers > dictionary->markers) {
      return InvalidArgumentError(Cat(PatternName(pattern), ": needs ", markers, " markers but ",
                                      pattern.dictionary, " has only ", dictionary->markers));
    }
  }
  return Status::Ok();
}

Status ValidateOptions(const IntrinsicOptions& options) {
  if (options.corner_window_px < 1 || options.corner_window_px > 50) {
    return InvalidArgumentError(
        Cat("corner_window_px must be 1 to 50, got ", options.corner_window_px));
  }
  if (!(options.max_view_rms_px > 0.0) || !(options.view_rms_sigmas > 0.0)) {
    return InvalidArgumentError(Cat("max_view_rms_px and view_rms_sigmas must be positive, got ",
                                    options.max_view_rms_px, " and ", options.view_rms_sigmas));
  }
  if (options.min_views < 1) {
    return InvalidArgumentError(Cat("min_views must be at least 1, got ", options.min_views));
  }
  return Status::Ok();
}

bool ParseInt(std::string_view text, int* value) {
  const char* end = text.data() + text.size();
  const auto [ptr, ec] = std::from_chars(text.data(), end, *value);
  return ec == std::errc() && ptr == end && !text.empty();
}

// One view's detected corners, in the board's order, and their board points.
struct DetectedView {
  std::vector<cv::Point2f> image_points;
  std::vector<cv::Point3f> object_points;
  // Chessboard only: the alternating sum of cell brightness (first cell
  // counted positive), whose sign says whether the first cell is light.
  double first_cell_contrast = 0.0;
};

// Bilinear sample of an 8-bit grey image, clamped to its border.
double Sample(const cv::Mat& grey, cv::Point2f at) {
  const double x = std::clamp(static_cast<double>(at.x), 0.0, grey.cols - 1.0);
  const double y = std::clamp(static_cast<double>(at.y), 0.0, grey.rows - 1.0);
  const int x0 = static_cast<int>(x);
  const int y0 = static_cast<int>(y);
  const int x1 = std::min(x0 + 1, grey.cols - 1);
  const int y1 = std::min(y0 + 1, grey.rows - 1);
  const double fx = x - x0;
  const double fy = y - y0;
  const auto at_px = [&grey](int r, int c) { return static_cast<double>(grey.at<uchar>(r, c)); };
  return (1 - fy) * ((1 - fx) * at_px(y0, x0) + fx * at_px(y0, x1)) +
         fy * ((1 - fx) * at_px(y1, x0) + fx * at_px(y1, x1));
}

// Sum over the cells between the inner corners of (-1)^(i+j) x the cell's
// mean brightness, divided by the number of cells: positive when the first
// cell (between corners 0, 1, W, W+1) is light.
double FirstCellContrast(const cv::Mat& grey, const std::vector<cv::Point2f>& corners, int columns,
                         int rows) {
  double sum = 0.0;
  for (int j = 0; j + 1 < rows; ++j) {
    for (int i = 0; i + 1 < columns; ++i) {
      const std::array<cv::Point2f, 4> quad = {
          corners[j * columns + i], corners[j * columns + i + 1], corners[(j + 1) * columns + i],
          corners[(j + 1) * columns + i + 1]};
      const cv::Point2f centre = 0.25f * (quad[0] + quad[1] + quad[2] + quad[3]);
      double cell = Sample(grey, centre);
      for (const cv::Point2f& corner : quad)
        cell += Sample(grey, centre + 0.5f * (corner - centre));
      sum += ((i + j) % 2 == 0 ? 1.0 : -1.0) * cell / 5.0;
    }
  }
  return sum / static_cast<double>((columns - 1) * (rows - 1));
}

// The corners re-indexed as if the board grid were turned by quarter_turns x
// 90 degrees: a rotation of the index grid, never a mirror, so the board
// points stay a rigid board. Odd turns need a square grid.
std::vector<cv::Point2f> TurnGrid(const std::vector<cv::Point2f>& corners, int columns, int rows,
                                  int quarter_turns) {
  std::vector<cv::Point2f> turned(corners.size());
  for (int j = 0; j < rows; ++j) {
    for (int i = 0; i < columns; ++i) {
      int si = i, sj = j;
      switch (quarter_turns % 4) {
        case 1:
          si = j;
          sj = columns - 1 - i;
          break;
        case 2:
          si = columns - 1 - i;
          sj = rows - 1 - j;
          break;
        case 3:
          si = columns - 1 - j;
          sj = i;
          break;
        default:
          break;
      }
      turned[j * columns + i] = corners[sj * columns + si];
    }
  }
  return turned;
}

cv::Point2f FirstRowDirection(const std::vector<cv::Point2f>& corners, int columns) {
  const cv::Point2f d = corners[columns - 1] - corners[0];
  const float norm = std::hypot(d.x, d.y);
  return norm > 0 ? d / norm : cv::Point2f(0, 0);
}

// Makes the corner order of chessboard views consistent; returns, per view,
// the note for a view that was reordered (empty otherwise).
//
// A board with one odd and one even number of inner corners (9x6) is not
// symmetric under a half turn: its colours fix the order, and OpenCV's order
// follows them. The check is then that the first cell has the same colour in
// every view; a view where it does not is turned by 180 degrees.
// A symmetric board (8x6, 9x7, 7x7) looks the same turned by a half turn (a
// quarter turn if square), so nothing on it fixes the order and OpenCV's
// choice of start corner follows the image, switching ends when the board is
// held near 90 degrees. There the views are reordered so that the first row
// points the same way in the image as in the majority of views.
// Either way the intrinsics are unchanged (the reordered grid is the same
// rigid board); what is fixed is that every view's board pose means the same.
std::vector<std::string> MakeCornerOrderConsistent(std::vector<DetectedView*>& views, int columns,
                                                   int rows) {
  std::vector<std::string> notes(views.size());
  if (views.empty()) return notes;
  if ((columns + rows) % 2 == 1) {
    int light = 0, dark = 0;
    for (const DetectedView* view : views) {
      if (view->first_cell_contrast > 0) ++light;
      if (view->first_cell_contrast < 0) ++dark;
    }
    const bool majority_light = light >= dark;
    // Less than 5 grey levels between the colours: too faint to judge.
    constexpr double kMinContrast = 5.0;
    for (std::size_t v = 0; v < views.size(); ++v) {
      const double contrast = views[v]->first_cell_contrast;
      if (std::abs(contrast) < kMinContrast || (contrast > 0) == majority_light) continue;
      views[v]->image_points = TurnGrid(views[v]->image_points, columns, rows, 2);
      notes[v] = "corner order flipped, reordered";
    }
    return notes;
  }
  std::vector<cv::Point2f> directions;
  for (const DetectedView* view : views)
    directions.push_back(FirstRowDirection(view->image_points, columns));
  // Reference: the view whose first row agrees with the most others.
  std::size_t reference = 0;
  int best_agree = -1;
  for (std::size_t a = 0; a < directions.size(); ++a) {
    int agree = 0;
    for (const cv::Point2f& d : directions) agree += directions[a].dot(d) > 0 ? 1 : 0;
    if (agree > best_agree) {
      best_agree = agree;
      reference = a;
    }
  }
  const int step = columns == rows ? 1 : 2;
  for (std::size_t v = 0; v < views.size(); ++v) {
    int best_turns = 0;
    float best_dot = directions[reference].dot(directions[v]);
    for (int turns = step; turns < 4; turns += step) {
      const float dot = directions[reference].dot(
          FirstRowDirection(TurnGrid(views[v]->image_points, columns, rows, turns), columns));
      // Small margin so that a view at the ambiguous 90 degrees keeps its order.
      if (dot > best_dot + 1e-3f) {
        best_dot = dot;
        best_turns = turns;
      }
    }
    if (best_turns == 0) continue;
    views[v]->image_points = TurnGrid(views[v]->image_points, columns, rows, best_turns);
    notes[v] = best_turns == 2 ? "corner order flipped, reordered"
                               : "corner order rotated 90 degrees, reordered";
  }
  return notes;
}

// Finds a chessboard as OpenCV's own calibration test does
// (findChessboardCorners with its default flags, then cornerSubPix with a
// (w x w) half window, no dead zone, 30 iterations or 0.1 px).
bool DetectChessboard(const cv::Mat& grey, const CalibrationPattern& pattern,
                      const IntrinsicOptions& options, DetectedView* view) {
  const cv::Size size(pattern.columns, pattern.rows);
  std::vector<cv::Point2f> corners;
  // FAST_CHECK only adds a quick test that gives up early on images without
  // a board (the full search is slow there); found corners are unchanged.
  if (!cv::findChessboardCorners(
          grey, size, corners,
          cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE | cv::CALIB_CB_FAST_CHECK)) {
    return false;
  }
  cv::cornerSubPix(grey, corners, cv::Size(options.corner_window_px, options.corner_window_px),
                   cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 30, 0.1));
  view->image_points = std::move(corners);
  view->object_points.clear();
  for (int j = 0; j < pattern.rows; ++j) {
    for (int i = 0; i < pattern.columns; ++i) {
      view->object_points.emplace_back(static_cast<float>(i * pattern.square_m),
                                       static_cast<float>(j * pattern.square_m), 0.0f);
    }
  }
  view->first_cell_contrast =
      FirstCellContrast(grey, view->image_points, pattern.columns, pattern.rows);
  return true;
}

struct CharucoDetector {
  cv::Ptr<cv::aruco::Dictionary> dictionary;
  cv::Ptr<cv::aruco::CharucoBoard> board;
  cv::Ptr<cv::aruco::DetectorParameters> parameters;
};

CharucoDetector MakeCharucoDetector(const CalibrationPattern& pattern) {
  CharucoDetector detector;
  detector.dictionary = cv::aruco::getPredefinedDictionary(FindDictionary(pattern.dictionary)->id);
  const double marker_m = pattern.marker_m > 0 ? pattern.marker_m : 0.75 * pattern.square_m;
  detector.board = cv::aruco::CharucoBoard::create(
      pattern.columns, pattern.rows, static_cast<float>(pattern.square_m),
      static_cast<float>(marker_m), detector.dictionary);
  detector.parameters = cv::aruco::DetectorParameters::create();
  return detector;
}

// Markers, then the chessboard corners between them; the corner ids give the
// order, so there is no order ambiguity. Returns the number of corners found.
// interpolateCornersCharuco refines the corners only until a step is under
// 0.1 px, which leaves a bias of about a pixel in the principal point on
// rendered views of a known camera; each corner is refined again to 0.001 px
// in a window that stays clear of the markers (whose nearest corner, as seen
// in the image, bounds it) and is at most the chessboard's window.
int DetectCharuco(const cv::Mat& grey, const CharucoDetector& detector,
                  const IntrinsicOptions& options, DetectedView* view) {
  std::vector<std::vector<cv::Point2f>> marker_corners;
  std::vector<int> marker_ids;
  cv::aruco::detectMarkers(grey, detector.dictionary, marker_corners, marker_ids,
                           detector.parameters);
  if (marker_ids.empty()) return 0;
  std::vector<cv::Point2f> corners;
  std::vector<int> ids;
  cv::aruco::interpolateCornersCharuco(marker_corners, marker_ids, grey, detector.board, corners,
                                       ids);
  if (static_cast<int>(ids.size()) < kMinCharucoCorners ||
      cv::aruco::testCharucoCornersCollinear(detector.board, ids)) {
    return static_cast<int>(ids.size());
  }
  for (cv::Point2f& corner : corners) {
    double nearest_px = INFINITY;
    for (const auto& marker : marker_corners) {
      for (const cv::Point2f& m : marker) {
        nearest_px =
            std::min(nearest_px, static_cast<double>(std::hypot(m.x - corner.x, m.y - corner.y)));
      }
    }
    // The window is a square: its corner must stop short of the marker's.
    const int half =
        std::clamp(static_cast<int>(nearest_px / std::sqrt(2.0)) - 1, 2, options.corner_window_px);
    std::vector<cv::Point2f> one = {corner};
    cv::cornerSubPix(grey, one, cv::Size(half, half), cv::Size(-1, -1),
                     cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 100, 0.001));
    corner = one[0];
  }
  view->image_points = std::move(corners);
  view->object_points.clear();
  for (int id : ids) view->object_points.push_back(detector.board->chessboardCorners[id]);
  return static_cast<int>(ids.size());
}

struct Solve {
  double rms_px = 0.0;
  cv::Mat camera_matrix;
  cv::Mat distortion;
  std::vector<double> view_rms_px;
};

Solve RunCalibrateCamera(const std::vector<const DetectedView*>& views, cv::Size image_size,
                         const IntrinsicOptions& options) {
  std::vector<std::vector<cv::Point3f>> object_points;
  std::vector<std::vector<cv::Point2f>> image_points;
  for (const DetectedView* view : views) {
    object_points.push_back(view->object_points);
    image_points.push_back(view->image_points);
  }
  int flags = 0;
  if (options.rational_model) flags |= cv::CALIB_RATIONAL_MODEL;
  if (options.fix_aspect_ratio) flags |= cv::CALIB_FIX_ASPECT_RATIO;  // ratio of the eye() below: 1
  if (options.zero_tangential) flags |= cv::CALIB_ZERO_TANGENT_DIST;
  Solve solve;
  solve.camera_matrix = cv::Mat::eye(3, 3, CV_64F);
  std::vector<cv::Mat> rvecs, tvecs;
  solve.rms_px = cv::calibrateCamera(object_points, image_points, image_size, solve.camera_matrix,
                                     solve.distortion, rvecs, tvecs, flags);
  for (std::size_t v = 0; v < views.size(); ++v) {
    std::vector<cv::Point2f> projected;
    cv::projectPoints(object_points[v], rvecs[v], tvecs[v], solve.camera_matrix, solve.distortion,
                      projected);
    double sum_sq = 0.0;
    for (std::size_t k = 0; k < projected.size(); ++k) {
      const cv::Point2f d = projected[k] - image_points[v][k];
      sum_sq += static_cast<double>(d.dot(d));
    }
    solve.view_rms_px.push_back(std::sqrt(sum_sq / static_cast<double>(projected.size())));
  }
  return solve;
}

Result<CameraModel> ToCameraModel(const Solve& solve, cv::Size image_size) {
  const cv::Mat k = solve.camera_matrix;
  const PinholeIntrinsics intrinsics{k.at<double>(0, 0), k.at<double>(1, 1), k.at<double>(0, 2),
                                     k.at<double>(1, 2)};
  cv::Mat d;
  solve.distortion.convertTo(d, CV_64F);
  d = d.reshape(1, 1);
  const auto coefficient = [&d](int i) { return i < d.cols ? d.at<double>(0, i) : 0.0; };
  Distortion distortion;
  distortion.k1 = coefficient(0);
  distortion.k2 = coefficient(1);
  distortion.p1 = coefficient(2);
  distortion.p2 = coefficient(3);
  distortion.k3 = coefficient(4);
  distortion.k4 = coefficient(5);
  distortion.k5 = coefficient(6);
  distortion.k6 = coefficient(7);
  CameraModel model(image_size.width, image_size.height, intrinsics, distortion);
  if (Status s = model.Validate(); !s.ok()) {
    return NotConvergedError("calibration gave an invalid camera (" + s.message() + ")");
  }
  return model;
}

double Median(std::vector<double> values) {
  std::sort(values.begin(), values.end());
  const std::size_t n = values.size();
  return n % 2 == 1 ? values[n / 2] : 0.5 * (values[n / 2 - 1] + values[n / 2]);
}

// Finds the pattern in one image; the report says what was found.
Status FindPattern(const cv::Mat& grey, const fs::path& path, const CalibrationPattern& pattern,
                   const IntrinsicOptions& options, const CharucoDetector& charuco,
                   ViewReport& report, DetectedView& detected) {
  const bool chessboard = pattern.kind == CalibrationPattern::Kind::kChessboard;
  try {
    if (chessboard) {
      report.pattern_found = DetectChessboard(grey, pattern, options, &detected);
      report.corners = report.pattern_found ? pattern.columns * pattern.rows : 0;
      if (!report.pattern_found) report.reason = "no pattern";
    } else {
      const int corners = DetectCharuco(grey, charuco, options, &detected);
      report.pattern_found = !detected.image_points.empty();
      report.corners = corners;
      if (corners == 0) {
        report.reason = "no pattern";
      } else if (!report.pattern_found) {
        report.reason = Cat("only ", corners, " corners, or all on one line");
      }
    }
  } catch (const cv::Exception& e) {
    return InternalError(
        Cat(path.string(), ": OpenCV failed while finding the pattern: ", e.what()));
  }
  return Status::Ok();
}

// Reads every image (all of one size) and finds the pattern in each; returns
// the image size.
Result<cv::Size> DetectViews(std::span<const fs::path> images, const CalibrationPattern& pattern,
                             const IntrinsicOptions& options, const CharucoDetector& charuco,
                             std::vector<ViewReport>& reports,
                             std::vector<DetectedView>& detected) {
  cv::Size image_size;
  fs::path first_image;
  for (std::size_t v = 0; v < images.size(); ++v) {
    const fs::path& path = images[v];
    ViewReport report;
    report.image = path;
    std::error_code ec;
    if (!fs::exists(path, ec))
      return NotFoundError(Cat("image ", path.string(), " does not exist"));
    const cv::Mat grey = cv::imread(path.string(), cv::IMREAD_GRAYSCALE);
    if (grey.empty()) {
      return IoError(
          Cat("cannot read image ", path.string(), " (not an image file OpenCV can decode)"));
    }
    if (v == 0) {
      image_size = grey.size();
      first_image = path;
    } else if (grey.size() != image_size) {
      return InvalidArgumentError(
          Cat("image ", path.string(), " is ", grey.cols, "x", grey.rows, " px but ",
              first_image.string(), " is ", image_size.width, "x", image_size.height,
              " px; all views must come from one camera at one resolution"));
    }
    MOCAP_RETURN_IF_ERROR(FindPattern(grey, path, pattern, options, charuco, report, detected[v]));
    reports.push_back(std::move(report));
  }
  return image_size;
}

// Solves with the `used` views, then again without those far worse than the
// rest (marked rejected in `reports`); `used` ends as the views of the solve.
Result<Solve> SolveRejectingOutlierViews(const std::vector<DetectedView>& detected,
                                         cv::Size image_size, const CalibrationPattern& pattern,
                                         const IntrinsicOptions& options,
                                         std::vector<ViewReport>& reports,
                                         std::vector<std::size_t>& used) {
  const auto solve_with = [&](const std::vector<std::size_t>& indices) {
    std::vector<const DetectedView*> views;
    for (std::size_t v : indices) views.push_back(&detected[v]);
    return RunCalibrateCamera(views, image_size, options);
  };
  Solve solve;
  try {
    solve = solve_with(used);
    const double limit_px =
        std::max(options.max_view_rms_px, options.view_rms_sigmas * Median(solve.view_rms_px));
    std::vector<std::size_t> kept;
    for (std::size_t k = 0; k < used.size(); ++k) {
      if (solve.view_rms_px[k] <= limit_px) {
        kept.push_back(used[k]);
        continue;
      }
      ViewReport& report = reports[used[k]];
      report.rejected = true;
      report.reason = Cat("rms ", Fixed(solve.view_rms_px[k], 2), " px");
    }
    if (kept.size() != used.size()) {
      if (static_cast<int>(kept.size()) < options.min_views) {
        return InvalidArgumentError(
            Cat(used.size(), " of ", detected.size(), " images show the ", PatternName(pattern),
                " pattern, but ", used.size() - kept.size(), " have a reprojection error above ",
                Fixed(limit_px, 2), " px, leaving ", kept.size(), "; need at least ",
                options.min_views));
      }
      used = std::move(kept);
      solve = solve_with(used);
    }
  } catch (const cv::Exception& e) {
    return NotConvergedError(Cat("OpenCV calibrateCamera failed: ", e.what()));
  }
  if (!std::isfinite(solve.rms_px)) {
    return NotConvergedError("OpenCV calibrateCamera returned a non-finite error");
  }
  return solve;
}

Result<IntrinsicResult> Calibrate(std::span<const fs::path> images,
                                  const CalibrationPattern& pattern,
                                  const IntrinsicOptions& options) {
  const bool chessboard = pattern.kind == CalibrationPattern::Kind::kChessboard;
  CharucoDetector charuco;
  if (!chessboard) charuco = MakeCharucoDetector(pattern);

  IntrinsicResult result;
  std::vector<DetectedView> detected(images.size());
  MOCAP_ASSIGN_OR_RETURN(const cv::Size image_size,
                         DetectViews(images, pattern, options, charuco, result.views, detected));

  std::vector<std::size_t> used;  // indices into images
  for (std::size_t v = 0; v < images.size(); ++v) {
    if (result.views[v].pattern_found) used.push_back(v);
  }
  if (static_cast<int>(used.size()) < options.min_views) {
    return InvalidArgumentError(Cat("only ", used.size(), " of ", images.size(),
                                    " images show the ", PatternName(pattern),
                                    " pattern; need at least ", options.min_views));
  }

  if (chessboard) {
    std::vector<DetectedView*> found;
    for (std::size_t v : used) found.push_back(&detected[v]);
    const std::vector<std::string> notes =
        MakeCornerOrderConsistent(found, pattern.columns, pattern.rows);
    for (std::size_t k = 0; k < used.size(); ++k) {
      if (!notes[k].empty()) result.views[used[k]].reason = notes[k];
    }
  }

  MOCAP_ASSIGN_OR_RETURN(
      const Solve solve,
      SolveRejectingOutlierViews(detected, image_size, pattern, options, result.views, used));
  MOCAP_ASSIGN_OR_RETURN(result.model, ToCameraModel(solve, image_size));
  result.rms_px = solve.rms_px;
  result.views_used = static_cast<int>(used.size());
  for (std::size_t k = 0; k < used.size(); ++k) result.views[used[k]].rms_px = solve.view_rms_px[k];
  return result;
}

}  // namespace

Result<CalibrationPattern> ParseCalibrationPattern(std::string_view text, double square_mm) {
  constexpr std::string_view kForms =
      "expected chessboard:COLSxROWS (inner corners, e.g. chessboard:9x6) or "
      "charuco:COLSxROWS[:DICT] (squares, e.g. charuco:5x7:DICT_4X4_50)";
  std::vector<std::string_view> parts;
  for (std::size_t start = 0;;) {
    const std::size_t colon = text.find(':', start);
    parts.push_back(text.substr(start, colon == std::string_view::npos ? colon : colon - start));
    if (colon == std::string_view::npos) break;
    start = colon + 1;
  }
  CalibrationPattern pattern;
  if (parts[0] == "chessboard") {
    pattern.kind = CalibrationPattern::Kind::kChessboard;
    if (parts.size() != 2) return InvalidArgumentError(Cat("pattern '", text, "': ", kForms));
  } else if (parts[0] == "charuco") {
    pattern.kind = CalibrationPattern::Kind::kCharuco;
    if (parts.size() != 2 && parts.size() != 3) {
      return InvalidArgumentError(Cat("pattern '", text, "': ", kForms));
    }
    if (parts.size() == 3) pattern.dictionary = std::string(parts[2]);
  } else {
    return InvalidArgumentError(
        Cat("pattern '", text, "': unknown kind '", parts[0], "'; ", kForms));
  }
  const std::string_view size = parts[1];
  const std::size_t x = size.find_first_of("xX");
  if (x == std::string_view::npos || !ParseInt(size.substr(0, x), &pattern.columns) ||
      !ParseInt(size.substr(x + 1), &pattern.rows)) {
    return InvalidArgumentError(
        Cat("pattern '", text, "': size '", size, "' is not COLSxROWS; ", kForms));
  }
  if (!std::isfinite(square_mm) || square_mm <= 0.0) {
    return InvalidArgumentError(
        Cat("square size must be a positive number of millimetres, got ", square_mm));
  }
  pattern.square_m = square_mm / 1000.0;
  if (Status s = ValidatePattern(pattern); !s.ok()) {
    return InvalidArgumentError(Cat("pattern '", text, "': ", s.message()));
  }
  return pattern;
}

Result<IntrinsicResult> CalibrateIntrinsics(std::span<const fs::path> images,
                                            const CalibrationPattern& pattern,
                                            const IntrinsicOptions& options) {
  if (images.empty()) return InvalidArgumentError("no images given");
  MOCAP_RETURN_IF_ERROR(ValidatePattern(pattern));
  MOCAP_RETURN_IF_ERROR(ValidateOptions(options));
  try {
    return Calibrate(images, pattern, options);
  } catch (const cv::Exception& e) {
    return InternalError(Cat("OpenCV: ", e.what()));
  }
}

}  // namespace mocap::calib
