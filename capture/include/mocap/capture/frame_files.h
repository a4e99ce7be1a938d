// How frames are stored as files, shared by every writer of frame folders
// (mocap capture --frames, mocap simulate) so ReplayFrameSource reads them
// all: one folder per camera, one PNG per frame.
#pragma once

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

}  // namespace mocap::capture
