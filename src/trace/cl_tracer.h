#pragma once
/// The OpenCL tracer: the flattened scene uploaded once, rays and hits in batches through the
/// kernels of kernels/trace.cl, specialised per scene (KernelVariant).
#include <memory>

#include "cl_context.h"
#include "tracer.h"

namespace clrt {

/// Which kernel program a scene needs; each switch leaves code out.
struct KernelVariant {
  bool single = false;     ///< one identity instance: BLAS walk only, no TLAS, no transform
  bool occlusion = false;  ///< any-hit kernel built (the scene has lights, or occlusion asked)
  Layout layout = Layout::wide;  ///< the arrays the kernels walk (RT_WIDE for wide)
  bool packets = false;   ///< the packet kernels too (RT_PACKETS; wide layout only)
  bool gpu = false;       ///< the walks shaped for GPUs (RT_GPU; every layout on a GPU)
  bool masks = false;     ///< instance and ray masks tested (RT_MASKS: the scene has masks, or rays came with them)
  bool all = false;       ///< the all-hits kernel too (RT_ALL: an all-hits or count query came)
  std::vector<std::string> defines() const;
  bool operator==(const KernelVariant& o) const {
    return single == o.single && occlusion == o.occlusion && layout == o.layout && packets == o.packets &&
           gpu == o.gpu && masks == o.masks && all == o.all;
  }
  /// e.g. "single+occlusion (one identity instance; lights present)"
  std::string describe() const;
};

/// The variant for a scene: single when the buffers are single, occlusion when asked.
KernelVariant choose_variant(const SceneBuffers& scene, bool occlusion, Layout layout, bool packets = false,
                             bool gpu = false, bool masks = false, bool all = false);

class ClTracer : public Tracer {
 public:
  /// `occlusion`: build the any-hit kernel up front (it is also built on first use).
  /// `program`/`extra_defines`: the renderer's program (render.cl includes trace.cl) and its
  /// shading switches.
  /// `packets`: whether coherent batches walk as packets (the packet kernels, one work-item
  /// per RT_PKW_CL rays; automatic: on CPU devices only, for batches choose_packets finds coherent).
  ClTracer(std::shared_ptr<ClContext> context, bool occlusion, std::string program = "trace.cl",
           std::vector<std::string> extra_defines = {}, Layout layout = Layout::wide,
           Packets packets = Packets::off);
  std::string name() const override;
  void set_scene(const SceneBuffers& scene) override;
  bool holds(const SceneBuffers& scene) const override {
    return scene_ == &scene && blas_version_ == scene.blas_version && blas_source_ == scene.nodes.data() &&
           tlas_version_ == scene.tlas_version && tlas_source_ == &scene;
  }
  /// Traces the scene `from` has (the same context and layout) in `from`'s device buffers,
  /// uploading nothing: one copy of the BVH arrays serves the trace and the render programs.
  /// Call it again after `from` is given another scene or changed arrays.
  void share_scene(const ClTracer& from);
  void closest(RaySpan rays, std::vector<RtHit>& hits, const RayMasks& masks = {}) override;
  void occluded(RaySpan rays, std::vector<uint8_t>& occluded, const RayMasks& masks = {}) override;
  /// Counts in one pass; lists (or counts of a scene with shared references) in a second pass
  /// with room for each ray's count, so nothing is cut.
  void all(RaySpan rays, size_t max_hits, bool lists, const RayMasks& masks, HitLists& out) override;

  /// Closest hits of n rays already on the device; returns kernel ms.
  double closest_on_device(const cl::Buffer& rays, const cl::Buffer& hits, size_t n);
  /// Occlusion flags of n rays already on the device; returns kernel ms.
  double occluded_on_device(const cl::Buffer& rays, const cl::Buffer& flags, size_t n);
  /// Enqueues a kernel over n work items (rounded up to the group size) and waits; kernel ms.
  double run(cl::Kernel& k, size_t n, size_t group = 64);
  cl::Program& program() { return *program_; }
  /// The triangle array in leaf order (shading reads it in both layouts).
  const cl::Buffer& tris_buffer() const { return tris_; }
  const cl::Buffer& instances_buffer() const { return instances_; }

  const KernelVariant& variant() const { return variant_; }
  Layout layout() const { return layout_; }
  double upload_ms() const { return upload_ms_; }      ///< last scene upload
  double compile_ms() const { return compile_ms_; }    ///< last program build (0 when reused)
  ClContext& context() { return *cl_; }
  std::shared_ptr<ClContext> context_ptr() const { return cl_; }

 private:
  void ensure_program(bool occlusion, bool masks = false, bool all = false);
  /// Puts a batch's per-ray masks (if it has them) into ray_masks_.
  void upload_ray_masks(const RayMasks& masks, size_t n);
  /// Sets the mask arguments from `index` on (RT_MASKS kernels): the scene's masks and the
  /// batch's (ray_masks_, uploaded by upload_ray_masks, or null for masks.all).
  void set_mask_args(cl::Kernel& k, cl_uint index, const RayMasks& masks);
  void upload_rays(RaySpan rays);
  void set_scene_args(cl::Kernel& k);
  /// A trace kernel over n rays on the device into results (packets: a packet kernel, one
  /// work-item per RT_PKW_CL rays); kernel ms.
  double launch(cl::Kernel& k, const cl::Buffer& rays, const cl::Buffer& results, size_t n, bool packets = false,
                const RayMasks& masks = {});
  /// Rays up, the kernel, results (T per ray) back; `what` names the result buffer.
  template <typename T>
  void query(cl::Kernel& k, RaySpan rays, std::vector<T>& out, const char* what, bool packets, const RayMasks& masks);
  /// Whether this tracer builds the packet kernels (wide layout; on, or automatic on a CPU).
  bool packet_kernels() const;
  /// Decides how to walk a batch (sets walk_); true: with the packet kernels.
  bool use_packets(RaySpan rays, const RayMasks& masks);

  std::shared_ptr<ClContext> cl_;
  bool want_occlusion_;
  std::string program_file_;
  std::vector<std::string> extra_defines_;
  KernelVariant variant_;
  const SceneBuffers* scene_ = nullptr;
  cl::Program* program_ = nullptr;
  cl::Kernel closest_, occluded_, closest_packets_, occluded_packets_, all_;
  bool want_masks_ = false, want_all_ = false;  ///< asked for once: the program keeps them
  cl::Buffer masks_;            ///< the scene's instance masks by slot
  cl::Buffer ray_masks_;        ///< the last masked batch's masks
  size_t ray_mask_capacity_ = 0;
  Layout layout_;
  Packets packets_;
  cl::Buffer nodes_, tris_, tlas_, instances_, rays_, results_;
  cl::Buffer leaves_;  ///< what the walk reads at leaves: tris_ (binary) or the packets (wide)
  size_t ray_capacity_ = 0, result_capacity_ = 0;
  uint64_t blas_version_ = ~0ull;
  const void* blas_source_ = nullptr;
  uint64_t tlas_version_ = ~0ull;           ///< the TLAS and instances on the device
  const SceneBuffers* tlas_source_ = nullptr;
  double upload_ms_ = 0, compile_ms_ = 0;
};

}  // namespace clrt
