#include <cstdio>

#include "app.h"
#include "core/file_util.h"
#include "trace/cl_tracer.h"
#include "trace/ray_io.h"

namespace clrt {

void add_trace(CLI::App& app) {
  auto* cmd = app.add_subcommand("trace", "trace a ray file, write a hit (or occlusion) file");
  auto args = std::make_shared<SceneArgs>();
  auto dev = std::make_shared<DeviceArgs>();
  auto rays_path = std::make_shared<std::string>();
  auto hits_path = std::make_shared<std::string>();
  auto occlusion = std::make_shared<bool>(false);
  args->add(cmd);
  dev->add(cmd);
  cmd->add_option("--rays", *rays_path, "input rays (32-byte records)")->required();
  cmd->add_option("--hits", *hits_path, "output hits (20-byte records) or occlusion bytes")->required();
  cmd->add_flag("--occlusion", *occlusion, "any-hit queries: one byte per ray, 1 = occluded");
  cmd->callback([=] {
    check_writable(*hits_path);  // before the work; write_file_atomic checks again
    auto world = args->load();
    std::vector<RtRay> rays = read_rays(*rays_path);
    auto tracer = dev->make(*occlusion);
    tracer->set_scene(world->buffers());
    if (*occlusion) {
      std::vector<uint8_t> occ;
      tracer->occluded(rays, occ);
      write_occlusion(*hits_path, occ);
    } else {
      std::vector<RtHit> hits;
      tracer->closest(rays, hits);
      write_hits(*hits_path, hits);
    }
    if (auto* cl = dynamic_cast<ClTracer*>(tracer.get()))
      std::printf("kernel variant %s: build %.1f ms, scene upload %.1f ms\n", cl->variant().describe().c_str(),
                  cl->compile_ms(), cl->upload_ms());
    const TraceTimings& t = tracer->timings();
    std::printf("%zu rays, trace %.2f ms (transfers %.2f ms), %.2f Mrays/s\n", rays.size(), t.kernel_ms,
                t.transfer_ms, rays.size() / (t.kernel_ms * 1e3));
  });
}

}  // namespace clrt
