#include "render.h"

#include <stb/stb_image.h>
#include <stb/stb_image_write.h>

#include <algorithm>
#include <climits>
#include <cmath>
#include <fstream>
#include <sstream>

#include "core/error.h"
#include "core/file_util.h"
#include "core/timer.h"
#include "rt_camera.h"
#include "rt_offset.h"
// The host renderer compiles every shading feature in; materials select at run time.
#define RT_NORMALS 1
#define RT_TEXTURES 1
#define RT_MIRROR 1
#include "rt_shade.h"
#include "shade_buffers.h"
#include "trace/cl_tracer.h"
#include "trace/host_tracer.h"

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

std::vector<RtRay> camera_rays(const SceneDesc& scene, int width, int height) {
  RtCamera cam = make_camera(scene.camera, width, height);
  std::vector<RtRay> rays(size_t(width) * size_t(height));
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) rays[size_t(y) * width + x] = rt_camera_ray(&cam, x, y, 0, 0);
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

bool shadow_ray(const SurfacePoint& sp, const Light& l, RtRay& sr, double& ndl, double& dist2, bool offset) {
  Vec3 o = offset ? offset_point(sp.p, sp.n_geo) : sp.p;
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

namespace {

RtShade shade_params(const SceneDesc& scene, const ShadeBuffers& sb, size_t pixels) {
  RtShade sh{};
  sh.light_count = uint32_t(sb.lights.size());
  sh.pixel_count = uint32_t(pixels);
  sh.ambient = 0.08f;
  sh.sky_top_r = float(scene.sky_top.x), sh.sky_top_g = float(scene.sky_top.y), sh.sky_top_b = float(scene.sky_top.z);
  sh.sky_bottom_r = float(scene.sky_bottom.x), sh.sky_bottom_g = float(scene.sky_bottom.y);
  sh.sky_bottom_b = float(scene.sky_bottom.z);
  sh.weight = 1.0f;  // samples are summed, and the sum scaled by 1/spp once (to_image)
  return sh;
}

template <typename T>
const T* data_or_null(const std::vector<T>& v) { return v.empty() ? nullptr : v.data(); }

/// Counts active slots (for the ray statistics).
size_t active(const std::vector<float>& w4) {
  size_t n = 0;
  for (size_t i = 3; i < w4.size(); i += 4) n += w4[i] != 0.0f;
  return n;
}

/// The image of the samples' sum: each value times 1/spp (one rounding, the same on every path).
Image to_image(const std::vector<float>& accum, int width, int height, int spp) {
  const float scale = 1.0f / float(spp);
  Image img;
  img.width = width;
  img.height = height;
  img.rgb.resize(size_t(width) * height * 3);
  for (size_t i = 0; i < size_t(width) * height; ++i)
    for (int c = 0; c < 3; ++c) img.rgb[3 * i + c] = accum[4 * i + c] * scale;
  return img;
}

}  // namespace

const ShadeBuffers& Renderer::shade_buffers(const World& world) {
  if (sb_world_ == &world && sb_version_ == world.buffers().blas_version) {
    if (sb_lights_ != world.lights_version() || sb_materials_ != world.materials_version()) update_shading(world, sb_);
    update_shade_buffers(world, sb_);
  } else {
    sb_ = make_shade_buffers(world);
    sb_world_ = &world;
    sb_version_ = world.buffers().blas_version;
  }
  sb_lights_ = world.lights_version(), sb_materials_ = world.materials_version();
  return sb_;
}

/// The host path's per-pixel arrays. Kept across frames, so a frame of the same size allocates
/// (and page-faults in) nothing: rt_shade_slot rewrites every slot's shadow records before use.
struct Renderer::HostArrays {
  std::vector<RtRay> rays, shadow;
  std::vector<RtHit> hits;
  std::vector<float> weight, accum, image, shadow_w;  ///< accum: the current sample's sum; image: the samples'
  std::vector<uint8_t> occ;
};

/// Host path: the same stages as the kernels, as loops over slots, tracing with any tracer.
Image Renderer::render_host(const World& world, const ShadeBuffers& sb, const RenderOptions& opt, RenderStats& st) {
  Tracer& tracer = tracer_;
  const SceneDesc& scene = world.scene();
  RtCamera cam = make_camera(scene.camera, opt.width, opt.height);
  const PixelRect r = opt.region();
  const size_t n = r.pixel_count(), L = sb.lights.size();
  RtShade sh = shade_params(scene, sb, n);
  sh.width = uint32_t(r.width);
  const SceneBuffers& bufs = world.buffers();
  RtShadeView v{bufs.tris.data(), bufs.instances.data(), sb.world_from_object.data(), data_or_null(sb.attribs),
                sb.materials.data(), data_or_null(sb.lights), data_or_null(world.textures().texels)};
  if (!host_) host_ = std::make_unique<HostArrays>();
  HostArrays& a = *host_;
  a.rays.resize(n), a.shadow.resize(n * L), a.weight.resize(4 * n), a.accum.resize(4 * n);
  a.shadow_w.resize(4 * n * L);
  a.image.assign(4 * n, 0.0f);
  std::vector<RtRay>&rays = a.rays, &shadow = a.shadow;
  std::vector<RtHit>& hits = a.hits;
  std::vector<float>&weight = a.weight, &accum = a.accum, &image = a.image, &shadow_w = a.shadow_w;
  std::vector<uint8_t>& occ = a.occ;
  Timer t;
  st.variant = "host shading (" + sb.describe() + ")";
  for (int s = 0; s < opt.spp; ++s) {
    t.reset();
    const uint32_t sample = uint32_t(opt.first_sample + s);
    parallel_for(n, 0, [&](size_t b, size_t e) {
      for (size_t i = b; i < e; ++i) {
        rays[i] = rt_camera_ray(&cam, uint32_t(r.x + i % r.width), uint32_t(r.y + i / r.width), sample, opt.seed);
        weight[4 * i] = weight[4 * i + 1] = weight[4 * i + 2] = sh.weight;
        weight[4 * i + 3] = 1.0f;
        rt_zero_sample(uint32_t(i), accum.data());
      }
    });
    st.shade_ms += t.ms();
    for (int depth = 0; depth <= opt.max_depth; ++depth) {
      size_t live = active(weight);
      if (live == 0) break;
      (depth == 0 ? st.primary_rays : st.secondary_rays) += live;
      t.reset();
      tracer.closest(rays, hits);
      st.trace_ms += t.ms();
      t.reset();
      int last = depth == opt.max_depth;
      parallel_for(n, 0, [&](size_t b, size_t e) {
        for (size_t i = b; i < e; ++i)
          rt_shade_slot(uint32_t(i), v, &sh, last, rays.data(), hits.data(), weight.data(), accum.data(), shadow.data(),
                        shadow_w.data());
      });
      st.shade_ms += t.ms();
      if (L == 0) continue;
      size_t shadows = 0;
      for (size_t k = 0; k < n * L; ++k) shadows += shadow_w[4 * k + 3] != 0.0f;
      st.shadow_rays += shadows;
      t.reset();
      tracer.occluded(shadow, occ);
      st.trace_ms += t.ms();
      t.reset();
      parallel_for(n, 0, [&](size_t b, size_t e) {
        for (size_t i = b; i < e; ++i) rt_accumulate_slot(uint32_t(i), &sh, occ.data(), shadow_w.data(), accum.data());
      });
      st.shade_ms += t.ms();
    }
    t.reset();
    parallel_for(n, 0, [&](size_t b, size_t e) {
      for (size_t i = b; i < e; ++i) rt_add_sample(uint32_t(i), accum.data(), image.data());
    });
    st.shade_ms += t.ms();
    if (opt.progress) opt.progress(s + 1, opt.spp);
  }
  return to_image(image, r.width, r.height, opt.spp);
}

/// Sets kernel arguments first, first + 1, ... to the buffers.
static void set_buffers(cl::Kernel& k, cl_uint first, std::initializer_list<const cl::Buffer*> buffers) {
  for (const cl::Buffer* b : buffers) k.setArg(first++, *b);
}

/// Device path: every stage in kernels of render.cl; only the image comes back. Buffers are
/// kept from frame to frame while what they hold stays valid.
struct Renderer::KernelPath {
  std::unique_ptr<ClTracer> tracer;  ///< the render program (render.cl, shading switches)
  std::vector<std::string> defines;
  const World* attr_world = nullptr;    ///< world and BLAS version the attribute and light
  uint64_t attr_version = 0;            ///< buffers were made for
  const World* tex_world = nullptr;     ///< world and Textures::version of the texture buffer
  uint64_t tex_version = 0;
  uint64_t lights_version = 0;          ///< World::lights_version the light buffer holds
  const World* slots_world = nullptr;   ///< world, TLAS and shading versions of the per
  uint64_t slots_tlas = 0, slots_materials = 0;  ///< instance slot buffers
  cl::Buffer wfo_b, mat_b;              ///< world_from_object and material per instance slot
  cl::Buffer attr, tex, lights;         ///< per triangle slot, per texel, per light
  size_t pixels = 0, light_count = 0;   ///< what the per-pixel buffers were made for
  cl::Buffer rays, hits, weight, shadow, shadow_w, occ, accum, image, counters;  ///< accum: a sample's sum
  cl::Kernel camera_k, shade_k, accum_k, add_k;

  Image render(const World& world, const ShadeBuffers& sb, ClTracer& base, const RenderOptions& opt, RenderStats& st);
};

Image Renderer::KernelPath::render(const World& world, const ShadeBuffers& sb, ClTracer& base, const RenderOptions& opt,
                               RenderStats& st) {
  const SceneDesc& scene = world.scene();
  if (!tracer || defines != sb.defines()) {
    defines = sb.defines();
    tracer = std::make_unique<ClTracer>(base.context_ptr(), !sb.lights.empty(), "render.cl", defines, base.layout());
  }
  ClContext& cl = tracer->context();
  const PixelRect r = opt.region();
  const size_t n = r.pixel_count(), L = sb.lights.size();
  RtShade sh = shade_params(scene, sb, n);
  sh.width = uint32_t(r.width);
  RtCamera cam = make_camera(scene.camera, opt.width, opt.height);
  Timer t;
  // The render program traces the base tracer's arrays (Device::bind gave them): one copy of
  // them on the device.
  tracer->share_scene(base);
  cl::CommandQueue& q = cl.queue();
  // The per-pixel buffers first: the largest, so a device too small fails before the uploads.
  bool fresh = pixels != n || light_count != L;
  if (fresh) {
    pixels = 0;
    rays = hits = weight = shadow = shadow_w = occ = accum = image = cl::Buffer();  // give the memory back first
    rays = cl.buffer(CL_MEM_READ_WRITE, n * sizeof(RtRay), "rays");
    hits = cl.buffer(CL_MEM_READ_WRITE, n * sizeof(RtHit), "hits");
    weight = cl.buffer(CL_MEM_READ_WRITE, n * 16, "ray weights");
    shadow = cl.buffer(CL_MEM_READ_WRITE, n * L * sizeof(RtRay), "shadow rays");
    shadow_w = cl.buffer(CL_MEM_READ_WRITE, n * L * 16, "shadow weights");
    occ = cl.buffer(CL_MEM_READ_WRITE, n * L, "occlusion flags");
    accum = cl.buffer(CL_MEM_READ_WRITE, n * 16, "sample sums");
    image = cl.buffer(CL_MEM_READ_WRITE, n * 16, "image");
    counters = cl.buffer(CL_MEM_READ_WRITE, 2 * sizeof(cl_uint), "ray counters");
    pixels = n, light_count = L;
  }
  auto upload = [&](const void* data, size_t bytes, const char* what) { return cl.upload(CL_MEM_READ_ONLY, data, bytes, what); };
  const Textures& textures = world.textures();
  if (tex_world != &world || tex_version != textures.version) {
    tex_world = nullptr;
    tex = upload(data_or_null(textures.texels), textures.texels.size() * 4, "textures");
    tex_world = &world, tex_version = textures.version;
  }
  if (attr_world != &world || attr_version != world.buffers().blas_version) {
    attr_world = nullptr;
    attr = upload(data_or_null(sb.attribs), sb.attribs.size() * sizeof(RtTriAttrib), "attributes");
    lights = upload(data_or_null(sb.lights), sb.lights.size() * sizeof(RtLight), "lights");
    attr_world = &world, attr_version = world.buffers().blas_version;
    lights_version = world.lights_version();
  } else if (lights_version != world.lights_version()) {
    lights = upload(data_or_null(sb.lights), sb.lights.size() * sizeof(RtLight), "lights");
    lights_version = world.lights_version();
  }
  cl::Buffer cam_b = upload(&cam, sizeof cam, "camera"), shade_b = upload(&sh, sizeof sh, "shading constants");
  // Per instance slot, in the TLAS's order: the transforms change with the TLAS, the materials
  // with it and with set_material.
  if (slots_world != &world || slots_tlas != world.buffers().tlas_version) {
    slots_world = nullptr;
    wfo_b = upload(sb.world_from_object.data(), sb.world_from_object.size() * 4, "instance transforms");
    mat_b = upload(sb.materials.data(), sb.materials.size() * sizeof(RtMaterial), "materials");
    slots_world = &world, slots_tlas = world.buffers().tlas_version, slots_materials = world.materials_version();
  } else if (slots_materials != world.materials_version()) {
    mat_b = upload(sb.materials.data(), sb.materials.size() * sizeof(RtMaterial), "materials");
    slots_materials = world.materials_version();
  }
  const cl_uint zero = 0;
  cl.guard("clEnqueueFillBuffer", [&] {
    q.enqueueFillBuffer(image, 0.0f, 0, n * 16);
    q.enqueueFillBuffer(counters, zero, 0, 2 * sizeof(cl_uint));
    // The shading kernel marks a slot's unused shadow ray invalid by its tmin alone; the trace
    // kernel reads the whole record, so the buffer starts out zeroed rather than undefined.
    if (fresh && L > 0) q.enqueueFillBuffer(shadow, 0.0f, 0, n * L * sizeof(RtRay));
    return q.finish();
  });
  st.compile_ms += tracer->compile_ms();
  st.upload_ms += t.ms() - tracer->compile_ms();
  st.variant = tracer->variant().describe() + "; " + sb.describe();
  cl.guard("clCreateKernel", [&] {
    camera_k = cl::Kernel(tracer->program(), "rt_camera_kernel");
    shade_k = cl::Kernel(tracer->program(), "rt_shade_kernel");
    accum_k = cl::Kernel(tracer->program(), "rt_accumulate_kernel");
    add_k = cl::Kernel(tracer->program(), "rt_add_sample_kernel");
    set_buffers(shade_k, 0, {&tracer->tris_buffer(), &tracer->instances_buffer(), &wfo_b, &attr, &mat_b, &lights, &tex, &shade_b});
    set_buffers(shade_k, 9, {&rays, &hits, &weight, &accum, &shadow, &shadow_w, &counters});
    set_buffers(accum_k, 0, {&shade_b, &occ, &shadow_w, &accum});
    set_buffers(add_k, 0, {&accum, &image});
    add_k.setArg(2, cl_uint(n));
    camera_k.setArg(0, cam_b);
    camera_k.setArg(2, cl_uint(opt.seed));
    camera_k.setArg(3, rays);
    camera_k.setArg(4, weight);
    camera_k.setArg(5, accum);
    camera_k.setArg(6, sh.weight);
    camera_k.setArg(7, cl_uint(r.x));
    camera_k.setArg(8, cl_uint(r.y));
    camera_k.setArg(9, cl_uint(r.width));
    camera_k.setArg(10, cl_uint(n));
    return 0;
  });
  for (int s = 0; s < opt.spp; ++s) {
    camera_k.setArg(1, cl_uint(opt.first_sample + s));
    st.shade_ms += tracer->run(camera_k, n);
    st.primary_rays += n;
    for (int depth = 0; depth <= opt.max_depth; ++depth) {
      if (depth > 0 && !sb.mirror) break;
      st.trace_ms += tracer->closest_on_device(rays, hits, n);
      shade_k.setArg(8, cl_int(depth == opt.max_depth));
      st.shade_ms += tracer->run(shade_k, n);
      if (L == 0) continue;
      st.trace_ms += tracer->occluded_on_device(shadow, occ, n * L);
      st.shade_ms += tracer->run(accum_k, n);
    }
    st.shade_ms += tracer->run(add_k, n);
    if (opt.progress) opt.progress(s + 1, opt.spp);
  }
  std::vector<float> sum(4 * n);
  cl_uint counts[2] = {0, 0};
  cl.guard("clEnqueueReadBuffer", [&] { return q.enqueueReadBuffer(image, CL_TRUE, 0, sum.size() * 4, sum.data()); });
  cl.guard("clEnqueueReadBuffer", [&] { return q.enqueueReadBuffer(counters, CL_TRUE, 0, sizeof counts, counts); });
  st.shadow_rays += counts[0];
  st.secondary_rays += counts[1];
  st.clock_note = cl.kernel_clock_note();
  return to_image(sum, r.width, r.height, opt.spp);
}

Renderer::Renderer(Tracer& tracer) : tracer_(tracer) {}
Renderer::~Renderer() = default;

size_t available_host_memory() {
  std::ifstream in("/proc/meminfo");
  std::string key;
  size_t kib = 0;
  while (in >> key) {
    if (key == "MemAvailable:" && in >> kib) return kib * 1024;
    in.ignore(1 << 10, '\n');
  }
  return 0;
}

size_t render_host_bytes(size_t pixels, size_t lights, bool device) {
  // Host path: rays, hits, weights, the sample sums, shadow rays, their weights and flags;
  // both paths: the image sum (read back), linear RGB and the 8-bit PNG rows.
  size_t per_pixel = 16 + 12 + 3;
  if (!device) per_pixel += sizeof(RtRay) + sizeof(RtHit) + 16 + 16 + lights * (sizeof(RtRay) + 16 + 1);
  return pixels * per_pixel;
}

Image Renderer::render(const World& world, const RenderOptions& opt, RenderStats& st) {
  // Whoever owns the tracer gives it the scene (Device::bind); the renderer uploads no BVH.
  if (!tracer_.holds(world.buffers()))
    throw Error(tracer_.name(), "render: the tracer does not hold the world's current buffers (set_scene first)");
  const ShadeBuffers& sb = shade_buffers(world);
  bool device = dynamic_cast<ClTracer*>(&tracer_) != nullptr;
  const PixelRect r = opt.region();
  std::string problem = tile_problem(r, opt.width, opt.height);
  if (!problem.empty()) throw Error("render tile", problem);
  if (opt.spp < 1) throw Error("render spp", std::to_string(opt.spp) + " is not a positive number of samples");
  if (opt.first_sample < 0 || opt.first_sample > INT_MAX - opt.spp)
    throw Error("render first_sample", std::to_string(opt.first_sample) + " is negative or too large");
  size_t need = render_host_bytes(r.pixel_count(), sb.lights.size(), device);
  size_t have = available_host_memory();
  if (have && need > have) {
    std::ostringstream m;
    m.precision(3);
    m << "needs about " << double(need) / double(1ull << 30) << " GiB of host memory"
      << (device ? "" : " (host shading)") << ", more than the " << double(have) / double(1ull << 30)
      << " GiB available (MemAvailable)";
    throw Error("render " + std::to_string(opt.width) + "x" + std::to_string(opt.height), m.str());
  }
  if (auto* cl = dynamic_cast<ClTracer*>(&tracer_)) {
    if (!kernels_) kernels_ = std::make_unique<KernelPath>();
    return kernels_->render(world, sb, *cl, opt, st);
  }
  return render_host(world, sb, opt, st);
}

std::string tile_problem(const PixelRect& t, int width, int height) {
  auto size = [](int w, int h) { return std::to_string(w) + "x" + std::to_string(h); };
  if (t.width <= 0 || t.height <= 0) return "the tile is " + size(t.width, t.height) + ", which holds no pixels";
  if (t.x < 0 || t.y < 0 || t.width > width - t.x || t.height > height - t.y)
    return "the " + size(t.width, t.height) + " tile at (" + std::to_string(t.x) + ", " + std::to_string(t.y) +
           ") is not inside the " + size(width, height) + " image";
  return "";
}

Image render(const World& world, Tracer& tracer, const RenderOptions& opt, RenderStats& st) {
  tracer.set_scene(world.buffers());
  Renderer r(tracer);
  return r.render(world, opt, st);
}

Image8 to_srgb8(const Image& image) {
  Image8 out{image.width, image.height, std::vector<uint8_t>(image.rgb.size())};
  for (size_t i = 0; i < out.rgb.size(); ++i) out.rgb[i] = uint8_t(std::lround(255.0f * srgb_encode(image.rgb[i])));
  return out;
}

void write_png(const Image& image, const std::string& path) { write_png(to_srgb8(image), path); }

void write_png(const Image8& image, const std::string& path) {
  struct Sink {
    std::string data;
  } sink;
  auto write = [](void* ctx, void* data, int size) {
    static_cast<Sink*>(ctx)->data.append(static_cast<char*>(data), size_t(size));
  };
  if (!stbi_write_png_to_func(write, &sink, image.width, image.height, 3, image.rgb.data(), image.width * 3))
    throw Error(path, "PNG encoding failed");
  write_file_atomic(path, sink.data);
}

Image8 read_png(const std::string& path) {
  std::string file = read_file(path, SIZE_MAX, Pipes::accepted, "an image");
  if (file.size() > size_t(INT_MAX)) throw Error(path, "is too large for an image");
  int w = 0, h = 0, n = 0;
  unsigned char* px =
      stbi_load_from_memory(reinterpret_cast<const unsigned char*>(file.data()), int(file.size()), &w, &h, &n, 3);
  if (!px) throw Error(path, std::string("cannot read the image: ") + stbi_failure_reason());
  Image8 out{w, h, std::vector<uint8_t>(px, px + size_t(w) * size_t(h) * 3)};
  stbi_image_free(px);
  return out;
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
