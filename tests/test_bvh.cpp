// BLAS and TLAS invariants, refit against rebuild.
#include <doctest/doctest.h>

#include <random>

#include "bvh/blas.h"
#include "bvh/tlas.h"
#include "core/error.h"
#include "mesh_gen.h"
#include "oracle.h"
#include "scene/mesh.h"

using namespace clrt;

namespace {

/// Checks the flat-tree invariants: every primitive of `order` in exactly one leaf, children
/// inside their parents, primitive boxes inside their leaves, depth within the stack.
void check_tree(const std::vector<RtNode>& nodes, const std::vector<Aabb>& prim_boxes,
                const std::vector<uint32_t>& order, size_t expected_prims) {
  REQUIRE(!nodes.empty());
  std::vector<int> seen(order.size(), 0);
  std::vector<std::pair<uint32_t, int>> stack{{0, 1}};
  int depth = 0;
  size_t visited = 0;
  while (!stack.empty()) {
    const uint32_t i = stack.back().first;
    const int d = stack.back().second;
    stack.pop_back();
    REQUIRE(i < nodes.size());
    visited++;
    depth = std::max(depth, d);
    const RtNode& n = nodes[i];
    Aabb box = node_box(n);
    if (n.count > 0) {
      REQUIRE(size_t(n.left_first) + n.count <= order.size());
      for (uint32_t k = n.left_first; k < n.left_first + n.count; ++k) {
        seen[k]++;
        INFO("node " << i << " slot " << k);
        CHECK(box.contains(prim_boxes[order[k]]));
      }
    } else {
      REQUIRE(n.left_first > i);
      REQUIRE(n.left_first + 1 < nodes.size());
      for (uint32_t c : {n.left_first, n.left_first + 1}) {
        INFO("node " << i << " child " << c);
        CHECK(box.contains(node_box(nodes[c])));
        stack.push_back({c, d + 1});
      }
    }
  }
  CHECK(visited == nodes.size());
  CHECK(depth <= RT_MAX_DEPTH);
  CHECK(order.size() == expected_prims);
  for (size_t k = 0; k < seen.size(); ++k) {
    INFO("leaf slot " << k);
    REQUIRE(seen[k] == 1);
  }
  std::vector<uint32_t> sorted = order;
  std::sort(sorted.begin(), sorted.end());
  CHECK(std::adjacent_find(sorted.begin(), sorted.end()) == sorted.end());
}

std::vector<Aabb> triangle_boxes(const Mesh& m) {
  std::vector<Aabb> boxes(m.triangle_count());
  for (size_t t = 0; t < m.triangle_count(); ++t)
    for (int k = 0; k < 3; ++k) boxes[t].grow(m.vertex(t, k));
  return boxes;
}

void check_blas(const Mesh& mesh) {
  Blas b = Blas::build(mesh);
  std::vector<uint32_t> order;
  for (const RtTriangle& t : b.triangles()) order.push_back(t.prim_id);
  size_t nondegenerate = 0;
  for (size_t t = 0; t < mesh.triangle_count(); ++t) {
    Vec3d a{mesh.vertex(t, 0)}, bb{mesh.vertex(t, 1)}, c{mesh.vertex(t, 2)};
    Vec3d n = cross(bb - a, c - a);
    nondegenerate += (n.x != 0 || n.y != 0 || n.z != 0);
  }
  check_tree(b.nodes(), triangle_boxes(mesh), order, nondegenerate);
  CHECK(b.stats().depth <= RT_MAX_DEPTH);
  MESSAGE(mesh.name << ": " << mesh.triangle_count() << " triangles, " << b.stats().nodes << " nodes, depth "
                    << b.stats().depth << ", SAH " << b.stats().sah_cost << ", " << b.stats().build_ms << " ms");
}

Mesh grid_mesh(int n, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> jitter(-0.2f, 0.2f);
  Mesh m;
  m.name = "grid";
  for (int y = 0; y <= n; ++y)
    for (int x = 0; x <= n; ++x) m.positions.push_back({float(x), jitter(rng), float(y)});
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) {
      uint32_t a = uint32_t(y * (n + 1) + x), b = a + 1, c = a + uint32_t(n + 1), d = c + 1;
      m.indices.insert(m.indices.end(), {a, b, d, a, d, c});
    }
  return m;
}

}  // namespace

TEST_CASE("BLAS invariants on real meshes") {
  for (const char* f : {"bunny.obj", "armadillo.obj", "dragon_871k.obj"}) {
    Mesh m = load_obj(test::cached_mesh(f), f);
    check_blas(m);
  }
}

TEST_CASE("BLAS on degenerate input terminates within the stack depth") {
  Mesh same;  // 10,000 triangles with the same centroid
  same.name = "same-centroid";
  for (int i = 0; i < 10000; ++i) {
    uint32_t b = uint32_t(same.positions.size());
    float s = 1.0f + float(i);
    same.positions.insert(same.positions.end(), {{-s, -s, 0}, {2 * s, -s, 0}, {-s, 2 * s, 0}});
    same.indices.insert(same.indices.end(), {b, b + 1, b + 2});
  }
  check_blas(same);
  Mesh one;
  one.name = "one";
  one.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  one.indices = {0, 1, 2};
  check_blas(one);
  Mesh empty;
  CHECK(Blas::build(empty).empty());
  Mesh zero;  // zero-area only: nothing to hit, empty BVH
  zero.positions = {{0, 0, 0}, {1, 1, 1}, {2, 2, 2}};
  zero.indices = {0, 1, 2, 0, 0, 0};
  CHECK(Blas::build(zero).empty());
}

TEST_CASE("refit after deformation matches the boxes of a fresh build's triangles") {
  Mesh m = grid_mesh(60, 7);
  Blas b = Blas::build(m);
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> wobble(-0.5f, 0.5f);
  for (Vec3& p : m.positions) p.y += wobble(rng);
  b.refit(m);
  std::vector<uint32_t> order;
  for (const RtTriangle& t : b.triangles()) order.push_back(t.prim_id);
  check_tree(b.nodes(), triangle_boxes(m), order, m.triangle_count());
  // Tight: every leaf box is exactly the union of its triangles' boxes.
  std::vector<Aabb> boxes = triangle_boxes(m);
  for (const RtNode& n : b.nodes()) {
    if (n.count == 0) continue;
    Aabb u;
    for (uint32_t k = n.left_first; k < n.left_first + n.count; ++k) u.grow(boxes[order[k]]);
    CHECK(node_box(n).contains(u));
    CHECK(u.contains(node_box(n)));
  }
  Blas fresh = Blas::build(m);
  CHECK(node_box(b.nodes()[0]).contains(node_box(fresh.nodes()[0])));
  CHECK(node_box(fresh.nodes()[0]).contains(node_box(b.nodes()[0])));
  MESSAGE("refit SAH " << b.stats().sah_cost << " vs fresh build " << fresh.stats().sah_cost);
  CHECK(b.stats().sah_cost >= fresh.stats().sah_cost * 0.9);
}

TEST_CASE("TLAS builders: invariants over random instance boxes") {
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> pos(-100, 100), size(0.1f, 5);
  for (size_t n : {1u, 2u, 3u, 17u, 256u, 10000u}) {
    std::vector<Aabb> boxes(n);
    for (Aabb& b : boxes) {
      Vec3 c{pos(rng), pos(rng), pos(rng)}, h{size(rng), size(rng), size(rng)};
      b.grow(c - h);
      b.grow(c + h);
    }
    for (TlasBuilder builder : {TlasBuilder::binned_sah, TlasBuilder::ploc}) {
      INFO(n << " instances, builder " << tlas_builder_name(builder));
      Tlas t = build_tlas(boxes, builder);
      check_tree(t.nodes, boxes, t.order, n);
    }
  }
}

TEST_CASE("BLAS from stored arrays: a node with two parents (a graph, not a tree) is refused") {
  // One real build round-trips; then node i -> (i+1, i+2) chains make every node below the
  // root the child of two inner nodes: a 60-node graph with 2^30 root-to-leaf paths.
  Mesh m = test::height_grid(8, [](double x, double z) { return 0.1 * x * z; });
  Blas b = Blas::build(m);
  CHECK_NOTHROW(Blas::from_arrays(b.nodes(), b.triangles(), b.wide(), m.triangle_count(), "ok.clrt"));
  std::vector<RtNode> chain(60, b.nodes()[0]);
  for (uint32_t i = 0; i + 2 < chain.size(); ++i) chain[i].left_first = i + 1, chain[i].count = 0;
  for (size_t i = chain.size() - 2; i < chain.size(); ++i) chain[i].left_first = 0, chain[i].count = 1;
  try {
    Blas::from_arrays(chain, b.triangles(), b.wide(), m.triangle_count(), "forged.clrt");
    FAIL("a BVH graph was accepted");
  } catch (const Error& e) {
    CHECK(std::string(e.what()).find("forged.clrt") != std::string::npos);
    CHECK(std::string(e.what()).find("more than one parent") != std::string::npos);
  }
}
