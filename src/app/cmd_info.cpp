#include <cstdio>

#include "app.h"

namespace clrt {

namespace {
void print_stats(const char* what, size_t nodes, size_t leaves, int depth, size_t max_leaf, double sah, double ms) {
  std::printf("  %-6s nodes %zu, leaves %zu, depth %d, max leaf %zu, SAH cost %.2f, build %.2f ms\n", what, nodes,
              leaves, depth, max_leaf, sah, ms);
}
}  // namespace

void add_info(CLI::App& app) {
  auto* cmd = app.add_subcommand("info", "meshes, triangles, instances, BVH statistics, memory");
  auto args = std::make_shared<SceneArgs>();
  args->add(cmd);
  cmd->callback([args] {
    SceneInfo s = args->load().info();
    std::printf("scene %s\n", s.path.c_str());
    for (const MeshInfo& m : s.meshes) {
      std::printf("mesh %s (%s): %zu triangles (%zu references in the BVH, %s quality), %zu vertices%s%s\n",
                  m.name.c_str(), m.file.c_str(), m.triangles, m.references, quality_name(m.quality), m.vertices,
                  m.normals ? ", normals" : "", m.uvs ? ", uvs" : "");
      print_stats("BLAS", m.nodes, m.leaves, m.depth, m.max_leaf, m.sah_cost, m.build_ms);
    }
    std::printf("instances %zu, lights %zu\n", s.instances, s.lights);
    if (s.cameras > 1) std::printf("cameras %zu (--camera 0 .. %zu)\n", s.cameras, s.cameras - 1);
    std::printf("triangles: %zu unique, %zu instanced\n", s.unique_triangles, s.instanced_triangles);
    if (s.tlas) print_stats("TLAS", s.tlas_nodes, s.tlas_leaves, s.tlas_depth, s.tlas_max_leaf, s.tlas_sah_cost, s.tlas_build_ms);
    std::printf("kernel variant: %s; render shading: %s\n", s.kernel_variant.c_str(), s.shading.c_str());
    const double mib = 1048576.0;
    std::printf("memory: %.2f MiB (BLAS nodes %.2f, triangles %.2f, TLAS %.3f, instances %.3f)\n",
                s.memory_bytes[size_t(Layout::binary)] / mib, s.node_bytes / mib, s.triangle_bytes / mib,
                s.tlas_bytes / mib, s.instance_bytes / mib);
  });
}

}  // namespace clrt
