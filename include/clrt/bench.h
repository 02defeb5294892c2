#pragma once
/// clrt's benchmark as a library: what `clrt bench` measures, for any caller.
///
///   clrt::BenchOptions o;
///   o.width = 320, o.height = 180, o.reps = 3;
///   std::string report = clrt::bench_scene("scene.json", o);   // JSON text
///
/// Every tracer clrt has (the host tracer in each layout, the double-precision reference,
/// each OpenCL device in each layout, Embree) traces identical rays: camera rays, shadow rays
/// to every light and one diffuse bounce (secondary_rays). Each report is the JSON object
/// `clrt bench --json` writes for that part (README "Performance"): throughput as the median
/// of timed repetitions after a warm-up, build figures, and the error of each tracer's
/// answers against the double-precision reference. Speeds depend on the machine and its
/// load; the error figures do not.
#include <cstdint>
#include <string>
#include <vector>

#include "clrt.h"

namespace clrt {

/// What the benchmark runs: the choices `clrt bench` takes on its command line.
struct BenchOptions {
  int width = 1280, height = 720;  ///< camera rays: one through each pixel centre
  int reps = 5;                    ///< timed repetitions after one warm-up round (medians reported)
  int threads = 0;                 ///< host tracer and Embree threads (0: all cores)
  /// The OpenCL devices compared: "all", "cl" (the best one) or "cl:P:D"; anything else
  /// ("none", "host") leaves OpenCL out.
  std::string devices = "all";
  /// The BVH layouts each host and OpenCL tracer is timed in.
  std::vector<Layout> layouts{Layout::binary, Layout::wide, Layout::compressed};
  bool embree = true;  ///< include Embree (when clrt was built with it)
  /// Robustness cost: also the plain slab test, Moeller-Trumbore and both (host and OpenCL),
  /// and the secondary rays leaving the surface point itself rather than the offset origin
  /// (kinds shadow0, diffuse0).
  bool methods = false;
  /// bench_quality: the build levels compared (the first one's build gives the rays' reference).
  std::vector<BuildQuality> qualities{BuildQuality::fast, BuildQuality::medium, BuildQuality::high};
  /// bench_convergence: the image size of the renders.
  int convergence_width = 320, convergence_height = 180;
  /// Where bench_scaling finds cache/dragon_*.obj and scenes/swarm.json, and
  /// bench_convergence scenes/default.json; "": the assets folder of clrt's source tree.
  std::string assets_dir;
};

/// Whether clrt was built with Embree (libembree-dev), the benchmark's peer.
bool embree_available();

/// The tracer comparison on one scene (.json, .obj, .gltf, .glb or .clrt): {"scene",
/// "load_ms", "build": {...}, "tracers": [{"name", "setup_ms", "kinds": {"camera",
/// "shadow", "diffuse", ...: {"rays", "mrays_median", ..., "error": {...}}}}]}.
std::string bench_scene(const std::string& scene_path, const BenchOptions& options = {});

/// The build-quality sweep of one scene file (not .clrt): per level of options.qualities the
/// BLAS build and its SAH cost, camera and shadow rays in the wide layout on the host and the
/// OpenCL devices, beside Embree's medium and high builds; then the rays after which each
/// slower build pays for itself ("break_even").
std::string bench_quality(const std::string& scene_path, const BenchOptions& options = {});

/// Scaling of the host tracer with mesh size (the four dragons of assets/cache, which
/// assets/fetch.sh downloads) and with instance count (prefixes of scenes/swarm.json): build
/// time, camera-ray throughput and the fitted exponents.
std::string bench_scaling(const BenchOptions& options = {});

/// Render convergence of scenes/default.json on `device`: the RMSE (linear RGB) of renders at
/// 1, 2, ..., 64 samples per pixel against one at 256, and each render's time (the device's
/// renderer is kept across them, as for the frames of clrt render).
std::string bench_convergence(const BenchOptions& options, Device& device);

/// What each trace kernel variant costs a GPU by its compiler's own figures (issue #23, item 5):
/// Debian's clang 14 compiles the built-in kernels/trace.cl for NVIDIA (nvptx64, sm_80: the
/// PTX __local_depot of each function is its per-thread local memory) and for AMD (amdgcn,
/// gfx90a: llvm-readelf-14 --notes gives private_segment_fixed_size, vgpr_count and
/// vgpr_spill_count per kernel, its built-ins left as external calls; and, where Debian's
/// libclc-15 and clang 15 are installed, "amdgcn_gfx90a_libclc" with the built-ins linked in
/// and inlined). {"compiler", "libclc", "variants": [{"variant", "defines", "nvptx_sm80":
/// {FUNCTION: {"local_bytes"}}, "amdgcn_gfx90a": {KERNEL: {"private_bytes", "vgprs",
/// "vgpr_spills"}}, "amdgcn_gfx90a_libclc": {...}}]}; throws Error naming the tool when one
/// is missing or fails.
std::string gpu_kernel_figures();

/// The benchmark's secondary rays, for the closest hits of `primary` (camera_rays, or any
/// rays) as the double-precision reference finds them: from each hit, a shadow ray to every
/// light it faces and one cosine-weighted diffuse bounce (seeded by the primary ray's index),
/// both leaving from the Waechter-Binder offset origin (Ray Tracing Gems, ch. 6), so that they
/// do not hit the triangle they leave. Shadow rays come light by light (every ray to the first
/// light, then to the next), so consecutive ones share a light. These are the rays of
/// `clrt rays --kind shadow|diffuse` and of bench_scene.
struct SecondaryRays {
  std::vector<Ray> shadow;                ///< trace with Device::any: occluded means in shadow
  std::vector<uint32_t> shadow_primary;   ///< per shadow ray: the index of the primary ray it starts from
  std::vector<Ray> diffuse;               ///< trace with Device::closest
  std::vector<uint32_t> diffuse_primary;  ///< per diffuse ray: the index of the primary ray it starts from
};

/// Secondary rays of a built scene for its primary rays (see SecondaryRays); the reference
/// hits are traced on `threads` host threads (0: all cores).
SecondaryRays secondary_rays(const Scene& scene, const std::vector<Ray>& primary, int threads = 0);

}  // namespace clrt
