#pragma once
#include <functional>

#include "tracer.h"

namespace clrt {

enum class Precision { single, dual };

/// The shared traversal (kernels/rt_trace.h) on host threads. Precision::single is the host
/// tracer (bit-for-bit the kernels' algorithm); Precision::dual evaluates the same algorithm
/// in double and is the reference of the error reports.
class HostTracer : public Tracer {
 public:
  explicit HostTracer(Precision precision = Precision::single, int threads = 0);
  std::string name() const override;
  void set_scene(const SceneBuffers& scene) override { scene_ = &scene; }
  void closest(const std::vector<RtRay>& rays, std::vector<RtHit>& hits) override;
  void occluded(const std::vector<RtRay>& rays, std::vector<uint8_t>& occluded) override;
  /// Single-ray entry points (no threads), for tests and shading.
  RtHit closest(const RtRay& ray) const;
  bool occluded(const RtRay& ray) const;

 private:
  Precision precision_;
  int threads_;
  const SceneBuffers* scene_ = nullptr;
};

/// Runs body(begin, end) over [0, n) on the given number of threads (0 = hardware).
void parallel_for(size_t n, int threads, const std::function<void(size_t, size_t)>& body);

}  // namespace clrt
