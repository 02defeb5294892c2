#pragma once
/// clrt's public value types: the error, the ray and hit records, build and layout choices,
/// render options and the figures the library reports. Shared by the public API (clrt.h) and
/// the internal code, which uses these definitions rather than its own.
#include <cstddef>
#include <cstdint>
#include <functional>
#include <stdexcept>
#include <string>

namespace clrt {

/// The one error type: "where: what is wrong" on one line (a file, an option, an argument).
/// The command line prints what() and exits with status 1.
class Error : public std::runtime_error {
 public:
  /// A message already of the form "where: what".
  explicit Error(const std::string& message) : std::runtime_error(message) {}
  /// "where: what".
  Error(const std::string& where, const std::string& what) : std::runtime_error(where + ": " + what) {}
};

/// The id of a miss (Hit::instance and Hit::primitive) and of nothing in general.
constexpr uint32_t kInvalidId = 0xFFFFFFFFu;

/// A ray: the 32-byte record of clrt's ray files. Hits are accepted for t in [tmin, tmax];
/// the direction need not be unit length and its length is the unit of t.
struct Ray {
  float origin[3];
  float tmin;
  float direction[3];
  float tmax;
};

/// A closest hit: the 20-byte record of clrt's hit files. p = (1-u-v) v0 + u v1 + v v2 of
/// triangle `primitive` (its index in its mesh as loaded) of instance `instance` (its index in
/// the scene). A miss has t = +inf and both ids kInvalidId.
struct Hit {
  float t;
  float u, v;
  uint32_t instance;
  uint32_t primitive;
};

/// A ray in double precision, for Device("host:double"), which walks it as it is (the float
/// devices round it to a Ray first). 64 bytes.
struct RayD {
  double origin[3];
  double tmin;
  double direction[3];
  double tmax;
};

/// A closest hit with t, u and v in double (Hit's meaning).
struct HitD {
  double t;
  double u, v;
  uint32_t instance;
  uint32_t primitive;
};

/// The masks of a batch of rays. A ray sees an instance when its mask and the instance's
/// (Scene::set_mask, "mask" in scene files; all ones by default) share a bit, as with
/// Embree's and OptiX's visibility masks: a ray of mask 0 sees nothing.
struct RayMasks {
  const uint32_t* per_ray = nullptr;  ///< one mask per ray of the batch, or null
  uint32_t all = ~0u;                 ///< every ray's mask when per_ray is null
  /// Whether the batch asks for masks at all (all ones everywhere changes nothing).
  bool given() const { return per_ray || all != ~0u; }
};

/// How much work a BLAS build spends on its tree (docs/build-quality.md): fast (the binned
/// SAH over Morton cells of up to 8 triangles, as in HLBVH, Pantaleoni & Luebke 2010), medium
/// (the binned SAH), high (spatial splits, Stich et al. 2009, then reinsertion, Bittner et al.
/// 2013).
enum class BuildQuality { fast, medium, high };

/// The BVH arrays a tracer walks: binary (the canonical tree), wide (8-wide nodes, 4-triangle
/// packets) or compressed (the wide nodes with 8-bit child boxes).
enum class Layout { binary, wide, compressed };

/// How the host tracer walks the wide layout: automatic (packets of 16 rays on AVX-512 CPUs, else
/// 8, for a batch it finds
/// coherent, single rays otherwise; the choice per batch is Device::walk()), on (packets for
/// every batch) or off (single rays). Every mode gives the same hits, bit for bit.
enum class Packets { automatic, on, off };

/// The TLAS builder: the binned SAH, or PLOC (Meister & Bittner 2018).
enum class TlasBuilder {
  binned_sah,
  ploc,
};

/// The BVH work of one update of a scene, and its time in milliseconds.
struct FrameTimings {
  double tlas_ms = 0, refit_ms = 0, rebuild_ms = 0;
  double tlas_collapse_ms = 0;  ///< the TLAS collapsed into the wide layout (part of tlas_ms)
  size_t refits = 0;    ///< BLASes refit (deformed meshes)
  size_t rebuilds = 0;  ///< BLASes built: added meshes (all of them at the first build) and deformed meshes past the threshold
};

/// Times of the last batch of rays, in milliseconds.
struct TraceTimings {
  double kernel_ms = 0;    ///< tracing proper
  double transfer_ms = 0;  ///< ray upload + hit download (device tracers)
  /// Empty where kernel_ms is the device's own profiling time (or, for the host tracers, the
  /// host clock around the call); else why an OpenCL device's kernels are timed by the host
  /// clock around their enqueue and finish, e.g. "kernel time from the host clock: the
  /// device's profiling timestamps read 0".
  std::string clock_note;
};

/// A rectangle of pixels, x to the right and y down from the image's top-left corner.
struct PixelRect {
  int x = 0, y = 0, width = 0, height = 0;
  size_t pixel_count() const { return size_t(width) * size_t(height); }
};

/// What to render: image size, samples, seed, mirror depth and an optional tile.
struct RenderOptions {
  int width = 640, height = 360;  ///< the whole image, which the camera frames
  /// The part of the image to render (the output has its size); empty: all of it. A pixel's
  /// samples depend only on the scene, its position in the whole image, spp, seed and depth,
  /// so tiles rendered apart assemble into the image of one render, bit for bit.
  PixelRect tile;
  int spp = 1;
  /// The index of the first sample: the render takes samples first_sample .. first_sample +
  /// spp - 1. Sample 0 goes through the pixel centre, later ones are jittered; where a sample
  /// falls does not depend on spp. The image is the sum of the samples in order, scaled by
  /// 1/spp once, so a render of spp = N equals, bit for bit, the renders of samples 0 .. N-1
  /// one at a time (spp = 1), summed in that order in float and each value multiplied by
  /// 1.0f / N: a progressive viewer accumulates them (clrt view).
  int first_sample = 0;
  uint32_t seed = 1;
  int max_depth = 3;  ///< mirror bounces
  /// Called after each sample pass with (done, total), e.g. for a progress line.
  std::function<void(int, int)> progress;
  /// The tile, or the whole image when the tile is left at {0, 0, 0, 0}.
  PixelRect region() const {
    return tile.x || tile.y || tile.width || tile.height ? tile : PixelRect{0, 0, width, height};
  }
};

/// Figures of one render.
struct RenderStats {
  size_t primary_rays = 0, shadow_rays = 0, secondary_rays = 0;
  double compile_ms = 0, upload_ms = 0, trace_ms = 0, shade_ms = 0;
  std::string variant;  ///< kernel switches used (device) or "host"
  std::string clock_note;  ///< as TraceTimings::clock_note, for trace_ms and shade_ms
};

}  // namespace clrt
