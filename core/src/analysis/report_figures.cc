#include "mocap/core/analysis/report_figures.h"

#include <algorithm>
#include <cmath>

namespace mocap::analysis {
namespace {

// HSV with 8-bit hue in half degrees (0..179), saturation and value 0..255,
// to 8-bit colour, computed as OpenCV's cvtColor(COLOR_HSV2BGR) does (in
// float, rounded half to even) so that the plots keep their colours.
Colour HsvToColour(std::uint8_t hue, std::uint8_t saturation, std::uint8_t value) {
  const float s = saturation * (1.0f / 255.0f);
  const float v = value * (1.0f / 255.0f);
  float b = v, g = v, r = v;
  if (s != 0.0f) {
    static constexpr int kSectorData[6][3] = {{1, 3, 0}, {1, 0, 2}, {3, 0, 1},
                                              {0, 2, 1}, {0, 1, 3}, {2, 1, 0}};
    float h = std::fmod(hue * (6.0f / 180.0f), 6.0f);
    int sector = static_cast<int>(std::floor(h));
    h -= static_cast<float>(sector);
    if (sector < 0 || sector >= 6) {
      sector = 0;
      h = 0.0f;
    }
    const float tab[4] = {v, v * (1.0f - s), v * (1.0f - s * h), v * (1.0f - s * (1.0f - h))};
    b = tab[kSectorData[sector][0]];
    g = tab[kSectorData[sector][1]];
    r = tab[kSectorData[sector][2]];
  }
  auto byte = [](float x) {
    return static_cast<std::uint8_t>(std::clamp<long>(std::lrint(x * 255.0f), 0, 255));
  };
  return {byte(b), byte(g), byte(r)};
}

constexpr Colour kBlack{0, 0, 0};

}  // namespace

Colour SymbolColour(int symbol) {
  if (symbol == kUnknownSymbol) return kBlack;
  // Golden-angle hues: neighbouring symbols get distinct colours.
  const double hue = std::fmod(symbol * 137.508, 360.0) / 2.0;
  return HsvToColour(static_cast<std::uint8_t>(std::clamp<long>(std::lrint(hue), 0, 255)), 200,
                     230);
}

Colour LabelColour(const std::string& label, const std::vector<std::string>& names) {
  for (std::size_t i = 0; i < names.size(); ++i) {
    if (names[i] == label) return SymbolColour(static_cast<int>(i) * 3 + 1);
  }
  return {60, 60, 60};
}

std::optional<Figure> SegmentedTrajectoryFigure(const MotionTrajectories& motion,
                                                const SymbolSequence& sequence, int max_frames) {
  const PointSequence& p = motion.parts[static_cast<int>(sequence.part)];
  const int n = std::min<int>(static_cast<int>(p.rows()), max_frames);
  if (n < 2) return std::nullopt;
  const int width = 1400, height = 520, left = 60, top = 40, plot_h = 420;
  Figure figure{width, height, {}};
  const double x_scale = static_cast<double>(width - left - 20) / (n - 1);
  const Colour axis_colours[3] = {{40, 40, 200}, {40, 160, 40}, {200, 80, 40}};
  for (int axis = 0; axis < 3; ++axis) {
    const double lo = p.col(axis).head(n).minCoeff();
    const double hi = p.col(axis).head(n).maxCoeff();
    const double span = std::max(1e-9, hi - lo);
    Figure::Polyline line{{}, axis_colours[axis], 2};
    for (int f = 0; f < n; ++f) {
      line.points.push_back({left + static_cast<int>(f * x_scale),
                             top + plot_h - static_cast<int>((p(f, axis) - lo) / span * plot_h)});
    }
    figure.elements.emplace_back(std::move(line));
  }
  for (std::size_t k = 0; k < sequence.segments.size(); ++k) {
    const FrameRange& r = sequence.segments[k];
    if (r.begin >= n) break;
    const int x = left + static_cast<int>(r.begin * x_scale);
    figure.elements.emplace_back(Figure::Line{{x, top}, {x, top + plot_h}, {150, 150, 150}, 1});
    const std::string symbol =
        sequence.symbols[k] == kUnknownSymbol ? "?" : std::to_string(sequence.symbols[k]);
    const int mid = left + static_cast<int>((r.begin + std::min(r.end, n)) / 2.0 * x_scale);
    figure.elements.emplace_back(
        Figure::Text{symbol, {mid - 6, top - 10}, 0.45, SymbolColour(sequence.symbols[k])});
  }
  figure.elements.emplace_back(
      Figure::Text{std::string(BodyPartName(sequence.part)) + " of " + motion.name +
                       " (x red, y green, z blue, each scaled to fit; lines: breakpoints; "
                       "numbers: symbols)",
                   {left, height - 20},
                   0.5,
                   kBlack});
  return figure;
}

Figure SymbolTableFigure(const MotionTrajectories& motion, const SymbolTable& table,
                         const Recognition& recognition, const std::vector<std::string>& names) {
  const int n = motion.num_frames;
  const int left = 130, row_h = 26, width = 1500;
  const int rows = static_cast<int>(table.parts.size()) + 2;
  Figure figure{width, rows * row_h + 50, {}};
  const double x_scale = static_cast<double>(width - left - 10) / n;
  auto band = [&](int row, int begin, int end, const Colour& colour) {
    figure.elements.emplace_back(
        Figure::Box{{left + static_cast<int>(begin * x_scale), row * row_h + 4},
                    {left + static_cast<int>(end * x_scale), row * row_h + row_h - 2},
                    colour});
  };
  auto caption = [&](int row, const std::string& text) {
    figure.elements.emplace_back(Figure::Text{text, {6, row * row_h + 18}, 0.45, kBlack});
  };
  caption(0, "labels");
  for (const LabelInterval& l : motion.labels) {
    band(0, l.frames.begin, l.frames.end, LabelColour(l.name, names));
  }
  caption(1, "recognised");
  for (const RecognizedInterval& i : recognition.intervals) {
    band(1, i.frames.begin, i.frames.end, LabelColour(i.label, names));
  }
  for (std::size_t p = 0; p < table.parts.size(); ++p) {
    const SymbolSequence& s = table.parts[p];
    caption(static_cast<int>(p) + 2, std::string(BodyPartName(s.part)));
    for (std::size_t k = 0; k < s.segments.size(); ++k) {
      band(static_cast<int>(p) + 2, s.segments[k].begin, s.segments[k].end,
           SymbolColour(s.symbols[k]));
    }
  }
  int x = left;
  for (const std::string& name : names) {
    figure.elements.emplace_back(
        Figure::Box{{x, rows * row_h + 20}, {x + 14, rows * row_h + 34}, LabelColour(name, names)});
    figure.elements.emplace_back(Figure::Text{name, {x + 18, rows * row_h + 32}, 0.45, kBlack});
    x += 30 + 9 * static_cast<int>(name.size());
  }
  figure.elements.emplace_back(
      Figure::Text{"grey: unknown or not a reference; black: unknown symbol",
                   {x + 20, rows * row_h + 32},
                   0.45,
                   kBlack});
  return figure;
}

}  // namespace mocap::analysis
