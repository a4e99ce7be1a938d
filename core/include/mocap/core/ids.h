// Strongly typed ids, so a camera index cannot be passed as a segment index.
#pragma once

#include <compare>
#include <cstdint>
#include <functional>
#include <ostream>
#include <string>

namespace mocap {

template <typename Tag>
class Index {
 public:
  constexpr Index() = default;
  constexpr explicit Index(std::int32_t value) : value_(value) {}
  constexpr std::int32_t value() const { return value_; }
  constexpr bool valid() const { return value_ >= 0; }
  constexpr auto operator<=>(const Index&) const = default;

 private:
  std::int32_t value_ = -1;  // -1: none
};

template <typename Tag>
std::ostream& operator<<(std::ostream& os, Index<Tag> index) {
  return os << index.value();
}

// A camera's stable identity (bus path or serial), as rig files name it.
class CameraId {
 public:
  CameraId() = default;
  explicit CameraId(std::string id) : id_(std::move(id)) {}
  const std::string& str() const { return id_; }
  bool empty() const { return id_.empty(); }
  auto operator<=>(const CameraId&) const = default;

 private:
  std::string id_;
};

inline std::ostream& operator<<(std::ostream& os, const CameraId& id) {
  return os << id.str();
}

struct SegmentTag {};
struct FrameTag {};
struct MarkerTag {};
using SegmentIndex = Index<SegmentTag>;  // position in a Skeleton
using FrameIndex = Index<FrameTag>;      // row of a Motion (0-based)
using MarkerIndex = Index<MarkerTag>;

}  // namespace mocap

template <typename Tag>
struct std::hash<mocap::Index<Tag>> {
  std::size_t operator()(mocap::Index<Tag> i) const noexcept {
    return std::hash<std::int32_t>()(i.value());
  }
};
template <>
struct std::hash<mocap::CameraId> {
  std::size_t operator()(const mocap::CameraId& id) const noexcept {
    return std::hash<std::string>()(id.str());
  }
};
