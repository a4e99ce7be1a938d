#include "mocap/core/analysis/listing.h"

#include <gtest/gtest.h>

#include <limits>

namespace mocap::analysis {
namespace {

SymbolSequence Sequence() {
  SymbolSequence s;
  s.part = BodyPart::kLeftWrist;
  s.segments = {{0, 5}, {4, 10}, {9, 12}};
  s.symbols = {3, kUnknownSymbol, 0};
  return s;
}

// One motion of 20 frames ("swing" 0-9, "lift" 10-19), one left-wrist part
// model with two segments and the arcs 3 -> 1 -> 0.
MotionLibrary SmallLibrary() {
  MotionTrajectories m;
  m.name = "take";
  m.num_frames = 20;
  m.frame_rate_hz = 10.0;
  m.parts[static_cast<int>(BodyPart::kLeftWrist)] = PointSequence::Zero(20, 3);
  m.labels = {{{0, 10}, "swing"}, {{10, 20}, "lift"}};
  PartModel part;
  part.part = BodyPart::kLeftWrist;
  part.threshold = 0.25;
  part.num_symbols = 4;
  part.segments = {{0, {0, 10}, 3}, {0, {9, 20}, 1}};
  part.transitions = {{{3, 1}, 2}, {{1, 0}, 1}};
  return MotionLibrary::FromParts({m}, DefaultLibraryOptions(), {part});
}

TEST(ListingTest, SymbolSequenceTextShowsUnknownAsQuestionMark) {
  EXPECT_EQ(SymbolSequenceText(Sequence()), "3 ? 0");
  EXPECT_EQ(SymbolSequenceText(SymbolSequence{}), "");
}

TEST(ListingTest, SymbolSequenceJsonHasInclusiveFramesWithTheOffset) {
  const nlohmann::json j = SymbolSequenceJson(Sequence(), 100);
  ASSERT_EQ(j.size(), 3u);
  EXPECT_EQ(j[0], (nlohmann::json{{"begin_frame", 100}, {"end_frame", 104}, {"symbol", 3}}));
  EXPECT_EQ(j[1]["symbol"], "?");
  EXPECT_EQ(j[2]["end_frame"], 111);
  EXPECT_TRUE(SymbolSequenceJson(SymbolSequence{}, 0).is_array());
}

TEST(ListingTest, PartModelsJsonSummarisesEachPart) {
  const nlohmann::json j = PartModelsJson(SmallLibrary());
  ASSERT_EQ(j.size(), 1u);
  EXPECT_EQ(j[0], (nlohmann::json{{"part", "left_wrist"},
                                  {"segments", 2},
                                  {"primitives", 4},
                                  {"threshold", 0.25},
                                  {"transitions", 2}}));
}

TEST(ListingTest, RecognitionJsonShiftsIntervalsAndBoundaries) {
  Recognition r;
  r.intervals = {{{0, 8}, "swing"}, {{8, 20}, "unknown"}};
  r.boundaries = {{7, 9}};
  const nlohmann::json j = RecognitionJson(r, 10);
  EXPECT_EQ(j["intervals"][1],
            (nlohmann::json{{"start_frame", 18}, {"end_frame", 29}, {"label", "unknown"}}));
  EXPECT_EQ(j["boundaries"][0], (nlohmann::json{{"start_frame", 17}, {"end_frame", 18}}));
  const nlohmann::json empty = RecognitionJson(Recognition{}, 0);
  EXPECT_TRUE(empty["intervals"].is_array() && empty["intervals"].empty());
  EXPECT_TRUE(empty["boundaries"].is_array() && empty["boundaries"].empty());
}

TEST(ListingTest, RepairTableUsesEachPartsTransitions) {
  const MotionLibrary library = SmallLibrary();
  SymbolTable table;
  table.parts = {Sequence()};
  RepairTable(library, &table);
  EXPECT_EQ(table.parts[0].symbols, (std::vector<int>{3, 1, 0}));
}

TEST(ListingTest, SearchHitLabelIsTheLabelAtTheMiddleFrame) {
  const MotionLibrary library = SmallLibrary();
  EXPECT_EQ(SearchHitLabel(library, {0, {0, 12}, 0.5}), "swing");  // middle frame 5
  EXPECT_EQ(SearchHitLabel(library, {0, {6, 20}, 0.5}), "lift");   // middle frame 12
  MotionTrajectories unlabelled;
  unlabelled.num_frames = 20;
  unlabelled.parts[static_cast<int>(BodyPart::kLeftWrist)] = PointSequence::Zero(20, 3);
  const MotionLibrary bare = MotionLibrary::FromParts({unlabelled}, DefaultLibraryOptions(), {});
  EXPECT_EQ(SearchHitLabel(bare, {0, {0, 12}, 0.5}), "");
}

}  // namespace
}  // namespace mocap::analysis
