// How frames are stored as files, shared by every writer of frame folders
// (mocap capture --frames, mocap simulate) so ReplayFrameSource reads them
// all: one folder per camera, one PNG per frame.
#pragma once

#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include "mocap/capture/frame.h"
#include "mocap/core/ids.h"
#include "mocap/core/status.h"

namespace mocap::capture {

// The camera's folder name: its id with anything but [A-Za-z0-9._-]
// replaced by '_' (ids are free text: bus paths, serials).
std::string FrameFolderName(const CameraId& id);

// PNG bytes of a frame: 8-bit grey for GREY, 16-bit grey holding the values
// for Y10/Y16 (little-endian in memory). `compression` is zlib's level, 0-9.
Result<std::vector<unsigned char>> EncodeFramePng(std::span<const std::uint8_t> pixels,
                                                  const FrameFormat& format, int compression = 1);

// One row of a take's frames.csv (written by FrameRecorder and the take
// writer): a frame kept as an image.
struct FrameIndexEntry {
  CameraId camera;
  std::int64_t sequence = 0;           // the camera's frame counter
  double exposure_start_host_s = 0.0;  // from the take's start; NaN when unknown (FrameRecorder)
  double sensor_timestamp_s = 0.0;     // the camera's own clock
  double arrival_host_s = 0.0;         // from the take's start
  std::int64_t markers = 0;            // blobs found in it (simulator: markers in view)
  std::string image;                   // relative to the take folder; "" when not kept
  int line = 0;                        // in frames.csv, for messages
};

// <take_dir>/frames.csv, every row checked: numbers, sequences >= 0, image
// paths inside the take. Errors name frames.csv:line; NotFound when absent.
Result<std::vector<FrameIndexEntry>> ReadFrameIndex(const std::filesystem::path& take_dir);

}  // namespace mocap::capture
