#include "mocap/core/analysis/paper_report.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

namespace mocap::analysis {
namespace {

constexpr double kRateHz = 60.0;

// A left wrist doing "swing" (1 Hz along x) then "lift" (0.7 Hz along y),
// each for `frames` frames.
MotionTrajectories SwingThenLift(const std::string& name, int frames, bool labelled) {
  MotionTrajectories m;
  m.name = name;
  m.source = name + ".htr";
  m.frame_rate_hz = kRateHz;
  m.num_frames = 2 * frames;
  PointSequence wrist(m.num_frames, 3);
  for (int f = 0; f < m.num_frames; ++f) {
    const double t = f / kRateHz;
    const bool swing = f < frames;
    wrist.row(f) << 0.2 + (swing ? 0.3 * std::sin(2 * std::numbers::pi * t) : 0.0),
        1.0 + (swing ? 0.0 : 0.25 * std::sin(2 * std::numbers::pi * 0.7 * t)), 0.1;
  }
  m.parts[static_cast<int>(BodyPart::kLeftWrist)] = wrist;
  if (labelled) m.labels = {{{0, frames}, "swing"}, {{frames, 2 * frames}, "lift"}};
  return m;
}

MotionLibrary Library(bool labelled) {
  LibraryOptions options = DefaultLibraryOptions();
  options.parts = {BodyPart::kLeftWrist};
  auto library = MotionLibrary::Build({SwingThenLift("train", 600, labelled)}, options);
  EXPECT_TRUE(library.ok()) << library.status();
  return std::move(library).value();
}

TEST(PaperReportTest, TablesRecognitionAndPlotsOfALabelledMotion) {
  const MotionLibrary library = Library(true);
  const MotionTrajectories test = SwingThenLift("test", 400, true);
  auto report = BuildPaperReport(library, test, "lib.db", "test.htr");
  ASSERT_TRUE(report.ok()) << report.status();
  const std::string& md = report->markdown;
  EXPECT_EQ(md.rfind("# The paper's experiments on our data\n\nLibrary: `lib.db` (1 motions); "
                     "held-out motion: `test.htr` (800 frames).",
                     0),
            0u);
  EXPECT_NE(md.find("## Table 1: clustering"), std::string::npos);
  EXPECT_NE(md.find("\n| left_wrist | "), std::string::npos);
  EXPECT_NE(md.find("## Table 2: automatic indexing"), std::string::npos);
  for (const char* method : {"| literal |", "| windowed-likelihood |", "| nearest-reference |"}) {
    EXPECT_NE(md.find(method), std::string::npos) << method;
  }
  const std::string plots =
      "\n## Plots\n\n![segmented trajectory](segmented_trajectory.png)\n\n"
      "![symbol table](symbol_table.png)\n";
  ASSERT_GE(md.size(), plots.size());
  EXPECT_EQ(md.substr(md.size() - plots.size()), plots);

  const nlohmann::json& j = report->json;
  EXPECT_EQ(j["db"], "lib.db");
  EXPECT_EQ(j["test"], "test.htr");
  ASSERT_EQ(j["table1"].size(), 1u);
  EXPECT_EQ(j["table1"][0]["part"], "left_wrist");
  EXPECT_EQ(j["table2"][0]["n_seg"].get<int>(),
            static_cast<int>(report->repaired.parts[0].symbols.size()));
  ASSERT_EQ(j["recognition"].size(), 3u);
  EXPECT_GT(j["recognition"]["nearest-reference"]["all_frames"].get<double>(), 0.8);
  EXPECT_EQ(j["recognition"]["nearest-reference"]["labelled_frames"], 800);

  // What the plots show: the nearest-reference recognition over every frame
  // and the table after repair (never more unknowns than Table 2's N_B says).
  ASSERT_FALSE(report->recognition.intervals.empty());
  EXPECT_EQ(report->recognition.intervals.front().frames.begin, 0);
  EXPECT_EQ(report->recognition.intervals.back().frames.end, 800);
  const SymbolSequence& repaired = report->repaired.parts[0];
  EXPECT_EQ(static_cast<int>(repaired.symbols.size()) - repaired.CountUnknown(),
            j["table2"][0]["n_b"].get<int>());
}

TEST(PaperReportTest, AnUnlabelledMotionHasNoRecognition) {
  auto report = BuildPaperReport(Library(true), SwingThenLift("test", 300, false), "a", "b");
  ASSERT_TRUE(report.ok()) << report.status();
  EXPECT_EQ(report->markdown.find("## Recognition"), std::string::npos);
  EXPECT_FALSE(report->json.contains("recognition"));
  EXPECT_TRUE(report->recognition.intervals.empty());
  EXPECT_FALSE(report->repaired.parts.empty());
}

TEST(PaperReportTest, ALibraryWithoutReferencesSaysSo) {
  auto report = BuildPaperReport(Library(false), SwingThenLift("test", 300, true), "a", "b");
  ASSERT_TRUE(report.ok()) << report.status();
  EXPECT_NE(report->markdown.find("The library has no labelled motions: nothing to recognise "
                                  "against."),
            std::string::npos);
  EXPECT_FALSE(report->json.contains("recognition"));
}

}  // namespace
}  // namespace mocap::analysis
