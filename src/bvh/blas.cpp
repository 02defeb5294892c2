#include "blas.h"
#include "cluster_builder.h"
#include "index_limits.h"

#include "core/error.h"
#include "core/timer.h"
#include "reinsert.h"
#include "sbvh_builder.h"

namespace clrt {

RtTriangle make_triangle(const Mesh& mesh, uint32_t prim) {
  Vec3 a = mesh.vertex(prim, 0), b = mesh.vertex(prim, 1), c = mesh.vertex(prim, 2);
  RtTriangle t{};
  t.v0_x = a.x, t.v0_y = a.y, t.v0_z = a.z;
  t.v1_x = b.x, t.v1_y = b.y, t.v1_z = b.z;
  t.v2_x = c.x, t.v2_y = c.y, t.v2_z = c.z;
  t.prim_id = prim;
  return t;
}

namespace {

Aabb triangle_box(const RtTriangle& t) {
  Aabb b;
  b.grow(Vec3{t.v0_x, t.v0_y, t.v0_z});
  b.grow(Vec3{t.v1_x, t.v1_y, t.v1_z});
  b.grow(Vec3{t.v2_x, t.v2_y, t.v2_z});
  return b;
}

/// True when the triangle has non-zero area (cross product evaluated in double).
bool has_area(const Vec3& a, const Vec3& b, const Vec3& c) {
  Vec3d ad{a};
  Vec3d n = cross(Vec3d{b} - ad, Vec3d{c} - ad);
  return finite(n) && (n.x != 0 || n.y != 0 || n.z != 0);
}

/// The fast quality: Morton cells of up to two packets' triangles, each a leaf
/// (build_clustered_sah). Measured on the 871k dragon (wide SAH cost, SAH build over the
/// cells): cells of 4 / 8 / 16 gave 18.84 / 19.51 / 23.27 against 18.13 for medium, in 60 /
/// 23 / 12 ms.
constexpr uint32_t kFastCluster = 2 * RT_PACKET;

}  // namespace

Blas Blas::build(const Mesh& mesh, const BuildOptions& options) {
  Timer timer;
  size_t n = mesh.triangle_count();
  if (n > kMaxBlasTriangles) throw Error(mesh.file, "too many triangles for 32-bit indices");
  BuiltTree tree;
  if (options.quality == BuildQuality::high) {
    tree = build_spatial_sah(
        n,
        [&](size_t i, Vec3* v) {
          for (int k = 0; k < 3; ++k) v[k] = mesh.vertex(i, k);
          return has_area(v[0], v[1], v[2]);
        },
        options);
    reinsert_optimize(tree);
  } else {
    // The builders ask for each box once, from their threads; nothing is stored per triangle
    // at medium quality.
    auto box_of = [&](size_t i) {
      Vec3 a = mesh.vertex(i, 0), b = mesh.vertex(i, 1), c = mesh.vertex(i, 2);
      Aabb box;
      if (has_area(a, b, c)) box.grow(a), box.grow(b), box.grow(c);
      return box;
    };
    if (options.quality == BuildQuality::fast) {
      tree = build_clustered_sah(n, box_of, options, kFastCluster);
    } else {
      tree = build_binned_sah(n, box_of, options);
    }
  }
  Blas blas;
  blas.nodes_ = std::move(tree.nodes);
  reserve_huge(blas.tris_, tree.order.size());
  blas.tris_.resize(tree.order.size());
  parallel_ranges(tree.order.size(), options.threads, [&](size_t begin, size_t end) {
    for (size_t k = begin; k < end; ++k) blas.tris_[k] = make_triangle(mesh, tree.order[k]);
  });
  blas.stats_ = tree_stats(blas.nodes_);
  blas.stats_.build_ms = timer.ms();
  blas.quality_ = options.quality;
  blas.collapse(options.threads);
  return blas;
}

void Blas::collapse(int threads) {
  Timer timer;
  wide_ = collapse_blas(nodes_, tris_, RT_WIDTH, threads);
  collapse_ms_ = timer.ms();
}

Blas Blas::from_arrays(BigVector<RtNode> nodes, BigVector<RtTriangle> tris, WideTree wide,
                       size_t mesh_triangles, const std::string& where, BuildQuality quality) {
  validate(nodes, tris, wide.nodes, wide.packets, mesh_triangles, where);
  Blas b;
  b.nodes_ = std::move(nodes);
  b.tris_ = std::move(tris);
  b.wide_ = std::move(wide);
  b.stats_ = tree_stats(b.nodes_);
  b.quality_ = quality;
  return b;
}

Blas Blas::held(const Sizes& sizes, const BuildStats& stats, BuildQuality quality, const Aabb& bounds) {
  Blas b;
  b.held_ = true;
  b.held_sizes_ = sizes;
  b.stats_ = stats;
  b.quality_ = quality;
  b.held_bounds_ = bounds;
  return b;
}

void Blas::restore(BigVector<RtNode> nodes, BigVector<RtTriangle> tris, WideTree wide) {
  if (!held_) throw Error("Blas::restore", "internal: the BLAS holds its arrays");
  nodes_ = std::move(nodes);
  tris_ = std::move(tris);
  wide_ = std::move(wide);
  held_ = false;
}

const Blas& Blas::arrays() const {
  if (held_) throw Error("Blas", "internal: the arrays of a BLAS its world holds were read before the world gave them back");
  return *this;
}

void Blas::validate(Span<RtNode> nodes, Span<RtTriangle> tris, Span<RtWideNode> wide_nodes, Span<RtTriPacket> packets,
                    size_t mesh_triangles, const std::string& where) {
  for (const RtTriangle& t : tris)
    if (t.prim_id >= mesh_triangles) throw Error(where, "triangle refers to a primitive outside its mesh");
  // Depths stay below RT_MAX_DEPTH + 2 (a node past the limit is refused before its children).
  std::vector<uint8_t> depth(nodes.size(), 0);
  if (!nodes.empty()) depth[0] = 1;
  for (size_t i = 0; i < nodes.size(); ++i) {
    const RtNode& n = nodes[i];
    if (depth[i] == 0) throw Error(where, "BVH node " + std::to_string(i) + " is not reachable from the root");
    if (depth[i] > RT_MAX_DEPTH) throw Error(where, "BVH deeper than the traversal stack");
    if (n.count > 0) {
      if (size_t(n.left_first) + n.count > tris.size()) throw Error(where, "BVH leaf outside the triangle array");
    } else {
      if (n.left_first <= i || size_t(n.left_first) + 1 >= nodes.size())
        throw Error(where, "BVH inner node " + std::to_string(i) + " has children out of range");
      // Each node has one parent: a child met twice would make the tree a graph whose walk
      // grows exponentially with its depth (a forged file could stall any command).
      if (depth[n.left_first] || depth[n.left_first + 1])
        throw Error(where, "BVH node " + std::to_string(depth[n.left_first] ? n.left_first : n.left_first + 1) +
                               " has more than one parent");
      depth[n.left_first] = depth[n.left_first + 1] = uint8_t(depth[i] + 1);
    }
  }
  if (nodes.empty() != wide_nodes.empty()) throw Error(where, "wide BVH missing or without a binary tree");
  validate_wide(wide_nodes, packets, tris.size(), mesh_triangles, where);
}

void Blas::refit(const Mesh& mesh) {
  arrays();  // a held BLAS is given its arrays back first (World::update)
  Timer timer;
  for (RtTriangle& t : tris_) {
    if (t.prim_id >= mesh.triangle_count())
      throw Error(mesh.file, "refit: mesh has fewer triangles than the BLAS");
    t = make_triangle(mesh, t.prim_id);
  }
  refit_tree(nodes_, [&](uint32_t first, uint32_t count) {
    Aabb b;
    for (uint32_t i = first; i < first + count; ++i) b.grow(triangle_box(tris_[i]));
    return b;
  });
  double build_ms = stats_.build_ms;
  stats_ = tree_stats(nodes_);
  stats_.build_ms = build_ms;
  Timer collapse;
  refit_wide(wide_, tris_);
  collapse_ms_ = collapse.ms();
}

}  // namespace clrt
