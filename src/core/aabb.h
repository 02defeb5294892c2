#pragma once
#include <limits>

#include "vec.h"

namespace clrt {

/// Axis-aligned box in float; empty when min > max.
struct Aabb {
  Vec3 min{std::numeric_limits<float>::infinity(), std::numeric_limits<float>::infinity(),
           std::numeric_limits<float>::infinity()};
  Vec3 max{-std::numeric_limits<float>::infinity(), -std::numeric_limits<float>::infinity(),
           -std::numeric_limits<float>::infinity()};
  void grow(const Vec3& p) { min = vmin(min, p); max = vmax(max, p); }
  void grow(const Aabb& b) { min = vmin(min, b.min); max = vmax(max, b.max); }
  bool empty() const { return !(min.x <= max.x && min.y <= max.y && min.z <= max.z); }
  Vec3 extent() const { return max - min; }
  Vec3 center() const { return (min + max) * 0.5f; }
  /// Half the surface area (the SAH only needs ratios); 0 for an empty box.
  float half_area() const {
    if (empty()) return 0.0f;
    Vec3 e = extent();
    return e.x * e.y + e.y * e.z + e.z * e.x;
  }
  bool contains(const Aabb& b) const {
    return min.x <= b.min.x && min.y <= b.min.y && min.z <= b.min.z && max.x >= b.max.x &&
           max.y >= b.max.y && max.z >= b.max.z;
  }
};

/// A box the builders take: not empty, corners finite.
inline bool box_ok(const Aabb& b) { return !b.empty() && finite(b.min) && finite(b.max); }

}  // namespace clrt
