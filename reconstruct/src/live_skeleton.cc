#include "mocap/reconstruct/live_skeleton.h"

#include <utility>

#include "mocap/calib/geometry.h"

namespace mocap::reconstruct {

LiveSkeleton::LiveSkeleton(MarkerSet set) : set_(std::move(set)) {
  const auto& segments = set_.skeleton.segments();
  world_from_segment_base_.resize(segments.size());
  for (std::size_t i = 0; i < segments.size(); ++i) {  // parents first
    const Segment& segment = segments[i];
    world_from_segment_base_[i] =
        segment.parent.valid()
            ? world_from_segment_base_[segment.parent.value()] * segment.parent_from_segment_base
            : segment.parent_from_segment_base;
    if (segment.parent.valid()) bones_.emplace_back(segment.parent.value(), static_cast<int>(i));
  }
  markers_by_segment_ = set_.MarkersBySegment();
}

void LiveSkeleton::Solve(const LabelledFrame& frame,
                         std::vector<std::optional<Eigen::Vector3d>>* joints_in_world) {
  const std::size_t count = world_from_segment_base_.size();
  point_of_marker_.assign(set_.markers.size(), -1);
  for (std::size_t p = 0; p < frame.labels.size() && p < frame.points.size(); ++p) {
    const int label = frame.labels[p];
    if (label >= 0 && label < set_.num_markers()) point_of_marker_[label] = static_cast<int>(p);
  }
  world_from_segment_.assign(count, std::nullopt);
  joints_in_world->assign(count, std::nullopt);
  const auto& segments = set_.skeleton.segments();
  for (std::size_t s = 0; s < count; ++s) {
    model_.clear();
    seen_.clear();
    for (int marker : markers_by_segment_[s]) {
      if (point_of_marker_[marker] < 0) continue;
      // The marker where the base pose puts it, and where it is now.
      model_.push_back(world_from_segment_base_[s] * set_.markers[marker].offset_in_segment_m);
      seen_.push_back(frame.points[point_of_marker_[marker]].position_in_world_m);
    }
    std::optional<calib::Similarity> fit;
    if (model_.size() >= 3) fit = calib::AlignPoints(model_, seen_, /*with_scale=*/false);
    if (fit) {
      // world_now_from_world_base, applied to the segment's base pose.
      world_from_segment_[s] = fit->rigid * world_from_segment_base_[s];
    } else if (segments[s].parent.valid() && world_from_segment_[segments[s].parent.value()]) {
      world_from_segment_[s] =
          *world_from_segment_[segments[s].parent.value()] * segments[s].parent_from_segment_base;
    }
    if (world_from_segment_[s]) (*joints_in_world)[s] = world_from_segment_[s]->translation_m();
  }
}

}  // namespace mocap::reconstruct
