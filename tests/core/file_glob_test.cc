#include "mocap/core/file_glob.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

namespace mocap {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

TEST(FileGlobTest, WildcardsMatchTheWholeName) {
  EXPECT_TRUE(WildcardMatch("*.png", "view_01.png"));
  EXPECT_TRUE(WildcardMatch("view_??.png", "view_01.png"));
  EXPECT_TRUE(WildcardMatch("v*_*1.png", "view_01.png"));
  EXPECT_TRUE(WildcardMatch("*", ""));
  EXPECT_TRUE(WildcardMatch("a**b", "ab"));
  EXPECT_FALSE(WildcardMatch("*.png", "view_01.png.bak"));   // the whole name
  EXPECT_FALSE(WildcardMatch("view_?.png", "view_01.png"));  // ? is one character
  EXPECT_FALSE(WildcardMatch("view", "view_01.png"));
  EXPECT_FALSE(WildcardMatch("?", ""));
}

class FileGlobFolder : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("mocap_file_glob_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_ / "sub.png");  // a folder: never matched
    for (const char* name : {"b.png", "a.png", "c.jpg", "a10.png"})
      std::ofstream(dir_ / name) << "x";
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

TEST_F(FileGlobFolder, ExpandsToTheMatchingFilesSorted) {
  const auto found = ExpandFileGlob((dir_ / "*.png").string());
  ASSERT_TRUE(found.ok()) << found.status();
  EXPECT_EQ(found.value(),
            (std::vector<fs::path>{dir_ / "a.png", dir_ / "a10.png", dir_ / "b.png"}));
  const auto one = ExpandFileGlob((dir_ / "?.jpg").string());
  ASSERT_TRUE(one.ok()) << one.status();
  EXPECT_EQ(one.value(), std::vector<fs::path>{dir_ / "c.jpg"});
}

TEST_F(FileGlobFolder, ANameWithoutWildcardsIsTakenAsItIs) {
  const auto missing = ExpandFileGlob((dir_ / "missing.png").string());
  ASSERT_TRUE(missing.ok()) << missing.status();
  EXPECT_EQ(missing.value(), std::vector<fs::path>{dir_ / "missing.png"});
}

TEST_F(FileGlobFolder, NoMatchOrAWildcardFolderIsAnError) {
  const auto none = ExpandFileGlob((dir_ / "*.tif").string());
  ASSERT_FALSE(none.ok());
  EXPECT_EQ(none.status().code(), ErrorCode::kNotFound);
  EXPECT_THAT(none.status().message(), HasSubstr("no files match '"));
  EXPECT_THAT(none.status().message(), HasSubstr("*.tif'"));
  const auto in_folder = ExpandFileGlob((dir_ / "*" / "a.png").string());
  ASSERT_FALSE(in_folder.ok());
  EXPECT_EQ(in_folder.status().code(), ErrorCode::kInvalidArgument);
  EXPECT_THAT(in_folder.status().message(),
              HasSubstr("wildcards are supported in the file name only"));
  const auto no_folder = ExpandFileGlob((dir_ / "absent" / "*.png").string());
  ASSERT_FALSE(no_folder.ok());
  EXPECT_THAT(no_folder.status().message(), HasSubstr("cannot list its folder"));
}

}  // namespace
}  // namespace mocap
