#include "mocap/reconstruct/marker_file_info.h"

#include <gtest/gtest.h>

#include <limits>

namespace mocap::reconstruct {
namespace {

TEST(MarkerFileInfoTest, MissingFractionCountsSamplesWithoutPosition) {
  MarkerTrajectories t = MakeEmptyTrajectories({"a", "b"}, 100.0, 2);
  EXPECT_DOUBLE_EQ(MissingFraction(t), 1.0);
  t.At(0, 0) = {0.1, 0.2, 0.3};
  t.At(1, 1) = {0.1, 0.2, 0.3};
  t.At(1, 0) = {0.1, std::numeric_limits<double>::quiet_NaN(), 0.3};  // one NaN: missing
  EXPECT_DOUBLE_EQ(MissingFraction(t), 0.5);
  EXPECT_DOUBLE_EQ(MissingFraction(MarkerTrajectories{}), 0.0);
}

TEST(MarkerFileInfoTest, FormatFollowsTheExtensionInAnyCase) {
  EXPECT_EQ(MarkerFileFormatOf("walk.trc"), MarkerFileFormat::kTrc);
  EXPECT_EQ(MarkerFileFormatOf("dir.x/WALK.C3d"), MarkerFileFormat::kC3d);
  EXPECT_EQ(MarkerFileFormatOf("walk.htr"), std::nullopt);
  EXPECT_EQ(MarkerFileFormatOf("trc"), std::nullopt);
}

TEST(MarkerFileInfoTest, ConvertedFilesKeepMetresAndCentimetresElseMillimetres) {
  EXPECT_EQ(ConvertedMarkerFileUnit("m"), LengthUnit::kMetre);
  EXPECT_EQ(ConvertedMarkerFileUnit("cm"), LengthUnit::kCentimetre);
  EXPECT_EQ(ConvertedMarkerFileUnit("mm"), LengthUnit::kMillimetre);
  EXPECT_EQ(ConvertedMarkerFileUnit("in"), LengthUnit::kMillimetre);
  EXPECT_EQ(ConvertedMarkerFileUnit("furlong"), LengthUnit::kMillimetre);
}

}  // namespace
}  // namespace mocap::reconstruct
