#include "mocap/core/skeleton.h"

#include <cstdlib>
#include <iostream>

namespace mocap {

std::string_view AxisName(Axis axis) {
  switch (axis) {
    case Axis::kX:
      return "X";
    case Axis::kY:
      return "Y";
    case Axis::kZ:
      return "Z";
  }
  return "?";
}

Result<SegmentIndex> Skeleton::AddSegment(Segment segment) {
  if (segment.name.empty()) return InvalidArgumentError("segment name is empty");
  if (index_by_name_.count(segment.name) != 0) {
    return InvalidArgumentError("duplicate segment name '" + segment.name + "'");
  }
  if (segment.parent.valid() && segment.parent.value() >= size()) {
    return InvalidArgumentError("segment '" + segment.name +
                                "' has a parent that is not defined before it");
  }
  const SegmentIndex index(size());
  index_by_name_.emplace(segment.name, index.value());
  segments_.push_back(std::move(segment));
  return index;
}

const Segment& Skeleton::segment(SegmentIndex index) const {
  MOCAP_CHECK(index.valid() && index.value() < size(),
              "Skeleton::segment: index " + std::to_string(index.value()) + " out of range");
  return segments_[index.value()];
}

Segment& Skeleton::mutable_segment(SegmentIndex index) {
  return const_cast<Segment&>(std::as_const(*this).segment(index));
}

std::optional<SegmentIndex> Skeleton::Find(std::string_view name) const {
  auto it = index_by_name_.find(std::string(name));
  if (it == index_by_name_.end()) return std::nullopt;
  return SegmentIndex(it->second);
}

std::vector<SegmentIndex> Skeleton::Roots() const {
  std::vector<SegmentIndex> roots;
  for (int i = 0; i < size(); ++i) {
    if (!segments_[i].parent.valid()) roots.emplace_back(i);
  }
  return roots;
}

std::vector<SegmentIndex> Skeleton::Children(SegmentIndex index) const {
  std::vector<SegmentIndex> children;
  for (int i = 0; i < size(); ++i) {
    if (segments_[i].parent == index) children.emplace_back(i);
  }
  return children;
}

}  // namespace mocap
