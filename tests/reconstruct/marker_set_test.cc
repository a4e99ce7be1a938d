#include "mocap/reconstruct/marker_set.h"

#include <cmath>
#include <filesystem>
#include <limits>
#include <regex>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "mocap/core/kinematics.h"
#include "mocap/core/motion.h"
#include "mocap/simulators/performer.h"
#include "mocap/testing/command.h"
#include "mocap/testing/performer_scene.h"

namespace mocap::reconstruct {
namespace {

using ::testing::ContainsRegex;
using ::testing::HasSubstr;

MarkerSet PerformerSet() {
  const Skeleton skeleton = simulators::MakeDefaultSkeleton(1.75);
  auto performer = simulators::MakePerformer(skeleton, Axis::kZ);
  if (!performer.ok()) {
    ADD_FAILURE() << performer.status();
    return {};
  }
  return testing::MarkerSetFromPerformer(*performer, Axis::kZ);
}

// A small set whose segments have rotated base poses (the performer's are
// all world-aligned), an end site and a Y-up world.
MarkerSet RotatedSet() {
  MarkerSet set;
  set.name = "rotated \xc3\xa9tude";  // non-ASCII UTF-8 survives
  set.up_axis = Axis::kY;
  set.skeleton.set_bone_axis(Axis::kX);
  Segment root{"root", SegmentIndex(),
               RigidTransform(Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized())),
                              Eigen::Vector3d(0.1, 0.9, -0.2)),
               0.25, false};
  const SegmentIndex r = *set.skeleton.AddSegment(root);
  Segment arm{"arm", r,
              RigidTransform(Eigen::Quaterniond(Eigen::AngleAxisd(-1.1, Eigen::Vector3d::UnitZ())),
                             Eigen::Vector3d(0.0, 0.25, 0.0)),
              -0.3, false};
  const SegmentIndex a = *set.skeleton.AddSegment(arm);
  Segment tip{"arm end", a, RigidTransform::FromTranslation(Eigen::Vector3d(0.3, 0, 0)), 0.0, true};
  (void)*set.skeleton.AddSegment(tip);
  set.markers.push_back({"R1", r, Eigen::Vector3d(0.05, 0.0, 0.01), 0.014});
  set.markers.push_back({"R2", r, Eigen::Vector3d(-0.05, 0.02, 0.0), 0.0095});
  set.markers.push_back({"A1", a, Eigen::Vector3d(0.123456789, -1e-9, 0.0), 0.025});
  return set;
}

void ExpectSame(const MarkerSet& a, const MarkerSet& b) {
  EXPECT_EQ(a.name, b.name);
  EXPECT_EQ(a.up_axis, b.up_axis);
  EXPECT_EQ(a.skeleton.bone_axis(), b.skeleton.bone_axis());
  ASSERT_EQ(a.skeleton.size(), b.skeleton.size());
  for (int s = 0; s < a.skeleton.size(); ++s) {
    const Segment& x = a.skeleton.segment(SegmentIndex(s));
    const Segment& y = b.skeleton.segment(SegmentIndex(s));
    EXPECT_EQ(x.name, y.name);
    EXPECT_EQ(x.parent, y.parent) << x.name;
    EXPECT_EQ(x.end_site, y.end_site) << x.name;
    EXPECT_NEAR(x.bone_length_m, y.bone_length_m, 1e-15) << x.name;
    EXPECT_LT((x.parent_from_segment_base.translation_m() - y.parent_from_segment_base.translation_m())
                  .norm(),
              1e-15)
        << x.name;
    EXPECT_LT(x.parent_from_segment_base.rotation().angularDistance(
                  y.parent_from_segment_base.rotation()),
              1e-12)
        << x.name;
  }
  ASSERT_EQ(a.markers.size(), b.markers.size());
  for (std::size_t m = 0; m < a.markers.size(); ++m) {
    EXPECT_EQ(a.markers[m].name, b.markers[m].name);
    EXPECT_EQ(a.markers[m].segment, b.markers[m].segment) << a.markers[m].name;
    EXPECT_LT((a.markers[m].offset_in_segment_m - b.markers[m].offset_in_segment_m).norm(), 1e-15)
        << a.markers[m].name;
    EXPECT_NEAR(a.markers[m].diameter_m, b.markers[m].diameter_m, 1e-16) << a.markers[m].name;
  }
}

TEST(MarkerSet, PerformerSetRoundTrips) {
  const MarkerSet set = PerformerSet();
  ASSERT_EQ(set.num_markers(), 39);
  ASSERT_TRUE(ValidateMarkerSet(set).ok()) << ValidateMarkerSet(set);
  auto text = FormatMarkerSet(set);
  ASSERT_TRUE(text.ok()) << text.status();
  EXPECT_THAT(*text, HasSubstr("format: mocap-markerset"));
  EXPECT_THAT(*text, HasSubstr("version: 1"));
  EXPECT_THAT(*text, HasSubstr("units: mm"));
  EXPECT_THAT(*text, HasSubstr("parent: GLOBAL"));
  EXPECT_THAT(*text, HasSubstr("name: LASI"));
  EXPECT_THAT(*text, HasSubstr("diameter_mm: 14"));
  auto back = ParseMarkerSet(*text, "markerset.yaml");
  ASSERT_TRUE(back.ok()) << back.status();
  ExpectSame(set, *back);
  // And again: a second round trip changes nothing.
  auto again = ParseMarkerSet(*FormatMarkerSet(*back), "markerset.yaml");
  ASSERT_TRUE(again.ok()) << again.status();
  ExpectSame(*back, *again);
}

TEST(MarkerSet, RotatedPosesAndEndSitesRoundTrip) {
  const MarkerSet set = RotatedSet();
  auto text = FormatMarkerSet(set);
  ASSERT_TRUE(text.ok()) << text.status();
  auto back = ParseMarkerSet(*text, "set.yaml");
  ASSERT_TRUE(back.ok()) << back.status() << "\n" << *text;
  ExpectSame(set, *back);
  EXPECT_EQ(back->skeleton.segment(SegmentIndex(2)).name, "arm end");
}

TEST(MarkerSet, WritesAndReadsFiles) {
  const std::filesystem::path dir = testing::ScratchDir("marker_set_test");
  const std::filesystem::path path = dir / "markerset.yaml";
  const MarkerSet set = PerformerSet();
  ASSERT_TRUE(WriteMarkerSet(set, path).ok());
  auto back = ReadMarkerSet(path);
  ASSERT_TRUE(back.ok()) << back.status();
  ExpectSame(set, *back);
  EXPECT_EQ(ReadMarkerSet(dir / "missing.yaml").status().code(), ErrorCode::kNotFound);
  // A set that does not validate is not written, and the file stays.
  MarkerSet bad = set;
  bad.markers[3].diameter_m = 0.0;
  EXPECT_FALSE(WriteMarkerSet(bad, path).ok());
  EXPECT_TRUE(ReadMarkerSet(path).ok());
  std::filesystem::remove_all(dir);
}

TEST(MarkerSet, QueriesAgreeWithForwardKinematics) {
  const MarkerSet set = PerformerSet();
  EXPECT_EQ(set.FindMarker("LASI"), 9);
  EXPECT_EQ(set.FindMarker("RTOE"), 38);
  EXPECT_EQ(set.FindMarker("nope"), -1);
  // Base positions: the skeleton's base pose (core forward kinematics) times
  // each offset.
  const Motion base(set.skeleton, 1, 1.0);
  const auto world = ComputeWorldFromSegment(base, FrameIndex(0));
  const std::vector<Eigen::Vector3d> positions = set.BasePositionsM();
  ASSERT_EQ(positions.size(), set.markers.size());
  double smallest = std::numeric_limits<double>::infinity();
  for (std::size_t m = 0; m < set.markers.size(); ++m) {
    const Eigen::Vector3d expected =
        *world[set.markers[m].segment.value()] * set.markers[m].offset_in_segment_m;
    EXPECT_LT((positions[m] - expected).norm(), 1e-12) << set.markers[m].name;
    for (std::size_t o = 0; o < m; ++o) smallest = std::min(smallest, (positions[m] - positions[o]).norm());
  }
  EXPECT_DOUBLE_EQ(set.SmallestSpacingM(), smallest);
  EXPECT_GT(smallest, 0.02);  // markers do not touch
  // Markers by segment: every marker once, on its own segment.
  const auto by_segment = set.MarkersBySegment();
  ASSERT_EQ(static_cast<int>(by_segment.size()), set.skeleton.size());
  int total = 0;
  for (int s = 0; s < set.skeleton.size(); ++s) {
    for (const int m : by_segment[s]) {
      EXPECT_EQ(set.markers[m].segment.value(), s);
      ++total;
    }
  }
  EXPECT_EQ(total, set.num_markers());
  EXPECT_EQ(by_segment[set.skeleton.Find("Head")->value()].size(), 4u);
  MarkerSet one = set;
  one.markers.resize(1);
  EXPECT_TRUE(std::isinf(one.SmallestSpacingM()));
}

TEST(MarkerSet, ValidationNamesTheProblem) {
  const MarkerSet good = PerformerSet();
  EXPECT_TRUE(ValidateMarkerSet(good).ok());
  struct Case {
    std::function<void(MarkerSet&)> change;
    std::string message;
  } cases[] = {
      {[](MarkerSet& s) { s.markers.clear(); }, "no markers"},
      {[](MarkerSet& s) { s.skeleton = Skeleton(); }, "skeleton is empty"},
      {[](MarkerSet& s) { s.markers[5].name = s.markers[2].name; }, "'LBHD' appears twice"},
      {[](MarkerSet& s) { s.markers[5].name = ""; }, "empty name"},
      {[](MarkerSet& s) { s.markers[5].name = "bad\tname"; }, "not printable"},
      {[](MarkerSet& s) { s.markers[5].segment = SegmentIndex(99); }, "segment 99"},
      {[](MarkerSet& s) { s.markers[5].segment = SegmentIndex(); }, "segment -1"},
      {[](MarkerSet& s) { s.markers[5].offset_in_segment_m.x() = NAN; }, "non-finite offset"},
      {[](MarkerSet& s) { s.markers[5].diameter_m = -0.01; }, "positive diameter"},
  };
  for (const Case& c : cases) {
    MarkerSet set = good;
    c.change(set);
    const Status status = ValidateMarkerSet(set);
    EXPECT_FALSE(status.ok()) << c.message;
    EXPECT_THAT(status.message(), HasSubstr(c.message));
    EXPECT_FALSE(FormatMarkerSet(set).ok()) << c.message;
  }
}

std::string Replace(std::string text, const std::string& from, const std::string& to) {
  const auto at = text.find(from);
  if (at == std::string::npos) {
    ADD_FAILURE() << "missing " << from;
  } else {
    text.replace(at, from.size(), to);
  }
  return text;
}

// The 1-based line of the first occurrence of `needle` in `text`.
int LineOf(const std::string& text, const std::string& needle) {
  const auto at = text.find(needle);
  if (at == std::string::npos) return -1;
  return 1 + static_cast<int>(std::count(text.begin(), text.begin() + static_cast<long>(at), '\n'));
}

TEST(MarkerSet, BadFilesGiveFileLineErrors) {
  const std::string good = *FormatMarkerSet(PerformerSet());
  constexpr int kAnyLine = -1, kWholeFile = 0;
  struct Case {
    std::string text;
    std::string message;
    int line;  // the line the error names
  } cases[] = {
      {"markers: [", "invalid YAML", kAnyLine},
      {"just text", "expected a YAML mapping", kWholeFile},
      {Replace(good, "format: mocap-markerset", "format: mocap-rig"), "not a mocap marker-set file",
       LineOf(good, "format:")},
      {Replace(good, "version: 1", "version: 2"), "marker-set file version 2, this build reads 1",
       LineOf(good, "version: 1")},
      {Replace(good, "version: 1", "version: one"), "marker-set file version one",
       LineOf(good, "version: 1")},
      {Replace(good, "units: mm", "units: m"), "'units' must be 'mm'", LineOf(good, "units:")},
      {Replace(good, "up_axis: Z", "up_axis: W"), "'up_axis' must be X, Y or Z",
       LineOf(good, "up_axis:")},
      {Replace(good, "bone_axis: Z", "bone_axis: up"), "'bone_axis' must be X, Y or Z",
       LineOf(good, "bone_axis:")},
      {Replace(good, "{name: LASI, segment: Hips", "{name: LASI, segment: Pelvis"),
       "marker 'LASI': unknown segment 'Pelvis'", LineOf(good, "{name: LASI")},
      // The second of two names is the duplicate.
      {Replace(good, "{name: RASI", "{name: LASI"), "marker 'LASI' appears twice",
       LineOf(good, "{name: RASI")},
      {Replace(good, "name: Chest2", "name: Chest"), "segment 'Chest' appears twice",
       LineOf(good, "name: Chest2")},
      {Replace(good, "parent: Chest2", "parent: Chest3"), "unknown parent segment 'Chest3'",
       LineOf(good, "parent: Chest2")},
      {Replace(good, "diameter_mm: 14}", "diameter_mm: 0}"), "marker 'LFHD': 'diameter_mm' must be positive",
       LineOf(good, "{name: LFHD")},
      {Replace(good, "diameter_mm: 14}", "diameter_mm: .nan}"), "'diameter_mm' is out of range",
       LineOf(good, "{name: LFHD")},
      {Replace(good, "offset_in_segment_mm: [", "offset_in_segment_mm: [1, "),
       "'offset_in_segment_mm' must be a list of 3 numbers", LineOf(good, "{name: LFHD")},
      {Replace(good, "offset_in_segment_mm: [", "offset_in_segment_mm: [x"),
       "'offset_in_segment_mm' must hold numbers", LineOf(good, "{name: LFHD")},
      {Replace(good, "rotation_wxyz: [1, 0, 0, 0]", "rotation_wxyz: [1, 0, 0.5, 0]"),
       "segment 'Hips': 'rotation_wxyz' is not a unit quaternion", LineOf(good, "rotation_wxyz:")},
      {Replace(good, "translation_mm:", "translation:"), "segment 'Hips': missing 'translation_mm'",
       kAnyLine},
      {Replace(good, "bone_length_mm:", "bone_length:"), "missing 'bone_length_mm'", kAnyLine},
      {Replace(good, "end_site: false", "end_site: maybe"), "'end_site' must be true or false",
       LineOf(good, "end_site:")},
      {Replace(good, "{name: LASI", "{nom: LASI"), "marker 10: missing 'name'",
       LineOf(good, "{name: LASI")},
      {Replace(good, "markers:", "markers: []\nunused:"), "'markers' must be a non-empty list",
       LineOf(good, "markers:")},
  };
  for (const Case& c : cases) {
    auto set = ParseMarkerSet(c.text, "set.yaml");
    ASSERT_FALSE(set.ok()) << c.message;
    EXPECT_EQ(set.status().code(), ErrorCode::kParseError) << set.status();
    EXPECT_THAT(set.status().message(), HasSubstr(c.message)) << set.status();
    if (c.line == kAnyLine) {
      EXPECT_THAT(set.status().message(), ContainsRegex("^set\\.yaml:[0-9]+: ")) << set.status();
    } else if (c.line == kWholeFile) {
      EXPECT_THAT(set.status().message(), HasSubstr("set.yaml: ")) << set.status();
    } else {
      EXPECT_THAT(set.status().message(), HasSubstr("set.yaml:" + std::to_string(c.line) + ": "))
          << set.status();
    }
  }
}

}  // namespace
}  // namespace mocap::reconstruct
