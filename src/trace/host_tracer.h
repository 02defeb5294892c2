#pragma once
#include <cmath>
#include <functional>
#include <string>

#include "core/thread_pool.h"
#include "tracer.h"

namespace clrt {

/// single: the host tracer; dual: the double reference; the plain kinds (benchmark only) are
/// float with the plain slab test, with Moeller-Trumbore, or with both, in place of the robust
/// slab and watertight triangle tests.
enum class Precision { single, dual, plain_slab, plain_triangle, plain };

/// A closest hit with t in double; a miss has instance_id RT_INVALID and t = +inf.
struct ExactHit {
  double t = INFINITY, u = 0, v = 0;
  uint32_t instance_id = RT_INVALID, prim_id = RT_INVALID;
};

/// A ray in double precision (clrt::RayD's layout): what the double tracer takes as it is.
struct RtRayD {
  double o_x, o_y, o_z, tmin;
  double d_x, d_y, d_z, tmax;
};

/// The shared traversal (kernels/rt_trace.h) on host threads. Precision::single is the host
/// tracer (bit-for-bit the kernels' algorithm); Precision::dual evaluates the same algorithm
/// in double and is the reference of the error reports.
class HostTracer : public Tracer {
 public:
  /// layout: which arrays to walk; the wide layout exists in Precision::single only (the
  /// others always walk the binary tree).
  /// packets: whether the wide layout's batches are walked as packets of RT_PKW rays
  /// (rt_trace_packet.h; automatic: for the batches choose_packets finds coherent).
  explicit HostTracer(Precision precision = Precision::single, int threads = 0, Layout layout = Layout::binary,
                      Packets packets = Packets::off);
  std::string name() const override;
  void set_scene(const SceneBuffers& scene) override {
    scene_ = &scene;
    if (layout_ == Layout::compressed) scene.ensure_compressed();
  }
  bool holds(const SceneBuffers& scene) const override { return scene_ == &scene; }
  void closest(RaySpan rays, std::vector<RtHit>& hits, const RayMasks& masks = {}) override;
  void occluded(RaySpan rays, std::vector<uint8_t>& occluded, const RayMasks& masks = {}) override;
  /// Every hit per ray (wide or binary layout, Precision::single).
  void all(RaySpan rays, size_t max_hits, bool lists, const RayMasks& masks, HitLists& out) override;
  /// Closest hits with t kept in double (Precision::dual: the reference of the error reports).
  void closest_exact(RaySpan rays, std::vector<ExactHit>& hits);
  /// Closest hits and occlusion of rays given in double (Precision::dual walks them in double;
  /// the float tracers round them first).
  void closest_exact(const RtRayD* rays, size_t n, ExactHit* hits, const RayMasks& masks = {});
  void occluded_exact(const RtRayD* rays, size_t n, uint8_t* occluded, const RayMasks& masks = {});
  Precision precision() const { return precision_; }
  /// Single-ray entry points (no threads), for tests and shading.
  RtHit closest(const RtRay& ray) const;
  bool occluded(const RtRay& ray) const;
  Layout layout() const { return layout_; }

 private:
  Precision precision_;
  int threads_;
  Layout layout_;
  Packets packets_;
  const SceneBuffers* scene_ = nullptr;
  /// The row width of the batch use_packets last chose packets for, when it is laid out as
  /// image rows (its packets are then pixel blocks); 0 otherwise.
  size_t row_width_ = 0;
  /// Decides how to walk a batch (sets walk_ and row_width_); true: as packets.
  bool use_packets(RaySpan rays, const RayMasks& masks);
};


}  // namespace clrt
