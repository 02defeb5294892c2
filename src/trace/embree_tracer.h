#pragma once
/// A peer tracer on Intel Embree 3 (rtcIntersect1 / rtcOccluded1), the yardstick for the
/// host and device tracers' throughput and a second, independent check of their hits.
/// Compiled in when CMake finds Embree (CLRT_HAVE_EMBREE); the factory works either way.
#include <clrt/bench.h>

#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "tracer.h"

#ifdef CLRT_HAVE_EMBREE
#include <embree3/rtcore.h>
#endif

namespace clrt {

/// An EmbreeTracer for the world's meshes and current instance transforms on the given
/// number of threads (0 = hardware). Throws Error("embree", ...) when clrt was built without
/// Embree or Embree fails.
/// With `high`, Embree's BLASes are built at RTC_BUILD_QUALITY_HIGH (spatial splits) instead of
/// its default, medium.
/// With `packet` 8 or 16, rays go to Embree's packet API (rtcIntersect8/16, rtcOccluded8/16)
/// in groups of that many consecutive rays of the batch, with the coherent context flag: the
/// mode Embree's users take for camera rays and shadow rays towards one light.
std::unique_ptr<Tracer> make_embree_tracer(const World& world, int threads = 0, bool high = false, int packet = 1);

#ifdef CLRT_HAVE_EMBREE

/// Embree's scene for a World: one RTCScene of triangle geometry per mesh (medium build
/// quality, Embree's default), instanced into a top scene by one RTC_GEOMETRY_TYPE_INSTANCE
/// geometry per scene instance whose geometry ID is the instance index. A world of one
/// identity instance of one mesh puts the triangles in the top scene directly, as clrt does.
/// The scene is built once, from the transforms at the world's current time: set_scene does
/// nothing, so build a new tracer after World::set_time. The tracer keeps its own copies of
/// the vertices and indices and does not refer to the World after construction.
class EmbreeTracer : public Tracer {
 public:
  /// packet: 1 (rtcIntersect1), 8 or 16 (see make_embree_tracer).
  explicit EmbreeTracer(const World& world, int threads = 0, bool high = false, int packet = 1);
  ~EmbreeTracer() override;
  EmbreeTracer(const EmbreeTracer&) = delete;
  EmbreeTracer& operator=(const EmbreeTracer&) = delete;

  std::string name() const override;
  /// No-op: the Embree scene was built from the World in the constructor.
  void set_scene(const SceneBuffers&) override {}
  /// Embree holds its own copy of the world it was made for.
  bool holds(const SceneBuffers&) const override { return true; }
  /// rtcIntersect1 per ray, or the packet calls. u, v are Embree's barycentrics, which are
  /// clrt's; steps is 0.
  void closest(RaySpan rays, std::vector<RtHit>& hits, const RayMasks& masks = {}) override;
  /// rtcOccluded1 per ray, or the packet calls.
  void occluded(RaySpan rays, std::vector<uint8_t>& occluded, const RayMasks& masks = {}) override;
  /// Single-ray entry points (no threads).
  RtHit closest(const RtRay& ray) const;
  bool occluded(const RtRay& ray) const;

  /// Milliseconds to commit every mesh scene (the BLASes; the whole build when single).
  double blas_build_ms() const { return blas_build_ms_; }
  /// Milliseconds to commit the top scene over the instances (0 when single).
  double tlas_build_ms() const { return tlas_build_ms_; }

 private:
  void build(const World& world);
  void release();
  /// Copies mesh m's vertices and indices into vertices_[m] and indices_[m].
  void copy_mesh(const Mesh& mesh, size_t m);
  /// Adds mesh m's triangles, from the copies, to scene as geometry 0.
  void attach_mesh(RTCScene scene, const Mesh& mesh, size_t m);
  RTCGeometry new_geometry(RTCGeometryType type);
  /// Throws Error("embree", ...) if Embree has reported an error since the last check.
  void check(const char* what);
  static void on_error(void* self, RTCError code, const char* message);

  /// Rays [b, e) of a batch through the packet API, K at a time.
  template <int K>
  void closest_packets(RaySpan rays, size_t b, size_t e, std::vector<RtHit>& hits) const;
  template <int K>
  void occluded_packets(RaySpan rays, size_t b, size_t e, std::vector<uint8_t>& occ) const;

  int threads_;
  bool high_;
  int packet_ = 1;
  RTCDevice device_ = nullptr;
  RTCScene top_ = nullptr;
  std::vector<RTCScene> mesh_scenes_;           ///< per mesh; null when single or empty
  std::vector<std::vector<float>> vertices_;    ///< per mesh: xyz per vertex, one pad float
  std::vector<std::vector<uint32_t>> indices_;  ///< per mesh: 3 per triangle
  double blas_build_ms_ = 0, tlas_build_ms_ = 0;
  std::mutex error_mutex_;
  std::string error_;  ///< first message from Embree's error callback since the last check
};

#endif

}  // namespace clrt
