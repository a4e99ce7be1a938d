#include "mocap/core/analysis/report_figures.h"

#include <gtest/gtest.h>

#include <set>
#include <tuple>

namespace mocap::analysis {
namespace {

template <typename T>
int Count(const Figure& figure) {
  int n = 0;
  for (const Figure::Element& e : figure.elements) n += std::holds_alternative<T>(e) ? 1 : 0;
  return n;
}

TEST(ReportFiguresTest, SymbolColoursAreOpenCvsHsvConversionOfGoldenAngleHues) {
  // Golden values: cv::cvtColor(COLOR_HSV2BGR) of hue round(137.508 k mod
  // 360 / 2), saturation 200, value 230 (OpenCV 4.6), which the plots used
  // before the figures moved out of the command.
  EXPECT_EQ(SymbolColour(0), (Colour{50, 50, 230}));
  EXPECT_EQ(SymbolColour(1), (Colour{104, 230, 50}));
  EXPECT_EQ(SymbolColour(2), (Colour{230, 50, 158}));
  EXPECT_EQ(SymbolColour(4), (Colour{230, 200, 50}));
  EXPECT_EQ(SymbolColour(kUnknownSymbol), (Colour{0, 0, 0}));
  std::set<std::tuple<int, int, int>> distinct;
  for (int s = 0; s < 10; ++s) {
    const Colour c = SymbolColour(s);
    distinct.insert({c.blue, c.green, c.red});
  }
  EXPECT_EQ(distinct.size(), 10u);
}

TEST(ReportFiguresTest, LabelColoursFollowTheNameIndexAndUnknownIsGrey) {
  const std::vector<std::string> names = {"jump", "squat"};
  EXPECT_EQ(LabelColour("jump", names), SymbolColour(1));
  EXPECT_EQ(LabelColour("squat", names), SymbolColour(4));
  EXPECT_EQ(LabelColour("unknown", names), (Colour{60, 60, 60}));
}

MotionTrajectories Wrist(int frames) {
  MotionTrajectories m;
  m.name = "take";
  m.num_frames = frames;
  PointSequence p(frames, 3);
  for (int f = 0; f < frames; ++f) p.row(f) << f, -f, 0.5 * f;
  m.parts[static_cast<int>(BodyPart::kLeftWrist)] = p;
  return m;
}

TEST(ReportFiguresTest, SegmentedTrajectoryDrawsAxesBreakpointsAndSymbols) {
  SymbolSequence s;
  s.part = BodyPart::kLeftWrist;
  s.segments = {{0, 40}, {39, 80}, {79, 100}};
  s.symbols = {2, kUnknownSymbol, 5};
  // Only the first 60 frames are shown: the third segment starts after them.
  auto figure = SegmentedTrajectoryFigure(Wrist(100), s, 60);
  ASSERT_TRUE(figure.has_value());
  EXPECT_EQ(figure->width_px, 1400);
  EXPECT_EQ(figure->height_px, 520);
  ASSERT_EQ(Count<Figure::Polyline>(*figure), 3);
  const auto& x = std::get<Figure::Polyline>(figure->elements[0]);
  ASSERT_EQ(x.points.size(), 60u);
  // x rises: from the bottom of the plot (y 460) at the left to its top (40).
  EXPECT_EQ(x.points.front().x, 60);
  EXPECT_EQ(x.points.front().y, 460);
  EXPECT_EQ(x.points.back().x, 60 + static_cast<int>(59 * (1320.0 / 59)));
  EXPECT_EQ(x.points.back().y, 40);
  EXPECT_EQ(std::get<Figure::Polyline>(figure->elements[1]).points.back().y, 460);  // y falls
  EXPECT_EQ(Count<Figure::Line>(*figure), 2);
  ASSERT_EQ(Count<Figure::Text>(*figure), 3);  // two symbols and the caption
  const auto& unknown = std::get<Figure::Text>(figure->elements[6]);
  EXPECT_EQ(unknown.text, "?");
  EXPECT_EQ(unknown.colour, SymbolColour(kUnknownSymbol));
  EXPECT_EQ(std::get<Figure::Text>(figure->elements.back()).text.rfind("left_wrist of take", 0),
            0u);
  EXPECT_FALSE(SegmentedTrajectoryFigure(Wrist(100), s, 1).has_value());
}

TEST(ReportFiguresTest, SymbolTableHasARowPerPartAndALegend) {
  MotionTrajectories m = Wrist(100);
  m.labels = {{{0, 50}, "jump"}};
  SymbolTable table;
  SymbolSequence s;
  s.part = BodyPart::kLeftWrist;
  s.segments = {{0, 50}, {49, 100}};
  s.symbols = {0, 1};
  table.parts = {s, s};
  Recognition r;
  r.intervals = {{{0, 60}, "jump"}, {{60, 100}, "unknown"}};
  const Figure figure = SymbolTableFigure(m, table, r, {"jump", "squat"});
  EXPECT_EQ(figure.width_px, 1500);
  EXPECT_EQ(figure.height_px, 4 * 26 + 50);
  // Bands: 1 label, 2 recognised, 2 x 2 symbols; legend: 2 swatches.
  EXPECT_EQ(Count<Figure::Box>(figure), 1 + 2 + 4 + 2);
  // Captions: labels, recognised, 2 parts; legend: 2 names and the note.
  EXPECT_EQ(Count<Figure::Text>(figure), 4 + 3);
  const auto& label_band = std::get<Figure::Box>(figure.elements[1]);
  EXPECT_EQ(label_band.corner.x, 130);
  EXPECT_EQ(label_band.opposite.x, 130 + static_cast<int>(50 * (1360.0 / 100)));
  EXPECT_EQ(label_band.colour, LabelColour("jump", {"jump", "squat"}));
}

}  // namespace
}  // namespace mocap::analysis
