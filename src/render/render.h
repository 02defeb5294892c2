#pragma once
/// The renderer: camera rays, closest hits, Lambert shading from point and directional lights
/// with one shadow ray per light, Whitted mirror reflection to a bounded depth, sRGB PNG out.
/// Rays are traced in batches through any Tracer, so host and device render the same image.
#include <clrt/files.h>
#include <clrt/types.h>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "shade_buffers.h"
#include "trace/tracer.h"

namespace clrt {

/// What shading needs to know about a hit, in world space.
struct SurfacePoint {
  Vec3 p;         ///< world position, from barycentrics in object space (not o + t d)
  Vec3d n_geo;    ///< geometric normal, facing the incoming ray
  Vec3d n_shade;  ///< shading normal (interpolated vertex normals when present), same side
};

/// The surface point of a closest hit (hit.instance_id must be valid).
SurfacePoint surface_point(const World& world, const RtRay& ray, const RtHit& hit);

/// Origin for a ray leaving the surface at p on the side of normal n (Waechter & Binder).
Vec3 offset_point(const Vec3& p, const Vec3d& n);

/// Shadow ray from a surface point towards a light (tmax just short of a point light), or
/// false when the light is behind the surface. The origin is offset_point(sp.p, sp.n_geo),
/// or sp.p itself when `offset` is false (only to measure what offsetting buys).
bool shadow_ray(const SurfacePoint& sp, const Light& light, RtRay& ray, double& n_dot_l, double& dist2,
                bool offset = true);

/// The device camera record for a scene camera and image size.
RtCamera make_camera(const Camera& c, int width, int height);

/// Renders on the tracer's device: for an OpenCL tracer every stage (camera rays, tracing,
/// shading, shadow rays) runs in kernels; otherwise on host threads with the same shading
/// code (kernels/rt_shade.h) and the given tracer.
///
/// A Renderer keeps what does not change from one frame of a world to the next: the shading
/// arrays (rebuilt only when the BLAS version changes, otherwise refreshed per instance
/// slot) and, on a device, the render program, the BLAS, attribute, texture and light
/// buffers and the per-pixel buffers (kept while the image size and light count stay).
class Renderer {
 public:
  explicit Renderer(Tracer& tracer);
  ~Renderer();
  /// The tracer must hold the world's current buffers (Tracer::holds): its owner gives them
  /// (Device::bind), and the renderer uploads no BVH array of its own.
  Image render(const World& world, const RenderOptions& options, RenderStats& stats);

 private:
  struct KernelPath;  ///< the render kernels' buffers and programs (render.cpp)
  struct HostArrays;  ///< the host path's per-pixel arrays, kept from frame to frame (render.cpp)
  /// The shading arrays of the world at its current time.
  const ShadeBuffers& shade_buffers(const World& world);
  Image render_host(const World& world, const ShadeBuffers& sb, const RenderOptions& options, RenderStats& stats);
  Tracer& tracer_;
  ShadeBuffers sb_;
  const World* sb_world_ = nullptr;
  uint64_t sb_version_ = 0;
  uint64_t sb_lights_ = 0, sb_materials_ = 0;  ///< the world's lights and materials versions in sb_
  std::unique_ptr<KernelPath> kernels_;
  std::unique_ptr<HostArrays> host_;
};

/// Bytes of host memory a render of `pixels` pixels with `lights` lights allocates (the host
/// path holds every ray buffer; the device path only the image). Renderer::render refuses a
/// render that needs more than available_host_memory() with one line, before allocating.
size_t render_host_bytes(size_t pixels, size_t lights, bool device);
/// MemAvailable of /proc/meminfo in bytes, or 0 where it cannot be read.
size_t available_host_memory();

/// One image with a fresh Renderer, after giving the tracer the world's buffers.
Image render(const World& world, Tracer& tracer, const RenderOptions& options, RenderStats& stats);

/// Writes 8-bit sRGB PNG via stb_image_write, atomically (temporary + rename).
void write_png(const Image& image, const std::string& path);
/// The same for pixels already encoded.
void write_png(const Image8& image, const std::string& path);
/// Reads a PNG (or any image stb_image reads) as 8-bit RGB; Error(path, what) when it cannot.
Image8 read_png(const std::string& path);

/// Peak signal-to-noise ratio (dB) of two images of the same size, on sRGB 8-bit values.
double psnr(const Image& a, const Image& b);

/// Camera rays of a scene (spp = 1, pixel centres), the rays of `clrt trace` and the benchmark.
std::vector<RtRay> camera_rays(const SceneDesc& scene, int width, int height);

}  // namespace clrt
