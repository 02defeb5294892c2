#include "cl_tracer.h"

#include <algorithm>
#include <cstdlib>

#include "core/error.h"
#include "core/timer.h"
#include "walk.h"

namespace clrt {

std::vector<std::string> KernelVariant::defines() const {
  std::vector<std::string> d;
  if (single) d.push_back("RT_SINGLE");
  if (occlusion) d.push_back("RT_OCCLUSION");
  if (layout != Layout::binary) d.push_back("RT_WIDE");
  if (layout == Layout::compressed) d.push_back("RT_QUANT");
  if (packets) d.push_back("RT_PACKETS");
  if (gpu) d.push_back("RT_GPU");
  if (masks) d.push_back("RT_MASKS");
  if (all) d.push_back("RT_ALL");
  return d;
}

std::string KernelVariant::describe() const {
  std::string s = single ? "single" : "tlas";
  if (occlusion) s += "+occlusion";
  s += single ? " (one identity instance: no TLAS walk, no transform" : " (two-level walk";
  s += occlusion ? "; any-hit kernel for shadow/occlusion rays" : "; no occlusion kernel";
  s += layout == Layout::wide         ? "; wide layout: 8-wide nodes, 4-triangle packets)"
       : layout == Layout::compressed ? "; compressed layout: 8-wide nodes with 8-bit boxes, 4-triangle packets)"
                                      : "; binary layout)";
  if (packets) s.insert(s.size() - 1, "; packet kernels: 8 rays a work-item");
  if (gpu)
    s.insert(s.size() - 1, layout == Layout::binary ? "; GPU walk: 4-byte stack entries, popped boxes tested again"
                                                    : "; GPU walk: scalar child tests, 5-byte stack entries");
  if (masks) s.insert(s.size() - 1, "; instance and ray masks");
  if (all) s.insert(s.size() - 1, "; all-hits kernel");
  return s;
}

KernelVariant choose_variant(const SceneBuffers& scene, bool occlusion, Layout layout, bool packets, bool gpu,
                             bool masks, bool all) {
  KernelVariant v;
  v.masks = masks || scene.has_masks;
  v.all = all;
  v.single = scene.single;
  v.occlusion = occlusion;
  v.layout = layout;
  v.packets = packets && layout == Layout::wide;
  v.gpu = gpu;
  return v;
}

ClTracer::ClTracer(std::shared_ptr<ClContext> context, bool occlusion, std::string program,
                   std::vector<std::string> extra_defines, Layout layout, Packets packets)
    : cl_(std::move(context)),
      want_occlusion_(occlusion),
      program_file_(std::move(program)),
      extra_defines_(std::move(extra_defines)),
      layout_(layout),
      packets_(packets) {}

bool ClTracer::packet_kernels() const {
  return layout_ == Layout::wide &&
         (packets_ == Packets::on || (packets_ == Packets::automatic && cl_->info().type == "CPU"));
}

bool ClTracer::use_packets(RaySpan rays, const RayMasks& masks) {
  const char* unsupported = layout_ != Layout::wide ? "packets walk the wide layout"
                            : packets_ == Packets::automatic && !packet_kernels()
                                ? "a GPU walks single rays: the packet kernels are shaped for CPU devices"
                            : masks.per_ray ? "the rays have masks of their own: a packet's lanes share one"
                                            : nullptr;
  return choose_packets(packets_, rays, RT_PKW_CL, unsupported, walk_);
}

std::string ClTracer::name() const {
  auto has = [&](const char* d) { return std::find(extra_defines_.begin(), extra_defines_.end(), d) != extra_defines_.end(); };
  bool slab = has("RT_PLAIN_SLAB"), tri = has("RT_PLAIN_TRIANGLE");
  std::string methods = slab && tri ? " plain slab+triangle," : slab ? " plain slab," : tri ? " plain triangle," : "";
  std::string layout = layout_ == Layout::binary ? " " : std::string(" ") + layout_name(layout_) + " ";
  if (layout_ == Layout::wide && packets_ == Packets::on) layout = " wide, packets ";
  return cl_->info().spec() + methods + layout + cl_->info().name;
}

void ClTracer::ensure_program(bool occlusion, bool masks, bool all) {
  want_masks_ = want_masks_ || masks;
  want_all_ = want_all_ || all;
  // GPUs get the GPU-shaped walks (docs/performance.md: their compiler figures).
  // CLRT_TEST_GPU_WALK=1 gives them to any device and =0 the CPU walks to any device: the
  // Oclgrind check runs both on its simulator, which says it is a GPU (tests/oclgrind).
  const char* force = std::getenv("CLRT_TEST_GPU_WALK");
  const std::string forced = force ? force : "";
  const bool gpu = forced == "1" || (forced != "0" && cl_->info().type.find("GPU") != std::string::npos) ||
                   std::find(extra_defines_.begin(), extra_defines_.end(), "RT_GPU") != extra_defines_.end();
  KernelVariant v = choose_variant(*scene_, occlusion || want_occlusion_ || (program_ && variant_.occlusion), layout_,
                                   packet_kernels(), gpu, want_masks_, want_all_);
  if (program_ && v == variant_) {
    compile_ms_ = 0;
    return;
  }
  Timer t;
  std::vector<std::string> defines = v.defines();
  for (const std::string& d : extra_defines_)
    if (std::find(defines.begin(), defines.end(), d) == defines.end()) defines.push_back(d);
  program_ = &cl_->program(program_file_, defines);
  compile_ms_ = t.ms();
  variant_ = v;
  cl_->guard("clCreateKernel", [&] {
    closest_ = cl::Kernel(*program_, "rt_closest_kernel");
    if (v.occlusion) occluded_ = cl::Kernel(*program_, "rt_occluded_kernel");
    if (v.packets) closest_packets_ = cl::Kernel(*program_, "rt_closest_packets_kernel");
    if (v.packets && v.occlusion) occluded_packets_ = cl::Kernel(*program_, "rt_occluded_packets_kernel");
    if (v.all) all_ = cl::Kernel(*program_, "rt_all_kernel");
    return 0;
  });
}

void ClTracer::set_scene(const SceneBuffers& scene) {
  scene_ = &scene;
  ensure_program(false);
  Timer t;
  if (layout_ == Layout::compressed) scene.ensure_compressed();
  auto up = [&](const auto& v, const char* what) { return cl_->share(v.data(), v.size() * sizeof(v[0]), what); };
  if (scene.blas_version != blas_version_ || scene.nodes.data() != blas_source_) {
    blas_version_ = ~0ull;  // nothing valid on the device until both arrays are there
    tris_ = up(scene.tris, "triangles");
    switch (layout_) {
      case Layout::binary: nodes_ = up(scene.nodes, "BLAS nodes"); break;
      case Layout::wide: nodes_ = up(scene.wide_nodes, "wide BLAS nodes"); break;
      case Layout::compressed: nodes_ = up(scene.quant_nodes, "compressed BLAS nodes"); break;
    }
    leaves_ = layout_ == Layout::binary ? tris_ : up(scene.packets, "triangle packets");
    blas_version_ = scene.blas_version;
    blas_source_ = scene.nodes.data();
  }
  // The TLAS and the instances only after they change (every update() of a transform rebuilds
  // the TLAS); a camera move or a shading edit uploads neither.
  if (scene.tlas_version != tlas_version_ || &scene != tlas_source_) {
    tlas_version_ = ~0ull;
    switch (layout_) {
      case Layout::binary: tlas_ = up(scene.tlas, "TLAS nodes"); break;
      case Layout::wide: tlas_ = up(scene.wide_tlas, "wide TLAS nodes"); break;
      case Layout::compressed: tlas_ = up(scene.quant_tlas, "compressed TLAS nodes"); break;
    }
    instances_ = up(scene.instances, "instances");
    // the masks only where a kernel tests them (set_mask_args uploads them on first use)
    masks_ = scene.has_masks || want_masks_ ? up(scene.masks, "instance masks") : cl::Buffer();
    tlas_version_ = scene.tlas_version;
    tlas_source_ = &scene;
  }
  upload_ms_ = t.ms();
}

void ClTracer::share_scene(const ClTracer& from) {
  if (from.cl_ != cl_ || from.layout_ != layout_ || !from.scene_)
    throw Error(name(), "share_scene: another context or layout, or no scene to share");
  scene_ = from.scene_;
  ensure_program(false);
  nodes_ = from.nodes_, tris_ = from.tris_, leaves_ = from.leaves_, tlas_ = from.tlas_, instances_ = from.instances_;
  masks_ = from.masks_;
  blas_version_ = from.blas_version_, blas_source_ = from.blas_source_;
  tlas_version_ = from.tlas_version_, tlas_source_ = from.tlas_source_;
  upload_ms_ = 0;
}

void ClTracer::set_scene_args(cl::Kernel& k) {
  k.setArg(0, nodes_);
  k.setArg(1, leaves_);
  k.setArg(2, tlas_);
  k.setArg(3, instances_);
  k.setArg(4, cl_uint(scene_->tlas_root()));
}

void ClTracer::upload_rays(RaySpan rays) {
  size_t bytes = rays.size() * sizeof(RtRay);
  if (rays.size() > ray_capacity_) {
    rays_ = cl_->buffer(CL_MEM_READ_ONLY, bytes, "rays");
    ray_capacity_ = rays.size();
  }
  cl_->write(rays_, rays.data(), bytes);
}

double ClTracer::run(cl::Kernel& k, size_t n, size_t group) {
  size_t global = (n + group - 1) / group * group;
  cl::Event ev;
  Timer host;
  cl_->guard("clEnqueueNDRangeKernel", [&] {
    // An explicit group size: PoCL otherwise picks up to 4096 work items per group and keeps
    // each one's private walk stacks (rt_trace_wide.h) side by side on one thread's stack.
    return cl_->queue().enqueueNDRangeKernel(k, cl::NullRange, cl::NDRange(global), cl::NDRange(group), nullptr, &ev);
  });
  cl_->guard("clWaitForEvents", [&] { ev.wait(); return 0; });
  return cl_->kernel_ms(ev, host.ms());
}

namespace {

/// A buffer argument, or a null pointer for the kernel when there is none.
void set_buffer_arg(cl::Kernel& k, cl_uint index, const cl::Buffer* b) {
  if (b)
    k.setArg(index, *b);
  else
    k.setArg(index, sizeof(cl_mem), nullptr);
}

}  // namespace

void ClTracer::upload_ray_masks(const RayMasks& masks, size_t n) {
  if (!masks.per_ray) return;
  const size_t bytes = n * sizeof(uint32_t);
  if (n > ray_mask_capacity_) {
    ray_masks_ = cl_->buffer(CL_MEM_READ_ONLY, bytes, "ray masks");
    ray_mask_capacity_ = n;
  }
  cl_->write(ray_masks_, masks.per_ray, bytes);
}

void ClTracer::set_mask_args(cl::Kernel& k, cl_uint index, const RayMasks& masks) {
  if (!variant_.masks) return;
  if (!masks_())
    masks_ = cl_->upload(CL_MEM_READ_ONLY, scene_->masks.data(), scene_->masks.size() * sizeof(uint32_t), "instance masks");
  k.setArg(index, masks_);
  set_buffer_arg(k, index + 1, masks.per_ray ? &ray_masks_ : nullptr);  // null: every ray has masks.all
  k.setArg(index + 2, cl_uint(masks.all));
}

double ClTracer::launch(cl::Kernel& k, const cl::Buffer& rays, const cl::Buffer& results, size_t n, bool packets,
                        const RayMasks& masks) {
  upload_ray_masks(masks, n);
  return cl_->guard("kernel arguments", [&] {
    set_scene_args(k);
    k.setArg(5, rays);
    k.setArg(6, results);
    k.setArg(7, cl_uint(n));
    set_mask_args(k, 8, masks);
    // a packet work-item holds two packet stacks (about 40 KB): small groups (on PoCL, groups
    // of 1 to 32 ran the mixed scene's camera rays alike, 23.6-24.8 ms)
    return packets ? run(k, (n + RT_PKW_CL - 1) / RT_PKW_CL, 8) : run(k, n);
  });
}

double ClTracer::closest_on_device(const cl::Buffer& rays, const cl::Buffer& hits, size_t n) {
  return launch(closest_, rays, hits, n);
}

double ClTracer::occluded_on_device(const cl::Buffer& rays, const cl::Buffer& flags, size_t n) {
  ensure_program(true);
  return launch(occluded_, rays, flags, n);
}

template <typename T>
void ClTracer::query(cl::Kernel& k, RaySpan rays, std::vector<T>& out, const char* what, bool packets,
                     const RayMasks& masks) {
  out.resize(rays.size());
  if (rays.empty()) return;
  Timer total;
  size_t bytes = rays.size() * sizeof(T);
  double kernel_ms = 0;
  if (cl_->info().host_memory()) {
    // The device works in host memory: the kernel reads the caller's rays and writes `out`
    // in place, nothing is copied (PoCL spent longer copying 921,600 rays and hits, mostly
    // faulting in its fresh buffers, than tracing them). The map is where a driver that kept
    // a copy after all writes it back.
    cl::Buffer in = cl_->wrap(CL_MEM_READ_ONLY, const_cast<RtRay*>(rays.data()), rays.size() * sizeof(RtRay), "rays");
    cl::Buffer results = cl_->wrap(CL_MEM_WRITE_ONLY, out.data(), bytes, what);
    kernel_ms = launch(k, in, results, rays.size(), packets, masks);
    cl_->guard("clEnqueueMapBuffer", [&] {
      void* p = cl_->queue().enqueueMapBuffer(results, CL_TRUE, CL_MAP_READ, 0, bytes);
      cl_->queue().enqueueUnmapMemObject(results, p);
      return cl_->queue().finish();
    });
  } else {
    upload_rays(rays);
    if (bytes > result_capacity_) {
      results_ = cl_->buffer(CL_MEM_WRITE_ONLY, bytes, what);
      result_capacity_ = bytes;
    }
    kernel_ms = launch(k, rays_, results_, rays.size(), packets, masks);
    cl_->guard("clEnqueueReadBuffer",
               [&] { return cl_->queue().enqueueReadBuffer(results_, CL_TRUE, 0, bytes, out.data()); });
  }
  timings_.kernel_ms = kernel_ms;
  timings_.transfer_ms = total.ms() - kernel_ms;
  timings_.clock_note = cl_->kernel_clock_note();
}

void ClTracer::closest(RaySpan rays, std::vector<RtHit>& hits, const RayMasks& masks) {
  if (!scene_) throw Error(name(), "no scene set");
  ensure_program(false, masks.given());
  const bool packets = use_packets(rays, masks);
  query(packets ? closest_packets_ : closest_, rays, hits, "hits", packets, masks);
}

void ClTracer::occluded(RaySpan rays, std::vector<uint8_t>& occ, const RayMasks& masks) {
  if (!scene_) throw Error(name(), "no scene set");
  ensure_program(true, masks.given());
  const bool packets = use_packets(rays, masks);
  query(packets ? occluded_packets_ : occluded_, rays, occ, "occlusion flags", packets, masks);
}

void ClTracer::all(RaySpan rays, size_t max_hits, bool lists, const RayMasks& masks, HitLists& out) {
  if (!scene_) throw Error(name(), "no scene set");
  ensure_program(false, masks.given(), true);
  walk_ = "single rays (all hits)";
  const size_t n = rays.size();
  out.counts.assign(n, 0);
  out.first.clear();
  out.hits.clear();
  if (lists) out.first.assign(n + 1, 0);
  if (n == 0) return;
  Timer total;
  upload_rays(rays);
  upload_ray_masks(masks, n);
  cl::Buffer counts = cl_->buffer(CL_MEM_READ_WRITE, n * sizeof(cl_uint), "hit counts");
  auto pass = [&](const cl::Buffer* first, const cl::Buffer* hits) {
    return cl_->guard("kernel arguments", [&] {
      set_scene_args(all_);
      all_.setArg(5, rays_);
      set_buffer_arg(all_, 6, hits);
      all_.setArg(7, cl_uint(n));
      set_buffer_arg(all_, 8, first);
      all_.setArg(9, counts);
      set_mask_args(all_, 10, masks);
      return run(all_, n);
    });
  };
  double kernel_ms = pass(nullptr, nullptr);
  cl_->guard("clEnqueueReadBuffer",
             [&] { return cl_->queue().enqueueReadBuffer(counts, CL_TRUE, 0, n * sizeof(cl_uint), out.counts.data()); });
  // Counts past a list's room may count a shared reference twice: with room for every count,
  // the second pass drops the twins and counts exactly.
  if (lists || scene_->shared_refs) {
    std::vector<cl_uint> first(n + 1, 0);
    uint64_t room = 0;
    for (size_t i = 0; i < n; ++i) {
      first[i] = cl_uint(room);
      room += out.counts[i];
      if (room >= uint64_t(RT_INVALID)) throw Error(name(), "more than 4,294,967,294 hits in one batch: split it");
    }
    first[n] = cl_uint(room);
    cl::Buffer first_b = cl_->upload(CL_MEM_READ_ONLY, first.data(), first.size() * sizeof(cl_uint), "hit list offsets");
    cl::Buffer hits_b = cl_->buffer(CL_MEM_READ_WRITE, std::max<uint64_t>(room, 1) * sizeof(RtHit), "hit lists");
    kernel_ms += pass(&first_b, &hits_b);
    std::vector<RtHit> all_hits(room);
    cl_->guard("clEnqueueReadBuffer", [&] {
      cl_->queue().enqueueReadBuffer(counts, CL_TRUE, 0, n * sizeof(cl_uint), out.counts.data());
      return room ? cl_->queue().enqueueReadBuffer(hits_b, CL_TRUE, 0, room * sizeof(RtHit), all_hits.data()) : 0;
    });
    if (lists) {
      for (size_t i = 0; i < n; ++i) {
        const size_t keep = std::min<size_t>(out.counts[i], max_hits);
        out.hits.insert(out.hits.end(), all_hits.begin() + first[i], all_hits.begin() + first[i] + keep);
        out.first[i + 1] = out.first[i] + keep;
      }
    }
  }
  timings_.kernel_ms = kernel_ms;
  timings_.transfer_ms = total.ms() - kernel_ms;
  timings_.clock_note = cl_->kernel_clock_note();
}

}  // namespace clrt
