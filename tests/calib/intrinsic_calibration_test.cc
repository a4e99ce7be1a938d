// Intrinsic calibration: OpenCV's published figures on its own chessboard
// photos, recovery of a known camera from rendered ChArUco and chessboard
// views, the corner-order check, rejection of a bad view, and bad input.
#include "mocap/calib/intrinsic_calibration.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <opencv2/aruco.hpp>
#include <opencv2/aruco/charuco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "mocap/core/rigid_transform.h"
#include "mocap/testing/command.h"
#include "mocap/testing/shared_data.h"

namespace mocap::calib {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

constexpr double kPi = 3.14159265358979323846;
double Deg(double degrees) { return degrees * kPi / 180.0; }

fs::path TempDir(const std::string& name) {
  return testing::ScratchDir("mocap_intrinsic_test_" + name);
}

// ---------------------------------------------------------------------------
// A renderer for planar boards: each output pixel is supersampled 2x2; each
// sample's ray (through the known camera model, distortion included) meets
// the board plane, whose texture is looked up with cv::remap.

struct BoardTexture {
  cv::Mat image;                       // 8-bit grey
  Eigen::Matrix3d texture_from_board;  // (x_m, y_m, 1) on the board -> texture pixel
};

// Rays (x/z, y/z, 1) of the 2x2 subsamples of every pixel, for one camera.
struct RayGrid {
  int width = 0, height = 0;          // supersampled size
  std::vector<Eigen::Vector3d> rays;  // row-major; NaN where undistortion fails
};

// Undistorts every 4th subsample exactly (CameraModel::RayInCam) and
// interpolates bilinearly between: the mapping is smooth enough that this is
// within 1e-3 px of undistorting each one, at a sixteenth of the cost.
RayGrid MakeRayGrid(const CameraModel& camera) {
  constexpr int kStep = 4;
  RayGrid grid;
  grid.width = 2 * camera.width_px();
  grid.height = 2 * camera.height_px();
  const int nodes_x = (grid.width - 1 + kStep - 1) / kStep + 1;
  const int nodes_y = (grid.height - 1 + kStep - 1) / kStep + 1;
  std::vector<Eigen::Vector2d> nodes;
  for (int j = 0; j < nodes_y; ++j) {
    for (int i = 0; i < nodes_x; ++i) {
      // Subsample centres, so that a 2x2 box average lands on the pixel centre.
      const Eigen::Vector2d pixel((i * kStep + 0.5) / 2.0 - 0.5, (j * kStep + 0.5) / 2.0 - 0.5);
      const auto ray = camera.RayInCam(pixel);
      nodes.push_back(ray ? Eigen::Vector2d(ray->x() / ray->z(), ray->y() / ray->z())
                          : Eigen::Vector2d::Constant(std::nan("")));
    }
  }
  grid.rays.reserve(static_cast<std::size_t>(grid.width) * grid.height);
  for (int v = 0; v < grid.height; ++v) {
    const int j = std::min(v / kStep, nodes_y - 2);
    const double fy = (v - j * kStep) / static_cast<double>(kStep);
    for (int u = 0; u < grid.width; ++u) {
      const int i = std::min(u / kStep, nodes_x - 2);
      const double fx = (u - i * kStep) / static_cast<double>(kStep);
      const auto node = [&](int di, int dj) { return nodes[(j + dj) * nodes_x + i + di]; };
      const Eigen::Vector2d xy = (1 - fy) * ((1 - fx) * node(0, 0) + fx * node(1, 0)) +
                                 fy * ((1 - fx) * node(0, 1) + fx * node(1, 1));
      grid.rays.emplace_back(xy.x(), xy.y(), 1.0);
    }
  }
  return grid;
}

cv::Mat RenderView(const RayGrid& grid, const RigidTransform& cam_from_board,
                   const BoardTexture& texture, double noise_dn, cv::RNG& rng) {
  const RigidTransform board_from_cam = cam_from_board.Inverse();
  const Eigen::Vector3d centre_in_board = board_from_cam.translation_m();
  const Eigen::Matrix3d board_rotation = board_from_cam.rotation_matrix();
  cv::Mat map_x(grid.height, grid.width, CV_32F), map_y(grid.height, grid.width, CV_32F);
  for (int v = 0; v < grid.height; ++v) {
    for (int u = 0; u < grid.width; ++u) {
      const Eigen::Vector3d ray_in_board = board_rotation * grid.rays[v * grid.width + u];
      const double s = -centre_in_board.z() / ray_in_board.z();
      float tx = -1e6f, ty = -1e6f;  // off the texture: background
      if (std::isfinite(s) && s > 0) {
        const Eigen::Vector3d on_board = centre_in_board + s * ray_in_board;
        const Eigen::Vector3d t =
            texture.texture_from_board * Eigen::Vector3d(on_board.x(), on_board.y(), 1.0);
        tx = static_cast<float>(t.x() / t.z());
        ty = static_cast<float>(t.y() / t.z());
      }
      map_x.at<float>(v, u) = tx;
      map_y.at<float>(v, u) = ty;
    }
  }
  cv::Mat fine, image;
  cv::remap(texture.image, fine, map_x, map_y, cv::INTER_LINEAR, cv::BORDER_CONSTANT,
            cv::Scalar(110));
  cv::resize(fine, image, cv::Size(grid.width / 2, grid.height / 2), 0, 0, cv::INTER_AREA);
  cv::Mat noisy(image.size(), CV_32F);
  image.convertTo(noisy, CV_32F);
  cv::Mat noise(image.size(), CV_32F);
  rng.fill(noise, cv::RNG::NORMAL, 0.0, noise_dn);
  noisy += noise;
  noisy.convertTo(image, CV_8U);  // saturating
  return image;
}

// A chessboard of columns x rows inner corners, corner (i, j) at
// (i, j) x square_m on the board, with a light margin one square wide. The
// square left of and above corner (0, 0) is dark.
BoardTexture ChessboardTexture(int columns, int rows, double square_m) {
  constexpr int kPixelsPerSquare = 40;
  BoardTexture texture;
  texture.image.create((rows + 3) * kPixelsPerSquare, (columns + 3) * kPixelsPerSquare, CV_8U);
  for (int v = 0; v < texture.image.rows; ++v) {
    for (int u = 0; u < texture.image.cols; ++u) {
      const int a = u / kPixelsPerSquare - 1;  // square column, 0..columns; -1 and columns+1 margin
      const int b = v / kPixelsPerSquare - 1;
      const bool board = a >= 0 && a <= columns && b >= 0 && b <= rows;
      texture.image.at<uchar>(v, u) = board && (a + b) % 2 == 0 ? 30 : 215;
    }
  }
  // Texture pixel centres are integers: board x = -2 squares at pixel -0.5.
  const double scale = kPixelsPerSquare / square_m;
  texture.texture_from_board << scale, 0, 2.0 * kPixelsPerSquare - 0.5,  //
      0, scale, 2.0 * kPixelsPerSquare - 0.5,                            //
      0, 0, 1;
  return texture;
}

// cam_from_board placing the board point `centre_in_board` at
// `centre_in_cam`, the board tilted about the camera's x then y axes and
// turned in its plane.
RigidTransform BoardPose(const Eigen::Vector3d& centre_in_board,
                         const Eigen::Vector3d& centre_in_cam, double tilt_x_deg, double tilt_y_deg,
                         double turn_deg) {
  const Eigen::Matrix3d rotation = (Eigen::AngleAxisd(Deg(tilt_y_deg), Eigen::Vector3d::UnitY()) *
                                    Eigen::AngleAxisd(Deg(tilt_x_deg), Eigen::Vector3d::UnitX()) *
                                    Eigen::AngleAxisd(Deg(turn_deg), Eigen::Vector3d::UnitZ()))
                                       .toRotationMatrix();
  return RigidTransform(rotation, centre_in_cam - rotation * centre_in_board);
}

struct ViewSpec {
  double tilt_x_deg, tilt_y_deg, turn_deg;
  double offset_x_m, offset_y_m, distance_m;
};

CameraModel TestCamera(double k1 = -0.1, double k2 = 0.03) {
  Distortion distortion;
  distortion.k1 = k1;
  distortion.k2 = k2;
  return CameraModel(640, 480, {700.0, 702.0, 323.5, 236.0}, distortion);
}

void WritePng(const fs::path& path, const cv::Mat& image) {
  ASSERT_TRUE(cv::imwrite(path.string(), image)) << path;
}

// Renders chessboard views into `dir`; returns their paths in order.
std::vector<fs::path> RenderChessboardViews(const fs::path& dir, const RayGrid& grid, int columns,
                                            int rows, double square_m,
                                            const std::vector<ViewSpec>& specs,
                                            std::vector<RigidTransform>* poses = nullptr) {
  const BoardTexture texture = ChessboardTexture(columns, rows, square_m);
  const Eigen::Vector3d centre_in_board(0.5 * (columns - 1) * square_m, 0.5 * (rows - 1) * square_m,
                                        0);
  cv::RNG rng(1234);
  std::vector<fs::path> paths;
  for (std::size_t i = 0; i < specs.size(); ++i) {
    const ViewSpec& s = specs[i];
    const RigidTransform cam_from_board =
        BoardPose(centre_in_board, {s.offset_x_m, s.offset_y_m, s.distance_m}, s.tilt_x_deg,
                  s.tilt_y_deg, s.turn_deg);
    if (poses) poses->push_back(cam_from_board);
    const fs::path path = dir / ("view" + std::to_string(10 + i) + ".png");
    WritePng(path, RenderView(grid, cam_from_board, texture, 1.5, rng));
    paths.push_back(path);
  }
  return paths;
}

// Upright views with enough tilt for the focal length, spread over the image
// so that the lens is measured out to its corners.
const std::vector<ViewSpec> kChessboardViews = {
    {0, 0, 0, 0, 0, 0.55},           {25, 0, 3, 0.08, 0.05, 0.6},
    {-25, 0, -3, -0.08, 0.05, 0.6},  {0, 28, 2, 0.08, -0.05, 0.6},
    {0, -28, -2, -0.08, -0.05, 0.6}, {18, 18, 5, 0.09, 0.0, 0.62},
    {-18, 18, -5, -0.09, 0.0, 0.62}, {15, -20, 8, 0.0, 0.06, 0.6},
};

// The upright 9x6 views of TestCamera(), rendered once for the tests that
// share them (rendering dominates their time).
class RenderedChessboard : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = TempDir("shared_views");
    grid_ = MakeRayGrid(TestCamera());
    views_ = RenderChessboardViews(dir_, grid_, 9, 6, 0.03, kChessboardViews);
  }
  static void TearDownTestSuite() { fs::remove_all(dir_); }

  static inline fs::path dir_;
  static inline RayGrid grid_;
  static inline std::vector<fs::path> views_;
};

void ExpectNear(const CameraModel& got, const CameraModel& want, double focal_fraction,
                double centre_px) {
  const PinholeIntrinsics& g = got.intrinsics();
  const PinholeIntrinsics& w = want.intrinsics();
  EXPECT_NEAR(g.fx_px, w.fx_px, focal_fraction * w.fx_px);
  EXPECT_NEAR(g.fy_px, w.fy_px, focal_fraction * w.fy_px);
  EXPECT_NEAR(g.cx_px, w.cx_px, centre_px);
  EXPECT_NEAR(g.cy_px, w.cy_px, centre_px);
  EXPECT_EQ(got.width_px(), want.width_px());
  EXPECT_EQ(got.height_px(), want.height_px());
}

// Largest difference, in pixels of `want`, between the two models' lens
// distortion over normalised points that `want` images inside the central 80%
// of its image: the lens as a whole, free of the trade-offs between k1, k2
// and k3 (focal length and principal point are checked on their own).
double MaxDistortionDifferencePx(const CameraModel& got, const CameraModel& want) {
  double worst = 0.0;
  for (int j = 0; j <= 8; ++j) {
    for (int i = 0; i <= 8; ++i) {
      const Eigen::Vector2d pixel((0.1 + 0.1 * i) * want.width_px(),
                                  (0.1 + 0.1 * j) * want.height_px());
      const auto ray = want.RayInCam(pixel);
      if (!ray) return INFINITY;
      const Eigen::Vector2d normalized = ray->head<2>() / ray->z();
      const Eigen::Vector2d d = got.Distort(normalized) - want.Distort(normalized);
      worst = std::max(worst, d.norm() * want.intrinsics().fx_px);
    }
  }
  return worst;
}

// ---------------------------------------------------------------------------

// OpenCV's own calibration test (modules/python/test/test_calibration.py) on
// its sample photos: all 13 images, square size 1, cornerSubPix window 5x5,
// flags 0. Published figures from ../shared/data/MANIFEST.md; the RMS
// tolerance 0.01 px is the published one. MANIFEST gives no tolerance for the
// intrinsics (OpenCV's test allows an L1 norm of 10 on the camera matrix and
// 0.05 on the distortion vector); the ones here are tighter.
TEST(IntrinsicCalibrationTest, OpenCvSampleChessboardMatchesPublishedFigures) {
  MOCAP_SHARED_DATA_OR_SKIP(dir, "opencv_chessboard");
  std::vector<fs::path> images;
  for (int i : {1, 2, 3, 4, 5, 6, 7, 8, 9, 11, 12, 13, 14}) {
    images.push_back(dir / ((i < 10 ? "left0" : "left") + std::to_string(i) + ".jpg"));
  }
  auto pattern = ParseCalibrationPattern("chessboard:9x6", 1000.0);  // square size 1 (m)
  ASSERT_TRUE(pattern.ok()) << pattern.status();
  ASSERT_EQ(pattern->square_m, 1.0);
  IntrinsicOptions options;  // window 5, flags 0
  ASSERT_EQ(options.corner_window_px, 5);
  ASSERT_FALSE(options.rational_model || options.fix_aspect_ratio || options.zero_tangential);
  // OpenCV's test rejects nothing; neither may this one.
  options.max_view_rms_px = 1e9;
  const auto result = CalibrateIntrinsics(images, *pattern, options);
  ASSERT_TRUE(result.ok()) << result.status();

  EXPECT_EQ(result->views_used, 13);
  EXPECT_NEAR(result->rms_px, 0.196334638034, 0.01);
  const PinholeIntrinsics& k = result->model.intrinsics();
  EXPECT_NEAR(k.fx_px, 532.80992189, 1.0);
  EXPECT_NEAR(k.fy_px, 532.93346422, 1.0);
  EXPECT_NEAR(k.cx_px, 342.4952186, 1.0);
  EXPECT_NEAR(k.cy_px, 233.8879292, 1.0);
  const Distortion& d = result->model.distortion();
  EXPECT_NEAR(d.k1, -0.281325576, 0.01);
  EXPECT_NEAR(d.k2, 0.0291130406, 0.01);
  EXPECT_NEAR(d.p1, 0.00121234330, 0.001);
  EXPECT_NEAR(d.p2, -0.000140825372, 0.001);
  EXPECT_NEAR(d.k3, 0.154865844, 0.01);
  EXPECT_EQ(d.k4, 0.0);
  EXPECT_EQ(result->model.width_px(), 640);
  EXPECT_EQ(result->model.height_px(), 480);

  ASSERT_EQ(result->views.size(), 13u);
  double sum_sq = 0.0;
  for (const ViewReport& view : result->views) {
    EXPECT_TRUE(view.pattern_found) << view.image;
    EXPECT_FALSE(view.rejected) << view.image;
    EXPECT_EQ(view.corners, 54) << view.image;
    // OpenCV's order on a 9x6 board follows its colours: nothing to reorder.
    EXPECT_EQ(view.reason, "") << view.image;
    EXPECT_GT(view.rms_px, 0.0);
    EXPECT_LT(view.rms_px, 0.5) << view.image;
    sum_sq += view.rms_px * view.rms_px * 54;
  }
  // Per-view errors are consistent with the overall RMS (equal point counts).
  EXPECT_NEAR(std::sqrt(sum_sq / (13 * 54)), result->rms_px, 1e-4);

  // The default thresholds keep every one of these good views too.
  const auto defaults = CalibrateIntrinsics(images, *pattern);
  ASSERT_TRUE(defaults.ok()) << defaults.status();
  EXPECT_EQ(defaults->views_used, 13);
}

TEST(IntrinsicCalibrationTest, RecoversKnownCameraFromRenderedCharucoViews) {
  const fs::path dir = TempDir("charuco");
  auto pattern = ParseCalibrationPattern("charuco:5x7:DICT_4X4_50", 40.0);
  ASSERT_TRUE(pattern.ok()) << pattern.status();
  EXPECT_EQ(pattern->kind, CalibrationPattern::Kind::kCharuco);

  // The board as OpenCV draws it: at this size, each square is exactly
  // kPixelsPerSquare pixels and board x, y (metres) run along the image's
  // u, v from the margin's edge (pixel kMargin - 0.5). The detected corners
  // of the drawing check that mapping (within the half pixel by which
  // cornerSubPix places corners of pixel-aligned squares).
  const cv::Ptr<cv::aruco::Dictionary> dictionary =
      cv::aruco::getPredefinedDictionary(cv::aruco::DICT_4X4_50);
  const cv::Ptr<cv::aruco::CharucoBoard> board =
      cv::aruco::CharucoBoard::create(5, 7, 0.04f, 0.03f, dictionary);
  constexpr int kPixelsPerSquare = 80, kMargin = 80;
  BoardTexture texture;
  board->draw(cv::Size(5 * kPixelsPerSquare + 2 * kMargin, 7 * kPixelsPerSquare + 2 * kMargin),
              texture.image, kMargin, 1);
  const double scale = kPixelsPerSquare / 0.04;
  texture.texture_from_board << scale, 0, kMargin - 0.5, 0, scale, kMargin - 0.5, 0, 0, 1;
  {
    std::vector<std::vector<cv::Point2f>> marker_corners;
    std::vector<int> marker_ids;
    cv::aruco::detectMarkers(texture.image, dictionary, marker_corners, marker_ids);
    std::vector<cv::Point2f> corners;
    std::vector<int> ids;
    cv::aruco::interpolateCornersCharuco(marker_corners, marker_ids, texture.image, board, corners,
                                         ids);
    ASSERT_EQ(ids.size(), 24u);  // (5-1) x (7-1)
    for (std::size_t k = 0; k < ids.size(); ++k) {
      const cv::Point3f& p = board->chessboardCorners[ids[k]];
      const Eigen::Vector3d mapped = texture.texture_from_board * Eigen::Vector3d(p.x, p.y, 1.0);
      EXPECT_NEAR(corners[k].x, mapped.x(), 0.6) << ids[k];
      EXPECT_NEAR(corners[k].y, mapped.y(), 0.6) << ids[k];
    }
  }
  Eigen::Vector3d centre_in_board = Eigen::Vector3d::Zero();
  for (const cv::Point3f& p : board->chessboardCorners)
    centre_in_board += Eigen::Vector3d(p.x, p.y, p.z);
  centre_in_board /= static_cast<double>(board->chessboardCorners.size());

  Distortion distortion;
  distortion.k1 = -0.08;
  const CameraModel camera(640, 480, {800.0, 803.0, 318.0, 243.5}, distortion);
  const RayGrid grid = MakeRayGrid(camera);
  // A ChArUco board may be partly out of view, so these reach the corners.
  const std::vector<ViewSpec> specs = {
      {0, 0, 90, 0, 0, 0.65},
      {38, 0, 88, 0.10, 0.07, 0.65},
      {-38, 0, 92, -0.10, 0.07, 0.65},
      {0, 38, 90, 0.10, -0.07, 0.65},
      {0, -38, 85, -0.10, -0.07, 0.65},
      {25, 25, 95, 0.12, 0.0, 0.68},
      {-25, 25, 80, -0.12, 0.0, 0.68},
      {25, -25, 100, 0.0, 0.09, 0.68},
      {-25, -25, 0, 0.0, -0.07, 0.75},
      {30, -30, 10, -0.08, 0.05, 0.72},
      {-30, 30, -10, 0.08, -0.05, 0.72},
      {0, 0, 45, 0.0, 0.0, 0.8},
  };
  cv::RNG rng(42);
  std::vector<fs::path> images;
  for (std::size_t i = 0; i < specs.size(); ++i) {
    const ViewSpec& s = specs[i];
    const RigidTransform cam_from_board =
        BoardPose(centre_in_board, {s.offset_x_m, s.offset_y_m, s.distance_m}, s.tilt_x_deg,
                  s.tilt_y_deg, s.turn_deg);
    images.push_back(dir / ("charuco" + std::to_string(i) + ".png"));
    WritePng(images.back(), RenderView(grid, cam_from_board, texture, 2.0, rng));
  }

  const auto result = CalibrateIntrinsics(images, *pattern);
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_EQ(result->views_used, static_cast<int>(specs.size()));
  EXPECT_LT(result->rms_px, 0.5);
  ExpectNear(result->model, camera, 0.005, 2.0);
  EXPECT_LT(MaxDistortionDifferencePx(result->model, camera), 0.5);
  for (const ViewReport& view : result->views) {
    EXPECT_TRUE(view.pattern_found) << view.image;
    EXPECT_GE(view.corners, 12) << view.image;
    EXPECT_EQ(view.reason, "") << view.image;
  }
  fs::remove_all(dir);
}

TEST_F(RenderedChessboard, RecoversKnownCamera) {
  const CameraModel camera = TestCamera();
  const std::vector<fs::path>& images = views_;
  auto pattern = ParseCalibrationPattern("chessboard:9x6", 30.0);
  ASSERT_TRUE(pattern.ok()) << pattern.status();
  const auto result = CalibrateIntrinsics(images, *pattern);
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_EQ(result->views_used, 8);
  EXPECT_LT(result->rms_px, 0.3);
  ExpectNear(result->model, camera, 0.005, 2.0);
  EXPECT_LT(MaxDistortionDifferencePx(result->model, camera), 0.5);
  EXPECT_EQ(result->termination, Termination::kConverged);
  EXPECT_THAT(result->BriefReport(), ::testing::StartsWith("8 of 8 views (0 rejected), RMS 0."));
  EXPECT_THAT(result->BriefReport(), HasSubstr(" px (converged); "));
  EXPECT_THAT(result->BriefReport(),
              HasSubstr(std::to_string(result->model.width_px()) + "x" +
                        std::to_string(result->model.height_px()) + " px, fx "));

  // The rational model solves too and says so in the coefficients it fills.
  IntrinsicOptions rational;
  rational.rational_model = true;
  const auto with_rational = CalibrateIntrinsics(images, *pattern, rational);
  ASSERT_TRUE(with_rational.ok()) << with_rational.status();
  EXPECT_LE(with_rational->rms_px, result->rms_px + 1e-6);
  EXPECT_NE(with_rational->model.distortion().k4, 0.0);

  // The other solver options reach OpenCV's flags.
  IntrinsicOptions constrained;
  constrained.fix_aspect_ratio = true;
  constrained.zero_tangential = true;
  const auto fixed = CalibrateIntrinsics(images, *pattern, constrained);
  ASSERT_TRUE(fixed.ok()) << fixed.status();
  EXPECT_EQ(fixed->model.intrinsics().fx_px, fixed->model.intrinsics().fy_px);
  EXPECT_EQ(fixed->model.distortion().p1, 0.0);
  EXPECT_EQ(fixed->model.distortion().p2, 0.0);
  EXPECT_NEAR(fixed->model.intrinsics().fx_px, 701.0, 0.005 * 701.0);
}

// A 9x6 board turned by a half turn is physically turned: its colours (one
// odd, one even side) fix the order and OpenCV follows them, so the check must
// leave that view alone (ordering by the image instead would wrongly flip it).
TEST_F(RenderedChessboard, HalfTurnedAsymmetricBoardKeepsItsOrder) {
  const fs::path dir = TempDir("half_turn");
  const CameraModel camera = TestCamera();
  ViewSpec turned = kChessboardViews[3];
  turned.turn_deg = 180.0;
  std::vector<RigidTransform> poses;
  std::vector<fs::path> images = views_;
  images[3] = RenderChessboardViews(dir, grid_, 9, 6, 0.03, {turned}, &poses).at(0);
  // OpenCV's corner 0 is the board's corner (0, 0) in the turned view too.
  {
    const cv::Mat grey = cv::imread(images[3].string(), cv::IMREAD_GRAYSCALE);
    std::vector<cv::Point2f> corners;
    ASSERT_TRUE(cv::findChessboardCorners(grey, cv::Size(9, 6), corners));
    const auto first = camera.Project(poses[0] * Eigen::Vector3d::Zero());
    ASSERT_TRUE(first.has_value());
    EXPECT_LT(std::hypot(corners[0].x - first->x(), corners[0].y - first->y()), 2.0);
  }
  auto pattern = ParseCalibrationPattern("chessboard:9x6", 30.0);
  ASSERT_TRUE(pattern.ok());
  const auto result = CalibrateIntrinsics(images, *pattern);
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_EQ(result->views_used, 8);
  for (const ViewReport& view : result->views) EXPECT_EQ(view.reason, "") << view.image;
  ExpectNear(result->model, camera, 0.005, 2.0);
  fs::remove_all(dir);
}

// On a symmetric board (8x6: both even) nothing fixes the order, and OpenCV's
// start corner follows the image, switching ends when the board is held near
// 90 degrees. Those views are reordered (reversed) to match the majority and
// still used; a mirrored or wrong reordering would show as a large error.
TEST_F(RenderedChessboard, SymmetricBoardOrderFlipIsReordered) {
  const fs::path dir = TempDir("flip");
  const CameraModel camera = TestCamera();
  std::vector<ViewSpec> specs = kChessboardViews;
  const std::vector<double> turns = {50, 55, 60, 65, 100, 70, 110, 45};
  for (std::size_t i = 0; i < specs.size(); ++i) specs[i].turn_deg = turns[i];
  std::vector<RigidTransform> poses;
  constexpr int kColumns = 8, kRows = 6;
  const auto images = RenderChessboardViews(dir, grid_, kColumns, kRows, 0.03, specs, &poses);

  // Truth: which views OpenCV orders from the board's corner (0, 0) and
  // which from its far corner. The minority are the flipped ones.
  std::vector<bool> from_origin;
  for (std::size_t i = 0; i < images.size(); ++i) {
    const cv::Mat grey = cv::imread(images[i].string(), cv::IMREAD_GRAYSCALE);
    std::vector<cv::Point2f> corners;
    ASSERT_TRUE(cv::findChessboardCorners(grey, cv::Size(kColumns, kRows), corners)) << images[i];
    const auto origin = camera.Project(poses[i] * Eigen::Vector3d::Zero());
    const auto far =
        camera.Project(poses[i] * Eigen::Vector3d((kColumns - 1) * 0.03, (kRows - 1) * 0.03, 0));
    ASSERT_TRUE(origin && far);
    const double to_origin = std::hypot(corners[0].x - origin->x(), corners[0].y - origin->y());
    const double to_far = std::hypot(corners[0].x - far->x(), corners[0].y - far->y());
    ASSERT_LT(std::min(to_origin, to_far), 2.0);
    from_origin.push_back(to_origin < to_far);
  }
  const long origin_count = std::count(from_origin.begin(), from_origin.end(), true);
  const bool majority = 2 * origin_count > static_cast<long>(from_origin.size());
  const long flipped =
      majority ? static_cast<long>(from_origin.size()) - origin_count : origin_count;
  // The scene is built so that OpenCV does flip some (else this test tests nothing).
  ASSERT_GE(flipped, 1);
  ASSERT_LE(flipped, 3);

  auto pattern = ParseCalibrationPattern("chessboard:8x6", 30.0);
  ASSERT_TRUE(pattern.ok());
  const auto result = CalibrateIntrinsics(images, *pattern);
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_EQ(result->views_used, 8);
  for (std::size_t i = 0; i < images.size(); ++i) {
    const ViewReport& view = result->views[i];
    EXPECT_FALSE(view.rejected) << view.image;
    EXPECT_LT(view.rms_px, 0.3) << view.image;
    if (from_origin[i] == majority) {
      EXPECT_EQ(view.reason, "") << view.image;
    } else {
      EXPECT_EQ(view.reason, "corner order flipped, reordered") << view.image;
    }
  }
  ExpectNear(result->model, camera, 0.005, 2.0);
  fs::remove_all(dir);
}

TEST_F(RenderedChessboard, ViewFromAnotherLensIsRejectedAndSolvedWithout) {
  const CameraModel camera = TestCamera();
  std::vector<fs::path> images = views_;
  // One more view, through a lens with strong pincushion distortion.
  const fs::path other_dir = TempDir("reject_other");
  const auto other = RenderChessboardViews(other_dir, MakeRayGrid(TestCamera(0.3, 0.0)), 9, 6, 0.03,
                                           {{10, -10, 4, -0.02, 0.0, 0.42}});
  images.insert(images.begin() + 2, other[0]);
  auto pattern = ParseCalibrationPattern("chessboard:9x6", 30.0);
  ASSERT_TRUE(pattern.ok());
  IntrinsicOptions options;
  options.max_view_rms_px = 0.4;
  const auto result = CalibrateIntrinsics(images, *pattern, options);
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_EQ(result->views_used, 8);
  const ViewReport& bad = result->views[2];
  EXPECT_TRUE(bad.pattern_found);
  EXPECT_TRUE(bad.rejected);
  EXPECT_THAT(bad.reason, ::testing::MatchesRegex("rms [0-9]+\\.[0-9][0-9] px"));
  EXPECT_EQ(bad.rms_px, 0.0);
  for (std::size_t i = 0; i < images.size(); ++i) {
    if (i != 2) {
      EXPECT_FALSE(result->views[i].rejected) << images[i];
    }
  }
  // The re-solve without it recovers the camera.
  EXPECT_LT(result->rms_px, 0.3);
  ExpectNear(result->model, camera, 0.005, 2.0);
  EXPECT_EQ(result->termination, Termination::kConverged);
  EXPECT_THAT(result->BriefReport(), ::testing::StartsWith("8 of 9 views (1 rejected), RMS "));

  // Rejection that leaves too few views is an error, not a weak solve.
  IntrinsicOptions strict = options;
  strict.min_views = 9;
  const auto too_strict = CalibrateIntrinsics(images, *pattern, strict);
  ASSERT_FALSE(too_strict.ok());
  EXPECT_EQ(too_strict.status().code(), ErrorCode::kInvalidArgument);
  EXPECT_THAT(too_strict.status().message(), HasSubstr("reprojection error above"));
  fs::remove_all(other_dir);
}

TEST_F(RenderedChessboard, ImageWithoutPatternIsReportedAndSkipped) {
  const fs::path dir = TempDir("no_pattern");
  std::vector<fs::path> images(views_.begin(), views_.begin() + 5);
  cv::Mat noise(480, 640, CV_8U);
  cv::RNG rng(7);
  rng.fill(noise, cv::RNG::UNIFORM, 0, 256);
  images.insert(images.begin() + 1, dir / "noise.png");
  WritePng(images[1], noise);
  images.push_back(dir / "blank.png");
  WritePng(images.back(), cv::Mat(480, 640, CV_8U, cv::Scalar(128)));

  auto pattern = ParseCalibrationPattern("chessboard:9x6", 30.0);
  ASSERT_TRUE(pattern.ok());
  const auto result = CalibrateIntrinsics(images, *pattern);
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_EQ(result->views_used, 5);
  ASSERT_EQ(result->views.size(), 7u);
  for (std::size_t i : {std::size_t{1}, std::size_t{6}}) {
    const ViewReport& view = result->views[i];
    EXPECT_EQ(view.image, images[i]);
    EXPECT_FALSE(view.pattern_found);
    EXPECT_EQ(view.reason, "no pattern");
    EXPECT_EQ(view.corners, 0);
    EXPECT_EQ(view.rms_px, 0.0);
  }
  EXPECT_TRUE(result->views[0].pattern_found);

  // The same images as a ChArUco board: no markers anywhere.
  auto charuco = ParseCalibrationPattern("charuco:5x7", 40.0);
  ASSERT_TRUE(charuco.ok());
  const auto none = CalibrateIntrinsics(images, *charuco);
  ASSERT_FALSE(none.ok());
  EXPECT_THAT(none.status().message(),
              HasSubstr("only 0 of 7 images show the charuco 5x7 pattern"));
  fs::remove_all(dir);
}

TEST_F(RenderedChessboard, BadInputGivesErrorsNamingTheFile) {
  const fs::path dir = TempDir("bad_input");
  const std::vector<fs::path> images(views_.begin(), views_.begin() + 3);
  auto pattern = ParseCalibrationPattern("chessboard:9x6", 30.0);
  ASSERT_TRUE(pattern.ok());

  std::vector<fs::path> missing = images;
  missing.push_back(dir / "missing.png");
  auto r = CalibrateIntrinsics(missing, *pattern);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), ErrorCode::kNotFound);
  EXPECT_THAT(r.status().message(), HasSubstr("missing.png"));

  std::vector<fs::path> garbage = images;
  garbage.insert(garbage.begin(), dir / "garbage.png");
  { std::ofstream(garbage[0]) << "not an image"; }
  r = CalibrateIntrinsics(garbage, *pattern);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), ErrorCode::kIoError);
  EXPECT_THAT(r.status().message(), HasSubstr("garbage.png"));

  std::vector<fs::path> sizes = images;
  sizes.push_back(dir / "small.png");
  WritePng(sizes.back(), cv::Mat(240, 320, CV_8U, cv::Scalar(128)));
  r = CalibrateIntrinsics(sizes, *pattern);
  ASSERT_FALSE(r.ok());
  EXPECT_THAT(r.status().message(), HasSubstr("small.png is 320x240 px"));

  // Two views with the pattern, one without: too few for min_views 3.
  std::vector<fs::path> few = {images[0], images[1], dir / "blank.png"};
  WritePng(few[2], cv::Mat(480, 640, CV_8U, cv::Scalar(200)));
  r = CalibrateIntrinsics(few, *pattern);
  ASSERT_FALSE(r.ok());
  EXPECT_THAT(r.status().message(),
              HasSubstr("only 2 of 3 images show the chessboard 9x6 pattern"));
  EXPECT_THAT(r.status().message(), HasSubstr("at least 3"));

  r = CalibrateIntrinsics({}, *pattern);
  EXPECT_FALSE(r.ok());

  // A wrong board size finds nothing.
  auto wrong = ParseCalibrationPattern("chessboard:7x5", 30.0);
  ASSERT_TRUE(wrong.ok());
  IntrinsicOptions one_view;
  one_view.min_views = 1;
  r = CalibrateIntrinsics(std::span(images).first(1), *wrong, one_view);
  ASSERT_FALSE(r.ok());
  EXPECT_THAT(r.status().message(), HasSubstr("only 0 of 1 images show the chessboard 7x5"));

  // Options and hand-made patterns are validated.
  IntrinsicOptions options;
  options.min_views = 0;
  EXPECT_FALSE(CalibrateIntrinsics(images, *pattern, options).ok());
  CalibrationPattern tiny = *pattern;
  tiny.columns = 2;
  EXPECT_FALSE(CalibrateIntrinsics(images, tiny).ok());
  fs::remove_all(dir);
}

TEST(IntrinsicCalibrationTest, ParsesPatternsAndRejectsMalformedOnes) {
  auto chess = ParseCalibrationPattern("chessboard:9x6", 25.0);
  ASSERT_TRUE(chess.ok()) << chess.status();
  EXPECT_EQ(chess->kind, CalibrationPattern::Kind::kChessboard);
  EXPECT_EQ(chess->columns, 9);
  EXPECT_EQ(chess->rows, 6);
  EXPECT_DOUBLE_EQ(chess->square_m, 0.025);

  auto charuco = ParseCalibrationPattern("charuco:5x7", 40.0);
  ASSERT_TRUE(charuco.ok()) << charuco.status();
  EXPECT_EQ(charuco->kind, CalibrationPattern::Kind::kCharuco);
  EXPECT_EQ(charuco->columns, 5);
  EXPECT_EQ(charuco->rows, 7);
  EXPECT_EQ(charuco->dictionary, "DICT_4X4_50");
  auto with_dict = ParseCalibrationPattern("charuco:8x11:DICT_5X5_100", 15.0);
  ASSERT_TRUE(with_dict.ok()) << with_dict.status();
  EXPECT_EQ(with_dict->dictionary, "DICT_5X5_100");
  EXPECT_EQ(with_dict->columns, 8);
  // 60 markers: too many for DICT_4X4_50, fine for DICT_4X4_100.
  EXPECT_THAT(ParseCalibrationPattern("charuco:11x11", 15.0).status().message(),
              HasSubstr("60 markers"));
  EXPECT_TRUE(ParseCalibrationPattern("charuco:11x11:DICT_4X4_100", 15.0).ok());

  for (const char* bad :
       {"chessboard", "chessboard:9", "chessboard:9x", "chessboard:x6", "chessboard:9x6x2",
        "chessboard:9x6:extra", "chessboard:2x6", "chessboard:-9x6", "charuco:5x7:NOPE",
        "charuco:5x7:DICT_4X4_50:more", "circle:3x3", "", "Chessboard:9x6", "charuco:11x11"}) {
    const auto parsed = ParseCalibrationPattern(bad, 25.0);
    ASSERT_FALSE(parsed.ok()) << bad;
    EXPECT_EQ(parsed.status().code(), ErrorCode::kInvalidArgument) << bad;
    EXPECT_THAT(parsed.status().message(), HasSubstr(std::string("'") + bad + "'")) << bad;
  }
  EXPECT_THAT(ParseCalibrationPattern("circle:3x3", 25.0).status().message(),
              HasSubstr("chessboard:"));
  EXPECT_THAT(ParseCalibrationPattern("charuco:5x7:NOPE", 25.0).status().message(),
              HasSubstr("NOPE"));
  for (double square_mm : {0.0, -25.0, std::nan(""), static_cast<double>(INFINITY)}) {
    const auto parsed = ParseCalibrationPattern("chessboard:9x6", square_mm);
    ASSERT_FALSE(parsed.ok()) << square_mm;
    EXPECT_THAT(parsed.status().message(), HasSubstr("square size")) << square_mm;
  }
}

}  // namespace
}  // namespace mocap::calib
