#pragma once
/// The tracer interface: batches of rays in, hits or occlusion flags out. Implemented by the
/// host tracer (float or double, the shared traversal on CPU threads) and the OpenCL tracer.
#include <cstdint>
#include <string>
#include <vector>

#include "bvh/world.h"

namespace clrt {

/// Times of the last batch, in milliseconds.
struct TraceTimings {
  double kernel_ms = 0;    ///< tracing proper
  double transfer_ms = 0;  ///< ray upload + hit download (device tracers)
};

class Tracer {
 public:
  virtual ~Tracer() = default;
  /// Human-readable name, e.g. "host float (2 threads)" or "cl:0:0 pthread-...".
  virtual std::string name() const = 0;
  /// Makes the tracer trace this scene (uploads it, for devices). Must be called again after
  /// the buffers change (a new frame).
  virtual void set_scene(const SceneBuffers& scene) = 0;
  /// Closest hit per ray. A miss is t = +inf with both ids RT_INVALID.
  virtual void closest(const std::vector<RtRay>& rays, std::vector<RtHit>& hits) = 0;
  /// Any hit in (tmin, tmax) per ray: 1 = occluded.
  virtual void occluded(const std::vector<RtRay>& rays, std::vector<uint8_t>& occluded) = 0;
  const TraceTimings& timings() const { return timings_; }

 protected:
  TraceTimings timings_;
};

}  // namespace clrt
