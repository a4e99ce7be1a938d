// The station's JSON messages for the page (docs/live-protocol.md): hello
// (the rig, the marker names, the bones), the takes in the sessions folder,
// a reconstructed take's playback data and the latency histogram.
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "mocap/calib/rig.h"
#include "mocap/core/status.h"
#include "mocap/reconstruct/marker_set.h"

namespace mocap::live {

// Text of a message; bytes that are not UTF-8 (a driver's error, a path)
// become U+FFFD instead of throwing.
std::string DumpJson(const nlohmann::json& message);

nlohmann::json RigJson(const calib::Rig& rig);

// hello.marker_names, segment_names and bones from the marker set (empty
// without one).
void AddMarkerSetJson(const reconstruct::MarkerSet* set, nlohmann::json* hello);

// Takes: the folders of `sessions_dir` holding a recording (detections.bin),
// not starting with '.', sorted by name.
nlohmann::json TakesJson(const std::filesystem::path& sessions_dir);

// The take's reconstructed markers (take.c3d) as playback.json.
Result<std::string> PlaybackJson(const std::filesystem::path& take_dir, const std::string& take);

// Edges 0, 50, 100, ... 1000 us and beyond; counts per bin.
nlohmann::json LatencyHistogramJson(const std::vector<double>& latencies_us);

}  // namespace mocap::live
