// A simulated take's 2-D truth drawn over one of its frames, for looking
// at: the frame brightened to 8 bits, each true marker circled and named in
// green, optionally cropped to the markers, with a magnified inset of the
// largest marker and its true centre as a red cross.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "mocap/capture/frame_files.h"
#include "mocap/core/status.h"
#include "mocap/simulators/take_reader.h"

namespace mocap::simulators {

struct TruthOverlayOptions {
  double gain = 4.0;  // display brightness factor on the 8-bit scale, > 0
  int zoom = 8;       // magnification of the inset; 1 = no inset
  bool crop = false;  // only the region around the markers, magnified (up to x4)
};

// The entry of `frames` for `camera` with an image: the one with
// `sequence`, or for sequence < 0 the first with the most markers; nullptr
// when there is none.
const capture::FrameIndexEntry* ChooseOverlayFrame(
    const std::vector<capture::FrameIndexEntry>& frames, const std::string& camera,
    std::int64_t sequence);

// The rows of the take's truth_2d.csv for one frame of one camera.
Result<std::vector<TruthImagePoint>> ReadFrameTruth(const std::filesystem::path& take,
                                                    const std::string& camera,
                                                    std::int64_t sequence);

// The overlay of `truth` on the grey PNG `image` (8- or 16-bit, values of
// 16-bit images on a 10-bit scale), captioned with the camera and sequence,
// as PNG file bytes. Errors name the image.
Result<std::vector<std::uint8_t>> DrawTruthOverlay(const std::filesystem::path& image,
                                                   const std::string& camera, std::int64_t sequence,
                                                   const std::vector<TruthImagePoint>& truth,
                                                   const TruthOverlayOptions& options);

}  // namespace mocap::simulators
