// `mocap calibrate intrinsics` as a user runs it: OpenCV's sample chessboard
// photos through a quoted glob, the rig file and JSON it writes, and the
// errors a user can provoke (no file is written then).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <regex>
#include <string>

#include "mocap/calib/rig.h"
#include "mocap/testing/cli.h"
#include "mocap/testing/shared_data.h"

namespace {

namespace fs = std::filesystem;
using mocap::testing::CommandResult;
using mocap::testing::Mocap;
using mocap::testing::ShellQuote;
using ::testing::HasSubstr;

// OpenCV's figures for these 13 photos (../shared/data/MANIFEST.md).
constexpr double kPublishedRmsPx = 0.196334638034;
constexpr double kPublishedFxPx = 532.80992189;

TEST(CalibrateIntrinsicsCliTest, CalibratesOpenCvSampleFromAQuotedGlob) {
  MOCAP_SHARED_DATA_OR_SKIP(data, "opencv_chessboard");
  const fs::path dir = mocap::testing::ScratchDir("mocap_calibrate_intrinsics_cli_glob");
  const fs::path out = dir / "cam.yaml";
  const CommandResult run =
      Mocap("calibrate intrinsics --images " + ShellQuote(data / "left*.jpg") +
            " --pattern chessboard:9x6 --square-mm 25 --camera-id usb-1.4 -o " + ShellQuote(out));
  ASSERT_EQ(run.exit_code, 0) << run.output;

  // The per-view table: every image (sorted), its corners, error and status.
  std::size_t last = 0;
  for (const char* name : {"left01.jpg", "left02.jpg", "left09.jpg", "left11.jpg", "left14.jpg"}) {
    const std::size_t at = run.stdout_text.find(name);
    ASSERT_NE(at, std::string::npos) << name << "\n" << run.stdout_text;
    EXPECT_GT(at, last) << name;  // in sorted order
    last = at;
  }
  EXPECT_THAT(run.stdout_text, HasSubstr("corners"));
  EXPECT_THAT(run.stdout_text, HasSubstr("rms px"));
  const std::regex row(R"(left\d\d\.jpg\s+54\s+0\.\d{3}\s+used)");
  EXPECT_EQ(std::distance(std::sregex_iterator(run.stdout_text.begin(), run.stdout_text.end(), row),
                          std::sregex_iterator()),
            13)
      << run.stdout_text;
  EXPECT_THAT(run.stdout_text, HasSubstr("13 of 13 views"));

  const auto rig = mocap::calib::ReadRig(out);
  ASSERT_TRUE(rig.ok()) << rig.status();
  ASSERT_EQ(rig->cameras.size(), 1u);
  const auto& camera = rig->cameras[0];
  EXPECT_EQ(camera.id.str(), "usb-1.4");
  EXPECT_EQ(camera.model.width_px(), 640);
  EXPECT_EQ(camera.model.height_px(), 480);
  EXPECT_NEAR(camera.model.intrinsics().fx_px, kPublishedFxPx, 1.0);
  EXPECT_NEAR(camera.model.intrinsics().fy_px, 532.93346422, 1.0);
  EXPECT_NEAR(camera.model.distortion().k1, -0.281325576, 0.01);
  EXPECT_TRUE(camera.cam_from_world.translation_m().isZero());
  EXPECT_NEAR(camera.cam_from_world.rotation().w(), 1.0, 1e-12);
  ASSERT_TRUE(rig->quality.count("rms_reprojection_px"));
  EXPECT_NEAR(rig->quality.at("rms_reprojection_px"), kPublishedRmsPx, 0.01);
  EXPECT_EQ(rig->quality.at("views_used"), 13.0);
  EXPECT_EQ(rig->provenance.at("source"), "mocap calibrate intrinsics");
  EXPECT_EQ(rig->provenance.at("pattern"), "chessboard:9x6");
  EXPECT_EQ(rig->provenance.at("images"), "13");
  EXPECT_TRUE(std::regex_match(rig->provenance.at("created"),
                               std::regex(R"(\d{4}-\d\d-\d\dT\d\d:\d\d:\d\dZ)")))
      << rig->provenance.at("created");
  fs::remove_all(dir);
}

TEST(CalibrateIntrinsicsCliTest, JsonOutputParsesAndMatchesTheFile) {
  MOCAP_SHARED_DATA_OR_SKIP(data, "opencv_chessboard");
  const fs::path dir = mocap::testing::ScratchDir("mocap_calibrate_intrinsics_cli_json");
  const fs::path out = dir / "cam.yaml";
  // Files listed one by one (as an unquoted shell glob would give them).
  std::string images;
  for (const char* name : {"left01.jpg", "left02.jpg", "left03.jpg", "left04.jpg", "left05.jpg",
                           "left06.jpg", "left07.jpg", "left08.jpg", "left09.jpg", "left11.jpg",
                           "left12.jpg", "left13.jpg", "left14.jpg"}) {
    images += " " + ShellQuote(data / name);
  }
  const CommandResult run =
      Mocap("calibrate intrinsics --images" + images +
            " --pattern chessboard:9x6 --square-mm 25 --rational --json -o " + ShellQuote(out));
  ASSERT_EQ(run.exit_code, 0) << run.output;
  const auto json = nlohmann::json::parse(run.stdout_text, nullptr, /*allow_exceptions=*/false);
  ASSERT_FALSE(json.is_discarded()) << run.stdout_text;
  EXPECT_EQ(json.at("views_used"), 13);
  // The rational model fits at least as well as the published polynomial one.
  EXPECT_LT(json.at("rms_px").get<double>(), kPublishedRmsPx + 0.01);
  EXPECT_GT(json.at("rms_px").get<double>(), 0.1);
  EXPECT_NEAR(json.at("fx").get<double>(), kPublishedFxPx, 5.0);
  for (const char* key : {"fy", "cx", "cy"}) EXPECT_TRUE(json.at(key).is_number()) << key;
  for (const char* key : {"k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6"}) {
    EXPECT_TRUE(json.at("distortion").at(key).is_number()) << key;
  }
  ASSERT_EQ(json.at("views").size(), 13u);
  for (const auto& view : json.at("views")) {
    EXPECT_EQ(view.at("corners"), 54);
    EXPECT_EQ(view.at("used"), true);
    EXPECT_EQ(view.at("pattern_found"), true);
    EXPECT_GT(view.at("rms_px").get<double>(), 0.0);
  }
  const auto rig = mocap::calib::ReadRig(out);
  ASSERT_TRUE(rig.ok()) << rig.status();
  EXPECT_DOUBLE_EQ(rig->cameras.at(0).model.intrinsics().fx_px, json.at("fx").get<double>());
  EXPECT_NE(rig->cameras.at(0).model.distortion().k4, 0.0);
  EXPECT_EQ(rig->cameras.at(0).id.str(), "camera");  // the default id
  fs::remove_all(dir);
}

TEST(CalibrateIntrinsicsCliTest, GlobMatchingNothingFailsAndWritesNothing) {
  const fs::path dir = mocap::testing::ScratchDir("mocap_calibrate_intrinsics_cli_none");
  const fs::path out = dir / "cam.yaml";
  const std::string glob = (dir / "nothing*.png").string();
  const CommandResult run = Mocap("calibrate intrinsics --images " + ShellQuote(glob) +
                                  " --pattern chessboard:9x6 --square-mm 25 -o " + ShellQuote(out));
  EXPECT_EQ(run.exit_code, 1) << run.output;
  EXPECT_THAT(run.stderr_text, HasSubstr("mocap calibrate intrinsics: error:"));
  EXPECT_THAT(run.stderr_text, HasSubstr(glob));
  EXPECT_FALSE(fs::exists(out));
  fs::remove_all(dir);
}

TEST(CalibrateIntrinsicsCliTest, ImagesWithoutAPatternFailAndLeaveTheOldFile) {
  const fs::path dir = mocap::testing::ScratchDir("mocap_calibrate_intrinsics_cli_blank");
  cv::RNG rng(3);
  for (int i = 0; i < 4; ++i) {
    cv::Mat image(240, 320, CV_8U);
    if (i % 2 == 0) {
      rng.fill(image, cv::RNG::UNIFORM, 0, 256);
    } else {
      image.setTo(cv::Scalar(40 + 50 * i));
    }
    ASSERT_TRUE(cv::imwrite((dir / ("img" + std::to_string(i) + ".png")).string(), image));
  }
  const fs::path out = dir / "cam.yaml";
  CommandResult run = Mocap("calibrate intrinsics --images " + ShellQuote(dir / "img?.png") +
                            " --pattern chessboard:9x6 --square-mm 25 -o " + ShellQuote(out));
  EXPECT_EQ(run.exit_code, 1) << run.output;
  EXPECT_THAT(run.stderr_text, HasSubstr("mocap calibrate intrinsics: error:"));
  EXPECT_THAT(run.stderr_text, HasSubstr("only 0 of 4 images show the chessboard 9x6 pattern"));
  EXPECT_FALSE(fs::exists(out));

  // A previous file survives a failed run untouched.
  { std::ofstream(out) << "previous\n"; }
  run = Mocap("calibrate intrinsics --images " + ShellQuote(dir / "*.png") +
              " --pattern charuco:5x7 --square-mm 40 --json -o " + ShellQuote(out));
  EXPECT_EQ(run.exit_code, 1) << run.output;
  EXPECT_EQ(run.stdout_text, "");
  EXPECT_EQ(mocap::testing::ReadFileText(out), "previous\n");
  fs::remove_all(dir);
}

TEST(CalibrateIntrinsicsCliTest, BadArgumentsAreErrorsNamingTheValue) {
  const fs::path dir = mocap::testing::ScratchDir("mocap_calibrate_intrinsics_cli_args");
  const fs::path out = dir / "cam.yaml";
  const std::string tail = " -o " + ShellQuote(out);
  struct Case {
    std::string args, message;
  };
  const fs::path missing = dir / "missing.png";
  for (const Case& c : std::vector<Case>{
           {"--images " + ShellQuote(missing) + " --pattern chessboard:9x6 --square-mm 25",
            "missing.png"},
           {"--images a.png --pattern circle:3x3 --square-mm 25", "circle:3x3"},
           {"--images a.png --pattern charuco:5x7:NOPE --square-mm 25", "NOPE"},
           {"--images a.png --pattern chessboard:9x6 --square-mm 0", "square size"},
           {"--images " + ShellQuote(dir / "*" / "x.png") +
                " --pattern chessboard:9x6 --square-mm 25",
            "file name only"},
       }) {
    const CommandResult run = Mocap("calibrate intrinsics " + c.args + tail);
    EXPECT_EQ(run.exit_code, 1) << c.args << "\n" << run.output;
    EXPECT_THAT(run.stderr_text, HasSubstr("mocap calibrate intrinsics: error:")) << c.args;
    EXPECT_THAT(run.stderr_text, HasSubstr(c.message)) << c.args;
    EXPECT_FALSE(fs::exists(out)) << c.args;
  }
  const CommandResult help = Mocap("calibrate intrinsics --help");
  EXPECT_EQ(help.exit_code, 0);
  for (const char* option : {"--images", "--pattern", "--square-mm", "--camera-id", "--rational",
                             "--json", "--out", "millimetres", "pixels"}) {
    EXPECT_THAT(help.stdout_text, HasSubstr(option));
  }
  fs::remove_all(dir);
}

}  // namespace
