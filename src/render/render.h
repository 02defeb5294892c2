#pragma once
/// The renderer: camera rays, closest hits, Lambert shading from point and directional lights
/// with one shadow ray per light, Whitted mirror reflection to a bounded depth, sRGB PNG out.
/// Rays are traced in batches through any Tracer, so host and device render the same image.
#include <string>
#include <vector>

#include "trace/tracer.h"

namespace clrt {

struct RenderOptions {
  int width = 640, height = 360;
  int spp = 1;
  uint32_t seed = 1;
  int max_depth = 3;  ///< mirror bounces
};

/// Linear RGB image, row-major, y down.
struct Image {
  int width = 0, height = 0;
  std::vector<float> rgb;
};

struct RenderStats {
  size_t primary_rays = 0, shadow_rays = 0, secondary_rays = 0;
  double trace_ms = 0, shade_ms = 0;
};

/// The device camera record for a scene camera and image size.
RtCamera make_camera(const Camera& c, int width, int height);

Image render(const World& world, Tracer& tracer, const RenderOptions& options, RenderStats& stats);

/// Writes 8-bit sRGB PNG via stb_image_write, atomically (temporary + rename).
void write_png(const Image& image, const std::string& path);

/// Peak signal-to-noise ratio (dB) of two images of the same size, on sRGB 8-bit values.
double psnr(const Image& a, const Image& b);

/// Camera rays of a scene (spp = 1, pixel centres), the rays of `clrt trace` and the benchmark.
std::vector<RtRay> camera_rays(const Scene& scene, int width, int height);

}  // namespace clrt
