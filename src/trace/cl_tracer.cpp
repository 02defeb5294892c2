#include "cl_tracer.h"

#include <algorithm>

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
  if (gpu) s.insert(s.size() - 1, "; GPU walk: scalar child tests, 5-byte stack entries");
  return s;
}

KernelVariant choose_variant(const SceneBuffers& scene, bool occlusion, Layout layout, bool packets, bool gpu) {
  KernelVariant v;
  v.single = scene.single;
  v.occlusion = occlusion;
  v.layout = layout;
  v.packets = packets && layout == Layout::wide;
  v.gpu = gpu && layout == Layout::wide;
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

bool ClTracer::use_packets(RaySpan rays) {
  const char* unsupported = layout_ != Layout::wide          ? "packets walk the wide layout"
                            : packets_ == Packets::automatic && !packet_kernels()
                                ? "a GPU walks single rays: the packet kernels are shaped for CPU devices"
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

void ClTracer::ensure_program(bool occlusion) {
  // GPUs get the GPU-shaped wide walk (docs/performance.md: its compiler figures)
  const bool gpu = cl_->info().type.find("GPU") != std::string::npos ||
                   std::find(extra_defines_.begin(), extra_defines_.end(), "RT_GPU") != extra_defines_.end();
  KernelVariant v = choose_variant(*scene_, occlusion || want_occlusion_, layout_, packet_kernels(), gpu);
  if (program_ && v.single == variant_.single && v.occlusion == variant_.occlusion && v.layout == variant_.layout &&
      v.packets == variant_.packets && v.gpu == variant_.gpu) {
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
    return 0;
  });
}

void ClTracer::set_scene(const SceneBuffers& scene) {
  scene_ = &scene;
  ensure_program(false);
  Timer t;
  if (layout_ == Layout::compressed) scene.ensure_compressed();
  auto up = [&](const auto& v, const char* what) {
    return cl_->upload(CL_MEM_READ_ONLY, v.data(), v.size() * sizeof(v[0]), what);
  };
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

double ClTracer::launch(cl::Kernel& k, const cl::Buffer& rays, const cl::Buffer& results, size_t n, bool packets) {
  return cl_->guard("kernel arguments", [&] {
    set_scene_args(k);
    k.setArg(5, rays);
    k.setArg(6, results);
    k.setArg(7, cl_uint(n));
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
void ClTracer::query(cl::Kernel& k, RaySpan rays, std::vector<T>& out, const char* what, bool packets) {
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
    kernel_ms = launch(k, in, results, rays.size(), packets);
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
    kernel_ms = launch(k, rays_, results_, rays.size(), packets);
    cl_->guard("clEnqueueReadBuffer",
               [&] { return cl_->queue().enqueueReadBuffer(results_, CL_TRUE, 0, bytes, out.data()); });
  }
  timings_.kernel_ms = kernel_ms;
  timings_.transfer_ms = total.ms() - kernel_ms;
  timings_.clock_note = cl_->kernel_clock_note();
}

void ClTracer::closest(RaySpan rays, std::vector<RtHit>& hits) {
  if (!scene_) throw Error(name(), "no scene set");
  const bool packets = use_packets(rays);
  query(packets ? closest_packets_ : closest_, rays, hits, "hits", packets);
}

void ClTracer::occluded(RaySpan rays, std::vector<uint8_t>& occ) {
  if (!scene_) throw Error(name(), "no scene set");
  ensure_program(true);
  const bool packets = use_packets(rays);
  query(packets ? occluded_packets_ : occluded_, rays, occ, "occlusion flags", packets);
}

}  // namespace clrt
