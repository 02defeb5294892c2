// The public Device (include/clrt/clrt.h) over the internal tracers and renderer.
#include <algorithm>
#include <cstring>

#include <clrt/names.h>

#include "api_impl.h"
#include "trace/cl_tracer.h"
#include "trace/contains.h"
#include "trace/host_tracer.h"
#include "trace/runner_choice.h"

namespace clrt {

// A caller's Ray array is traced in place as RtRay records: the same floats at the same offsets.
static_assert(sizeof(Ray) == sizeof(RtRay) && alignof(Ray) == alignof(RtRay), "Ray must have RtRay's layout");
static_assert(offsetof(Ray, origin) == offsetof(RtRay, o_x) && offsetof(Ray, tmin) == offsetof(RtRay, tmin) &&
                  offsetof(Ray, direction) == offsetof(RtRay, d_x) && offsetof(Ray, tmax) == offsetof(RtRay, tmax),
              "Ray must have RtRay's layout");
static_assert(sizeof(Hit) == 20, "Hit is the 20-byte hit file record");
static_assert(kInvalidId == RT_INVALID, "one invalid id");
static_assert(sizeof(RayD) == sizeof(RtRayD) && offsetof(RayD, tmin) == offsetof(RtRayD, tmin) &&
                  offsetof(RayD, direction) == offsetof(RtRayD, d_x) && offsetof(RayD, tmax) == offsetof(RtRayD, tmax),
              "RayD must have RtRayD's layout");

namespace {

/// The tracer a device spec names (host, auto, cl, cl:P:D), and why it was chosen.
std::unique_ptr<Tracer> make_tracer(const std::string& spec, int threads, Layout layout, Packets packets,
                                    std::string& why) {
  if (threads < 0) throw Error("threads", std::to_string(threads) + " is negative (0: all cores)");
  const DeviceSpec asked = parse_device_spec(spec);
  if (asked.kind == DeviceSpec::Kind::host_double) {
    why = "as asked";
    return std::make_unique<HostTracer>(Precision::dual, threads, Layout::binary, Packets::off);
  }
  if (asked.kind == DeviceSpec::Kind::host) {
    why = "as asked";
  } else if (asked.kind == DeviceSpec::Kind::automatic) {
    std::vector<ClDeviceInfo> devices = list_cl_devices();
    RunnerChoice choice = choose_runner(devices);
    why = choice.why;
    if (!choice.host())
      return std::make_unique<ClTracer>(std::make_shared<ClContext>(devices[size_t(choice.index)].spec()), false,
                                        "trace.cl", std::vector<std::string>{}, layout, packets);
  } else {
    auto context = std::make_shared<ClContext>(spec);
    why = context->why();
    return std::make_unique<ClTracer>(context, false, "trace.cl", std::vector<std::string>{}, layout, packets);
  }
  return std::make_unique<HostTracer>(Precision::single, threads, layout, packets);
}

}  // namespace

std::vector<DeviceInfo> list_devices() {
  std::vector<DeviceInfo> out;
  for (const ClDeviceInfo& d : list_cl_devices()) {
    DeviceInfo i;
    i.spec = d.spec();
    i.platform_name = d.platform_name, i.name = d.name, i.type = d.type, i.version = d.version;
    i.c_version = d.c_version;
    i.compute_units = d.compute_units, i.clock_mhz = d.clock_mhz;
    i.global_mem = d.global_mem, i.max_alloc = d.max_alloc, i.local_mem = d.local_mem;
    i.max_work_group = d.max_work_group;
    i.fp64 = d.fp64, i.correctly_rounded_div = d.correctly_rounded_div, i.unified_memory = d.unified_memory;
    i.rank = describe(classify(d));
    out.push_back(i);
  }
  return out;
}

std::pair<std::string, std::string> auto_device() {
  std::vector<ClDeviceInfo> devices = list_cl_devices();
  RunnerChoice best = choose_runner(devices);
  return {best.host() ? "host" : devices[size_t(best.index)].spec(), best.why};
}

std::pair<std::string, std::string> cl_device() {
  std::vector<ClDeviceInfo> devices = list_cl_devices();
  RunnerChoice cl = choose_cl_device(devices);
  return {cl.host() ? "" : devices[size_t(cl.index)].spec(), cl.why};
}

std::vector<std::string> platforms_without_devices() {
  std::vector<std::string> empty;
  list_cl_devices(&empty);
  return empty;
}

const World& Device::Impl::bind(const Scene& scene, const char* what) {
  const Scene::Impl& s = scene.impl();
  const World& world = s.built(what);
  const SceneBuffers& b = world.buffers();
  if (&s != this->scene || s.generation != generation) {
    // Another scene, or the same one rebuilt: the renderer's arrays belong to the old world.
    renderer.reset();
    blas_version = tlas_version = ~0ull;
  }
  if (b.blas_version != blas_version || b.tlas_version != tlas_version) {
    tracer->set_scene(b);
    this->scene = &s;
    generation = s.generation;
    blas_version = b.blas_version;
    tlas_version = b.tlas_version;
  }
  return world;
}

Device::Device(const std::string& spec, const DeviceOptions& options) : impl_(std::make_unique<Impl>()) {
  Impl& im = *impl_;
  im.layout = options.layout.value_or(Layout::wide);
  if (parse_device_spec(spec).kind == DeviceSpec::Kind::host_double) {
    if (options.layout && *options.layout != Layout::binary)
      throw Error("layout", std::string(layout_name(*options.layout)) + ": host:double walks the binary layout");
    im.layout = Layout::binary;
  }
  im.tracer = make_tracer(spec, options.threads, im.layout, options.packets, im.why);
}

Device::~Device() = default;
Device::Device(Device&&) noexcept = default;
Device& Device::operator=(Device&&) noexcept = default;

std::string Device::name() const { return impl_->tracer->name(); }
std::string Device::why() const { return impl_->why; }
Layout Device::layout() const { return impl_->layout; }
TraceTimings Device::timings() const { return impl_->tracer->timings(); }

void Device::Impl::trace_closest(const Scene& scene, const Ray* rays, size_t count, const RayMasks& masks) {
  bind(scene, "closest");
  if (count > 0) tracer->closest(RaySpan(reinterpret_cast<const RtRay*>(rays), count), hits, masks);
}

void Device::closest(const Scene& scene, const Ray* rays, size_t count, Hit* hits, const RayMasks& masks) {
  if (count > 0 && (!rays || !hits)) throw Error("closest", "null ray or hit array");
  impl_->trace_closest(scene, rays, count, masks);
  for (size_t i = 0; i < count; ++i) {
    const RtHit& h = impl_->hits[i];
    hits[i] = Hit{h.t, h.u, h.v, h.instance_id, h.prim_id};
  }
}

void Device::closest(const Scene& scene, const Ray* rays, size_t count, const HitArrays& out, const RayMasks& masks) {
  if (count > 0 && (!rays || !out.t || !out.u || !out.v || !out.instance || !out.primitive))
    throw Error("closest", "null ray or hit array");
  impl_->trace_closest(scene, rays, count, masks);
  for (size_t i = 0; i < count; ++i) {
    const RtHit& h = impl_->hits[i];
    out.t[i] = h.t, out.u[i] = h.u, out.v[i] = h.v, out.instance[i] = h.instance_id, out.primitive[i] = h.prim_id;
  }
}

void Device::any(const Scene& scene, const Ray* rays, size_t count, uint8_t* occluded, const RayMasks& masks) {
  Impl& im = *impl_;
  im.bind(scene, "any");
  if (count == 0) return;
  if (!rays || !occluded) throw Error("any", "null ray or result array");
  im.tracer->occluded(RaySpan(reinterpret_cast<const RtRay*>(rays), count), im.flags, masks);
  std::memcpy(occluded, im.flags.data(), count);
}

namespace {

/// The double tracer behind a device, or null for a float one.
HostTracer* double_tracer(Tracer& t) {
  auto* h = dynamic_cast<HostTracer*>(&t);
  return h && h->precision() == Precision::dual ? h : nullptr;
}

/// Double rays rounded to the float rays a float device traces.
std::vector<Ray> rounded(const RayD* rays, size_t count) {
  std::vector<Ray> out(count);
  for (size_t i = 0; i < count; ++i) {
    for (int k = 0; k < 3; ++k) {
      out[i].origin[k] = float(rays[i].origin[k]);
      out[i].direction[k] = float(rays[i].direction[k]);
    }
    out[i].tmin = float(rays[i].tmin);
    out[i].tmax = float(rays[i].tmax);
  }
  return out;
}

}  // namespace

void Device::closest(const Scene& scene, const RayD* rays, size_t count, HitD* hits, const RayMasks& masks) {
  if (count > 0 && (!rays || !hits)) throw Error("closest", "null ray or hit array");
  Impl& im = *impl_;
  im.bind(scene, "closest");
  if (count == 0) return;
  if (HostTracer* d = double_tracer(*im.tracer)) {
    std::vector<ExactHit> exact(count);
    d->closest_exact(reinterpret_cast<const RtRayD*>(rays), count, exact.data(), masks);
    for (size_t i = 0; i < count; ++i) hits[i] = HitD{exact[i].t, exact[i].u, exact[i].v, exact[i].instance_id, exact[i].prim_id};
    return;
  }
  std::vector<Ray> fr = rounded(rays, count);
  im.trace_closest(scene, fr.data(), count, masks);
  for (size_t i = 0; i < count; ++i) {
    const RtHit& h = im.hits[i];
    hits[i] = HitD{h.t, h.u, h.v, h.instance_id, h.prim_id};
  }
}

void Device::any(const Scene& scene, const RayD* rays, size_t count, uint8_t* occluded, const RayMasks& masks) {
  if (count > 0 && (!rays || !occluded)) throw Error("any", "null ray or result array");
  Impl& im = *impl_;
  im.bind(scene, "any");
  if (count == 0) return;
  if (HostTracer* d = double_tracer(*im.tracer)) {
    d->occluded_exact(reinterpret_cast<const RtRayD*>(rays), count, occluded, masks);
    return;
  }
  std::vector<Ray> fr = rounded(rays, count);
  any(scene, fr.data(), count, occluded, masks);
}

void Device::all(const Scene& scene, const Ray* rays, size_t count, AllHits& out, size_t max_hits,
                 const RayMasks& masks) {
  Impl& im = *impl_;
  im.bind(scene, "all");
  if (count > 0 && !rays) throw Error("all", "null ray array");
  HitLists lists;
  im.tracer->all(RaySpan(reinterpret_cast<const RtRay*>(rays), count), max_hits, true, masks, lists);
  out.first = std::move(lists.first);
  out.counts = std::move(lists.counts);
  out.hits.resize(lists.hits.size());
  for (size_t i = 0; i < lists.hits.size(); ++i) {
    const RtHit& h = lists.hits[i];
    out.hits[i] = Hit{h.t, h.u, h.v, h.instance_id, h.prim_id};
  }
  if (out.first.empty()) out.first.assign(1, 0);
}

void Device::count(const Scene& scene, const Ray* rays, size_t count, uint32_t* counts, const RayMasks& masks) {
  Impl& im = *impl_;
  im.bind(scene, "count");
  if (count == 0) return;
  if (!rays || !counts) throw Error("count", "null ray or count array");
  HitLists lists;
  im.tracer->all(RaySpan(reinterpret_cast<const RtRay*>(rays), count), 0, false, masks, lists);
  std::memcpy(counts, lists.counts.data(), count * sizeof(uint32_t));
}

void Device::contains(const Scene& scene, const float* points, size_t count, uint8_t* inside, const RayMasks& masks) {
  Impl& im = *impl_;
  im.bind(scene, "contains");
  if (count == 0) return;
  if (!points || !inside) throw Error("contains", "null point or result array");
  contains_points(*im.tracer, points, count, inside, masks);
}

double Device::prepare(const Scene& scene) {
  impl_->bind(scene, "prepare");
  auto* cl = dynamic_cast<ClTracer*>(impl_->tracer.get());
  return cl ? cl->upload_ms() : 0;
}

std::string Device::kernel_variant() const {
  auto* cl = dynamic_cast<const ClTracer*>(impl_->tracer.get());
  return cl ? cl->variant().describe() : "";
}

std::string Device::walk() const { return impl_->tracer->walk(); }

double Device::compile_ms() const {
  auto* cl = dynamic_cast<const ClTracer*>(impl_->tracer.get());
  return cl ? cl->compile_ms() : 0;
}

std::vector<Hit> Device::closest(const Scene& scene, const std::vector<Ray>& rays) {
  std::vector<Hit> hits(rays.size());
  closest(scene, rays.data(), rays.size(), hits.data());
  return hits;
}

std::vector<uint8_t> Device::any(const Scene& scene, const std::vector<Ray>& rays) {
  std::vector<uint8_t> flags(rays.size());
  any(scene, rays.data(), rays.size(), flags.data());
  return flags;
}

namespace {

Image render_image(Device::Impl& im, const Scene& scene, const RenderOptions& options, RenderStats& stats) {
  const World& world = im.bind(scene, "render");
  if (!im.renderer) im.renderer = std::make_unique<Renderer>(*im.tracer);
  // bind() is the one place the tracer is given the scene: the renderer traces through it, and
  // the device path's render program shares its buffers (ClTracer::share_scene).
  return im.renderer->render(world, options, stats);
}

}  // namespace

RenderStats Device::render(const Scene& scene, const RenderOptions& options, float* rgb) {
  RenderStats stats;
  Image image = render_image(*impl_, scene, options, stats);
  std::copy(image.rgb.begin(), image.rgb.end(), rgb);
  return stats;
}

RenderStats Device::render(const Scene& scene, const RenderOptions& options, std::vector<float>& rgb) {
  RenderStats stats;
  rgb = render_image(*impl_, scene, options, stats).rgb;
  return stats;
}

RenderStats Device::render_srgb8(const Scene& scene, const RenderOptions& options, uint8_t* rgb) {
  RenderStats stats;
  Image8 image = to_srgb8(render_image(*impl_, scene, options, stats));
  std::copy(image.rgb.begin(), image.rgb.end(), rgb);
  return stats;
}

}  // namespace clrt
