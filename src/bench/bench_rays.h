#pragma once
/// The benchmark's ray sets (src/bench/bench.h, the public secondary_rays of clrt/bench.h):
/// camera rays and, from their closest hits, shadow rays to every light and one diffuse bounce.
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "world/world.h"
#include "render/render.h"
#include "trace/host_tracer.h"

namespace clrt {

/// The rays of one kind and the reference answers for them.
struct RaySet {
  std::string kind;  ///< camera, shadow, diffuse; shadow0 and diffuse0 without the offset
  std::vector<RtRay> rays;
  bool occlusion = false;
  std::vector<ExactHit> ref;     ///< closest-hit kinds
  std::vector<uint8_t> ref_occ;  ///< occlusion kinds
  /// Closest-hit secondary kinds: the (instance, primitive) each ray leaves, for self-hits.
  std::vector<std::pair<uint32_t, uint32_t>> origin;
  /// Secondary kinds: the index of the camera ray whose hit each ray leaves.
  std::vector<uint32_t> primary;
};

/// A reference hit as a float hit record.
RtHit to_hit(const ExactHit& e);

/// Secondary rays from the camera set's reference hits: shadow rays to every light and one
/// cosine-weighted diffuse bounce, leaving from the Waechter-Binder offset origin. With
/// `bare`, also the same rays from the surface point itself (shadow0, diffuse0), whose right
/// answers are those of the offset rays; their reference is filled in by the caller.
struct Secondary {
  RaySet shadow, diffuse, shadow0, diffuse0;
  std::vector<SurfacePoint> points;  ///< where each diffuse ray leaves
};

Secondary secondary_rays(const World& world, const RaySet& camera, bool bare);

}  // namespace clrt
