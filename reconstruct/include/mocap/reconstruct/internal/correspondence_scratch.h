// The scratch storage of FindMarkers (triangulation.h), kept between calls
// so that correspondence allocates nothing per frame set. Only the
// reconstruct module and its tests look inside.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <vector>

#include "mocap/reconstruct/triangulation.h"

namespace mocap::reconstruct {

struct CorrespondenceScratch {
  // Two rays of different cameras passing within the gate of each other.
  struct Edge {
    std::int32_t low = 0;   // ray index, the lower camera
    std::int32_t high = 0;  // ray index, the higher camera
  };
  std::vector<std::int32_t> by_camera;                       // free rays grouped by camera
  std::array<std::int32_t, kMaxCameras + 1> camera_begin{};  // per camera, into by_camera
  std::vector<Edge> edges;
  // Per ray.
  std::vector<Eigen::Vector3d> moments;         // origin x direction (Pluecker)
  std::vector<std::int32_t> neighbour_begin;    // + 1: into neighbours
  std::vector<std::int32_t> neighbours;         // edge partners, by increasing camera
  std::vector<std::int32_t> degree;             // fill counter, then free partners
  std::vector<double> nearest_angle2;           // angle^2 to the nearest candidate having it
  std::vector<std::int32_t> nearest_candidate;  // that candidate
  std::vector<int> ray_uses;                    // candidates (not gone) having it
  std::vector<std::uint8_t> claimed;            // gathered by an accepted candidate
  // Per candidate.
  std::vector<TriangulatedPoint> gathered;  // as first built
  // As it stands; without ghost suppression, finally the two-ray pairs.
  std::vector<TriangulatedPoint> candidates;
  std::vector<std::uint8_t> candidate_state;  // live, remnant, gone
  std::vector<std::uint8_t> composite;        // every ray shared with another
  std::vector<std::int32_t> order;            // heap of candidates, best on top
  // Pixel errors: every candidate ray's (the noise scale), one candidate's.
  std::vector<double> pixel_errors;
  std::vector<double> ray_pixel_errors;
};

}  // namespace mocap::reconstruct
