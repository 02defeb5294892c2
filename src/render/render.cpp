#include "render.h"

#include <stb/stb_image_write.h>

#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "core/file_util.h"
#include "core/timer.h"
#include "rt_camera.h"
#include "rt_offset.h"

namespace clrt {

RtCamera make_camera(const Camera& c, int width, int height) {
  Vec3d fwd = normalize(c.target - c.eye);
  Vec3d right = normalize(cross(fwd, c.up));
  Vec3d up = cross(right, fwd);
  RtCamera r{};
  r.eye_x = float(c.eye.x), r.eye_y = float(c.eye.y), r.eye_z = float(c.eye.z);
  r.tan_half_fov = float(std::tan(c.fov_y * 0.5 * M_PI / 180.0));
  r.right_x = float(right.x), r.right_y = float(right.y), r.right_z = float(right.z);
  r.aspect = float(width) / float(height);
  r.up_x = float(up.x), r.up_y = float(up.y), r.up_z = float(up.z);
  r.fwd_x = float(fwd.x), r.fwd_y = float(fwd.y), r.fwd_z = float(fwd.z);
  r.width = uint32_t(width);
  r.height = uint32_t(height);
  return r;
}

std::vector<RtRay> camera_rays(const Scene& scene, int width, int height) {
  RtCamera cam = make_camera(scene.camera, width, height);
  std::vector<RtRay> rays(size_t(width) * size_t(height));
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) rays[size_t(y) * width + x] = rt_camera_ray(&cam, x, y, 0, 1, 0);
  return rays;
}

SurfacePoint surface_point(const World& world, const RtRay& ray, const RtHit& hit) {
  const Instance& inst = world.scene().instances[hit.instance_id];
  const Mesh& mesh = world.scene().meshes[inst.mesh];
  const Mat4& wfo = world.world_from_object(hit.instance_id);
  const Mat4& ofw = world.object_from_world(hit.instance_id);
  Vec3d a{mesh.vertex(hit.prim_id, 0)}, b{mesh.vertex(hit.prim_id, 1)}, c{mesh.vertex(hit.prim_id, 2)};
  double u = hit.u, v = hit.v;
  Vec3d p_obj = a * (1 - u - v) + b * u + c * v;
  // Normals are covectors: world n = transpose(object_from_world) n_obj.
  auto to_world_normal = [&](const Vec3d& n) {
    return normalize(Vec3d{ofw(0, 0) * n.x + ofw(1, 0) * n.y + ofw(2, 0) * n.z,
                           ofw(0, 1) * n.x + ofw(1, 1) * n.y + ofw(2, 1) * n.z,
                           ofw(0, 2) * n.x + ofw(1, 2) * n.y + ofw(2, 2) * n.z});
  };
  SurfacePoint sp;
  sp.p = Vec3(wfo.point(p_obj));
  sp.n_geo = to_world_normal(cross(b - a, c - a));
  sp.n_shade = sp.n_geo;
  if (!mesh.corner_normals.empty()) {
    size_t k = 3 * size_t(hit.prim_id);
    Vec3d n = Vec3d{mesh.corner_normals[k]} * (1 - u - v) + Vec3d{mesh.corner_normals[k + 1]} * u +
              Vec3d{mesh.corner_normals[k + 2]} * v;
    if (length(n) > 0) sp.n_shade = to_world_normal(n);
  }
  Vec3d d{ray.d_x, ray.d_y, ray.d_z};
  if (dot(sp.n_geo, d) > 0) sp.n_geo = -sp.n_geo;
  if (dot(sp.n_shade, sp.n_geo) < 0) sp.n_shade = -sp.n_shade;
  return sp;
}

Vec3 offset_point(const Vec3& p, const Vec3d& n) {
  return {rt_offset_component(p.x, float(n.x)), rt_offset_component(p.y, float(n.y)),
          rt_offset_component(p.z, float(n.z))};
}

bool shadow_ray(const SurfacePoint& sp, const Light& l, RtRay& sr, double& ndl, double& dist2) {
  Vec3 o = offset_point(sp.p, sp.n_geo);
  Vec3d to_l = l.type == Light::Type::point ? l.position - Vec3d{o} : -l.direction;
  dist2 = l.type == Light::Type::point ? dot(to_l, to_l) : 1.0;
  ndl = dot(sp.n_shade, normalize(to_l));
  if (!(ndl > 0) || dot(sp.n_geo, to_l) <= 0) return false;
  sr = RtRay{};
  sr.o_x = o.x, sr.o_y = o.y, sr.o_z = o.z;
  sr.d_x = float(to_l.x), sr.d_y = float(to_l.y), sr.d_z = float(to_l.z);
  sr.tmin = 0;
  sr.tmax = l.type == Light::Type::point ? 1.0f - 1e-4f : INFINITY;
  return true;
}

namespace {

float srgb_encode(float c) {
  c = std::min(1.0f, std::max(0.0f, c));
  return c <= 0.0031308f ? 12.92f * c : 1.055f * std::pow(c, 1.0f / 2.4f) - 0.055f;
}

}  // namespace

Image render(const World& world, Tracer& tracer, const RenderOptions& opt, RenderStats& stats) {
  const Scene& scene = world.scene();
  RtCamera cam = make_camera(scene.camera, opt.width, opt.height);
  const size_t pixels = size_t(opt.width) * size_t(opt.height);
  Image img;
  img.width = opt.width;
  img.height = opt.height;
  img.rgb.assign(pixels * 3, 0.0f);
  tracer.set_scene(world.buffers());
  std::vector<RtRay> rays, shadow;
  std::vector<RtHit> hits;
  std::vector<uint8_t> occ;
  std::vector<Vec3d> weight;    // path throughput per ray
  std::vector<size_t> pixel_of; // target pixel per ray
  const double inv_spp = 1.0 / opt.spp;
  for (int s = 0; s < opt.spp; ++s) {
    rays.clear();
    pixel_of.clear();
    weight.clear();
    for (int y = 0; y < opt.height; ++y)
      for (int x = 0; x < opt.width; ++x) {
        rays.push_back(rt_camera_ray(&cam, uint32_t(x), uint32_t(y), uint32_t(s), uint32_t(opt.spp), opt.seed));
        pixel_of.push_back(size_t(y) * opt.width + x);
        weight.push_back({inv_spp, inv_spp, inv_spp});
      }
    for (int depth = 0; depth <= opt.max_depth && !rays.empty(); ++depth) {
      Timer t;
      tracer.closest(rays, hits);
      stats.trace_ms += t.ms();
      (depth == 0 ? stats.primary_rays : stats.secondary_rays) += rays.size();
      t.reset();
      std::vector<SurfacePoint> sps(rays.size());
      std::vector<RtRay> next;
      std::vector<size_t> next_pixel;
      std::vector<Vec3d> next_weight, direct(rays.size(), Vec3d{0, 0, 0});
      shadow.clear();
      std::vector<std::pair<size_t, Vec3d>> shadow_contrib;
      for (size_t i = 0; i < rays.size(); ++i) {
        const RtRay& r = rays[i];
        Vec3d d = normalize(Vec3d{r.d_x, r.d_y, r.d_z});
        if (hits[i].instance_id == RT_INVALID) {
          double k = 0.5 * (d.y + 1);
          direct[i] = scene.sky_bottom * (1 - k) + scene.sky_top * k;
          continue;
        }
        const Instance& inst = scene.instances[hits[i].instance_id];
        SurfacePoint sp = surface_point(world, r, hits[i]);
        Vec3 o = offset_point(sp.p, sp.n_geo);
        Vec3d albedo = inst.color * (1 - inst.mirror);
        direct[i] = albedo * 0.08;  // ambient
        for (const Light& l : scene.lights) {
          RtRay sr;
          double ndl, dist2;
          if (!shadow_ray(sp, l, sr, ndl, dist2)) continue;
          shadow.push_back(sr);
          shadow_contrib.push_back({i, albedo * l.intensity * (ndl / dist2)});
        }
        if (inst.mirror > 0 && depth < opt.max_depth) {
          Vec3d n = sp.n_shade;
          Vec3d refl = d - n * (2 * dot(d, n));
          if (dot(refl, sp.n_geo) <= 0) refl = d - sp.n_geo * (2 * dot(d, sp.n_geo));
          RtRay rr{};
          rr.o_x = o.x, rr.o_y = o.y, rr.o_z = o.z;
          rr.d_x = float(refl.x), rr.d_y = float(refl.y), rr.d_z = float(refl.z);
          rr.tmin = 0;
          rr.tmax = INFINITY;
          next.push_back(rr);
          next_pixel.push_back(pixel_of[i]);
          next_weight.push_back(weight[i] * inst.mirror);
        }
      }
      stats.shade_ms += t.ms();
      if (!shadow.empty()) {
        t.reset();
        tracer.occluded(shadow, occ);
        stats.trace_ms += t.ms();
        stats.shadow_rays += shadow.size();
        for (size_t k = 0; k < shadow.size(); ++k)
          if (!occ[k]) direct[shadow_contrib[k].first] += shadow_contrib[k].second;
      }
      for (size_t i = 0; i < rays.size(); ++i) {
        Vec3d c = direct[i] * weight[i];
        float* px = &img.rgb[3 * pixel_of[i]];
        px[0] += float(c.x), px[1] += float(c.y), px[2] += float(c.z);
      }
      rays.swap(next);
      pixel_of.swap(next_pixel);
      weight.swap(next_weight);
    }
  }
  return img;
}

void write_png(const Image& image, const std::string& path) {
  std::vector<unsigned char> bytes(image.rgb.size());
  for (size_t i = 0; i < bytes.size(); ++i)
    bytes[i] = (unsigned char)std::lround(255.0f * srgb_encode(image.rgb[i]));
  struct Sink {
    std::string data;
  } sink;
  auto write = [](void* ctx, void* data, int size) {
    static_cast<Sink*>(ctx)->data.append(static_cast<char*>(data), size_t(size));
  };
  if (!stbi_write_png_to_func(write, &sink, image.width, image.height, 3, bytes.data(), image.width * 3))
    throw Error(path, "PNG encoding failed");
  write_file_atomic(path, sink.data);
}

double psnr(const Image& a, const Image& b) {
  if (a.width != b.width || a.height != b.height) throw Error("psnr", "image sizes differ");
  double se = 0;
  for (size_t i = 0; i < a.rgb.size(); ++i) {
    double d = 255.0 * (srgb_encode(a.rgb[i]) - srgb_encode(b.rgb[i]));
    se += d * d;
  }
  double mse = se / double(a.rgb.size());
  return mse == 0 ? INFINITY : 10 * std::log10(255.0 * 255.0 / mse);
}

}  // namespace clrt
