#include <cstdio>

#include "app.h"
#include "render/shade_buffers.h"
#include "trace/cl_tracer.h"

namespace clrt {

namespace {
void print_stats(const char* what, const BuildStats& s) {
  std::printf("  %-6s nodes %zu, leaves %zu, depth %d, max leaf %zu, SAH cost %.2f, build %.2f ms\n", what,
              s.nodes, s.leaves, s.depth, s.max_leaf_size, s.sah_cost, s.build_ms);
}
}  // namespace

void add_info(CLI::App& app) {
  auto* cmd = app.add_subcommand("info", "meshes, triangles, instances, BVH statistics, memory");
  auto args = std::make_shared<SceneArgs>();
  args->add(cmd);
  cmd->callback([args] {
    auto world = args->load();
    const Scene& s = world->scene();
    std::printf("scene %s\n", s.path.c_str());
    for (size_t i = 0; i < s.meshes.size(); ++i) {
      const Mesh& m = s.meshes[i];
      const Blas& b = world->blases()[i];
      std::printf("mesh %s (%s): %zu triangles (%zu references in the BVH, %s quality), %zu vertices%s%s\n",
                  m.name.c_str(), m.file.c_str(), m.triangle_count(), b.triangles().size(), quality_name(b.quality()),
                  m.positions.size(),
                  m.corner_normals.empty() ? "" : ", normals", m.corner_uvs.empty() ? "" : ", uvs");
      print_stats("BLAS", b.stats());
    }
    std::printf("instances %zu, lights %zu\n", s.instances.size(), s.lights.size());
    if (s.camera_count > 1) std::printf("cameras %zu (--camera 0 .. %zu)\n", s.camera_count, s.camera_count - 1);
    std::printf("triangles: %zu unique, %zu instanced\n", s.unique_triangle_count(),
                s.instanced_triangle_count());
    if (!world->tlas().nodes.empty()) print_stats("TLAS", world->tlas().stats);
    const SceneBuffers& sb = world->buffers();
    KernelVariant v = choose_variant(sb, !s.lights.empty(), Layout::wide);
    std::printf("kernel variant: %s; render shading: %s\n", v.describe().c_str(),
                make_shade_buffers(*world).describe().c_str());
    std::printf("memory: %.2f MiB (BLAS nodes %.2f, triangles %.2f, TLAS %.3f, instances %.3f)\n",
                sb.memory_bytes() / 1048576.0, sb.nodes.size() * sizeof(RtNode) / 1048576.0,
                sb.tris.size() * sizeof(RtTriangle) / 1048576.0, sb.tlas.size() * sizeof(RtNode) / 1048576.0,
                sb.instances.size() * sizeof(RtInstance) / 1048576.0);
  });
}

}  // namespace clrt
