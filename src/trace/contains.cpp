#include "contains.h"

#include <algorithm>
#include <clrt/clrt.h>
#include <cmath>
#include <vector>

namespace clrt {

namespace {

/// The directions: spread over the sphere, none along an axis or a diagonal, so that the
/// axis-aligned edges and faces of generated and CAD meshes are not met edge-on.
constexpr float kDirections[kContainsDirections][3] = {
    {0.48112f, 0.61803f, -0.62157f}, {-0.73205f, 0.41421f, 0.54110f}, {0.30277f, -0.86603f, 0.39765f},
    {-0.25019f, -0.35355f, -0.90139f}, {0.83255f, 0.14142f, 0.53519f},
};

/// Points per batch of rays: bounds the hit lists' memory.
constexpr size_t kPointsPerBatch = 1 << 16;

}  // namespace

void contains_points(Tracer& tracer, const float* points, size_t count, uint8_t* inside, const RayMasks& masks) {
  constexpr int kDirs = kContainsDirections;
  std::vector<RtRay> rays;
  std::vector<uint32_t> ray_masks;
  HitLists lists;
  std::vector<std::pair<uint32_t, int>> odd, votes;  // (instance, parity or votes) of one point
  for (size_t first = 0; first < count; first += kPointsPerBatch) {
    const size_t n = std::min(kPointsPerBatch, count - first);
    rays.resize(n * kDirs);
    for (size_t p = 0; p < n; ++p) {
      const float* x = points + 3 * (first + p);
      for (int d = 0; d < kDirs; ++d)
        rays[p * kDirs + d] = RtRay{x[0], x[1], x[2], 0.0f, kDirections[d][0], kDirections[d][1], kDirections[d][2], INFINITY};
    }
    RayMasks batch_masks = masks;
    if (masks.per_ray) {
      ray_masks.resize(n * kDirs);
      for (size_t p = 0; p < n; ++p) std::fill_n(ray_masks.begin() + p * kDirs, kDirs, masks.per_ray[first + p]);
      batch_masks.per_ray = ray_masks.data();
    }
    tracer.all(RaySpan(rays.data(), rays.size()), SIZE_MAX, true, batch_masks, lists);
    for (size_t p = 0; p < n; ++p) {
      votes.clear();
      for (int d = 0; d < kDirs; ++d) {
        const size_t r = p * kDirs + d;
        odd.clear();
        for (uint64_t h = lists.first[r]; h < lists.first[r + 1]; ++h) {
          const uint32_t id = lists.hits[h].instance_id;
          auto it = std::find_if(odd.begin(), odd.end(), [id](const auto& e) { return e.first == id; });
          if (it == odd.end())
            odd.emplace_back(id, 1);
          else
            it->second ^= 1;
        }
        for (const auto& e : odd) {
          if (!e.second) continue;
          auto it = std::find_if(votes.begin(), votes.end(), [&e](const auto& v) { return v.first == e.first; });
          if (it == votes.end())
            votes.emplace_back(e.first, 1);
          else
            it->second++;
        }
      }
      inside[first + p] = std::any_of(votes.begin(), votes.end(), [](const auto& v) { return 2 * v.second > kDirs; });
    }
  }
}

}  // namespace clrt
