// The plots of the paper report as drawing instructions: pixel geometry and
// colours in drawing order, which a rasteriser (OpenCV in the apps) paints
// over a white background. Pixel coordinates: x right, y down, (0, 0) the
// top-left corner.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "mocap/core/analysis/motion_library.h"
#include "mocap/core/analysis/recognition.h"

namespace mocap::analysis {

struct Colour {  // 8-bit sRGB, stored blue first as OpenCV images are
  std::uint8_t blue = 0;
  std::uint8_t green = 0;
  std::uint8_t red = 0;
  bool operator==(const Colour&) const = default;
};

struct Pixel {
  int x = 0;
  int y = 0;
};

struct Figure {
  struct Polyline {  // open, anti-aliased
    std::vector<Pixel> points;
    Colour colour;
    int thickness_px = 1;
  };
  struct Line {  // 8-connected, not anti-aliased
    Pixel from, to;
    Colour colour;
    int thickness_px = 1;
  };
  struct Box {  // filled, corners inclusive
    Pixel corner, opposite;
    Colour colour;
  };
  struct Text {  // Hershey simplex, anti-aliased, stroke 1 px
    std::string text;
    Pixel origin;  // left end of the baseline
    double scale = 0.45;
    Colour colour;
  };
  using Element = std::variant<Polyline, Line, Box, Text>;

  int width_px = 0;
  int height_px = 0;
  std::vector<Element> elements;  // in drawing order
};

// Symbol k's colour: golden-angle hues so that neighbouring symbols differ;
// black for kUnknownSymbol.
Colour SymbolColour(int symbol);
// Label `label`'s colour, by its index in `names`; grey when not there.
Colour LabelColour(const std::string& label, const std::vector<std::string>& names);

// The paper's Fig. 5: the part's trajectory (x, y, z each scaled to fit) over
// its first `max_frames` frames with the breakpoints and symbols of
// `sequence`. nullopt when fewer than 2 frames are shown.
std::optional<Figure> SegmentedTrajectoryFigure(const MotionTrajectories& motion,
                                                const SymbolSequence& sequence, int max_frames);

// The symbol table (Fig. 12): a row of labels, a row of the recognised
// labels, then one row of symbols per part over time, and a legend of
// `names` (the references).
Figure SymbolTableFigure(const MotionTrajectories& motion, const SymbolTable& table,
                         const Recognition& recognition, const std::vector<std::string>& names);

}  // namespace mocap::analysis
