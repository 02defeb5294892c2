#pragma once
/// The tracer interface: batches of rays in, hits or occlusion flags out. Implemented by the
/// host tracer (float or double, the shared traversal on CPU threads) and the OpenCL tracer.
#include <clrt/types.h>
#include <cstdint>
#include <string>
#include <vector>

#include "core/span.h"
#include "world/world.h"

namespace clrt {

/// A read-only view of rays in memory: a vector's, or a caller's array of the same records
/// (clrt::Ray has RtRay's layout), so a batch is traced where it lies.
using RaySpan = Span<RtRay>;

/// Every hit of a batch's rays (Tracer::all): ray i's first min(counts[i], max_hits) hits,
/// nearest first (ties: lower instance id, then lower primitive), are hits[first[i] ..
/// first[i + 1]); counts[i] is how many it has in all.
struct HitLists {
  std::vector<uint64_t> first;
  std::vector<RtHit> hits;
  std::vector<uint32_t> counts;
};

class Tracer {
 public:
  virtual ~Tracer() = default;
  /// Human-readable name, e.g. "host float (2 threads)" or "cl:0:0 pthread-...".
  virtual std::string name() const = 0;
  /// Makes the tracer trace this scene (uploads it, for devices). Must be called again after
  /// the buffers change (a new frame).
  virtual void set_scene(const SceneBuffers& scene) = 0;
  /// Whether it traces these buffers as they are now (set_scene since they last changed).
  virtual bool holds(const SceneBuffers& scene) const = 0;
  /// Closest hit per ray. A miss is t = +inf with both ids RT_INVALID.
  virtual void closest(RaySpan rays, std::vector<RtHit>& hits, const RayMasks& masks = {}) = 0;
  /// Any hit in (tmin, tmax) per ray: 1 = occluded.
  virtual void occluded(RaySpan rays, std::vector<uint8_t>& occluded, const RayMasks& masks = {}) = 0;
  /// Every hit in (tmin, tmax) per ray, each triangle once; lists = false: counts only
  /// (out.first and out.hits are left empty).
  virtual void all(RaySpan rays, size_t max_hits, bool lists, const RayMasks& masks, HitLists& out) {
    (void)rays, (void)max_hits, (void)lists, (void)masks, (void)out;
    throw Error(name(), "all-hits queries are not supported");
  }
  const TraceTimings& timings() const { return timings_; }
  /// How the last batch was walked, and why ("packets of 16 (coherent: ...)", "single rays
  /// (...)"; src/trace/walk.h); "" for tracers without a packet walk.
  const std::string& walk() const { return walk_; }

 protected:
  TraceTimings timings_;
  std::string walk_;
};

}  // namespace clrt
