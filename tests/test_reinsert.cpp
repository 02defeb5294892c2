// Tree optimisation by reinsertion: the result is canonical, keeps every leaf (primitives,
// duplicates and boxes), has exact inner boxes, no higher SAH cost, and the same closest hits
// as brute force.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <random>
#include <tuple>

#include "bvh/reinsert.h"
#include "mesh_gen.h"
#include "oracle.h"
#include "scene/mesh.h"

using namespace clrt;

namespace {

std::vector<Aabb> triangle_boxes(const Mesh& m) {
  std::vector<Aabb> boxes(m.triangle_count());
  for (size_t t = 0; t < m.triangle_count(); ++t)
    for (int k = 0; k < 3; ++k) boxes[t].grow(m.vertex(t, k));
  return boxes;
}

/// A leaf as the optimiser must keep it: its box and its sorted primitives.
using LeafKey = std::tuple<std::vector<float>, std::vector<uint32_t>>;

std::vector<LeafKey> leaf_keys(const BuiltTree& t) {
  std::vector<LeafKey> keys;
  for (const RtNode& n : t.nodes) {
    if (n.count == 0) continue;
    std::vector<uint32_t> prims(t.order.begin() + n.left_first, t.order.begin() + n.left_first + n.count);
    std::sort(prims.begin(), prims.end());
    keys.push_back({{n.min_x, n.min_y, n.min_z, n.max_x, n.max_y, n.max_z}, prims});
  }
  std::sort(keys.begin(), keys.end());
  return keys;
}

/// Canonical: every node reached once from the root, children pairs after their parent, inner
/// boxes exactly the unions of their children, leaf ranges a partition of the order array,
/// depth within the stack.
void check_canonical(const BuiltTree& t) {
  REQUIRE(!t.nodes.empty());
  std::vector<int> reached(t.nodes.size(), 0), slot(t.order.size(), 0);
  std::vector<std::pair<uint32_t, int>> stack{{0, 1}};
  reached[0] = 1;
  int depth = 0;
  while (!stack.empty()) {
    const uint32_t i = stack.back().first;
    const int d = stack.back().second;
    stack.pop_back();
    depth = std::max(depth, d);
    const RtNode& n = t.nodes[i];
    INFO("node " << i);
    if (n.count > 0) {
      REQUIRE(size_t(n.left_first) + n.count <= t.order.size());
      for (uint32_t k = n.left_first; k < n.left_first + n.count; ++k) slot[k]++;
      continue;
    }
    REQUIRE(n.left_first > i);
    REQUIRE(size_t(n.left_first) + 1 < t.nodes.size());
    Aabb u = node_box(t.nodes[n.left_first]);
    u.grow(node_box(t.nodes[n.left_first + 1]));
    CHECK(node_box(n).contains(u));
    CHECK(u.contains(node_box(n)));
    for (uint32_t c : {n.left_first, n.left_first + 1}) {
      REQUIRE(reached[c] == 0);
      reached[c] = 1;
      stack.push_back({c, d + 1});
    }
  }
  CHECK(depth <= RT_MAX_DEPTH);
  CHECK(std::count(reached.begin(), reached.end(), 0) == 0);
  for (size_t k = 0; k < slot.size(); ++k) {
    INFO("order slot " << k);
    REQUIRE(slot[k] == 1);
  }
}

/// Closest hit in double: Moeller-Trumbore, ties in t to the lower primitive, so the answer
/// does not depend on the order triangles are met.
struct Hit {
  double t = INFINITY;
  uint32_t prim = RT_INVALID;
};

struct Ray {
  Vec3d o, d;
};

void hit_triangle(const Mesh& m, uint32_t prim, const Ray& r, Hit& h) {
  const Vec3d a{m.vertex(prim, 0)}, b{m.vertex(prim, 1)}, c{m.vertex(prim, 2)};
  const Vec3d e1 = b - a, e2 = c - a, p = cross(r.d, e2);
  const double det = dot(e1, p);
  if (det == 0) return;
  const Vec3d s = r.o - a;
  const double u = dot(s, p) / det;
  if (u < 0 || u > 1) return;
  const Vec3d q = cross(s, e1);
  const double v = dot(r.d, q) / det;
  if (v < 0 || u + v > 1) return;
  const double t = dot(e2, q) / det;
  if (t > 0 && (t < h.t || (t == h.t && prim < h.prim))) h.t = t, h.prim = prim;
}

/// Slab test against a box widened by a relative margin, so that no hit on a box face is lost
/// to rounding (a missed box would only cost time in a real tracer, but here it would be a
/// different answer).
bool hits_box(const RtNode& n, const Ray& r, double t_max) {
  const double lo[3] = {n.min_x, n.min_y, n.min_z}, hi[3] = {n.max_x, n.max_y, n.max_z};
  double t0 = 0, t1 = t_max;
  for (int k = 0; k < 3; ++k) {
    const double pad = 1e-6 * (std::fabs(lo[k]) + std::fabs(hi[k]) + 1);
    const double inv = 1 / r.d[k];
    double a = (lo[k] - pad - r.o[k]) * inv, b = (hi[k] + pad - r.o[k]) * inv;
    if (a > b) std::swap(a, b);
    if (std::isnan(a) || std::isnan(b)) continue;  // parallel ray along a slab face
    t0 = std::max(t0, a), t1 = std::min(t1, b);
  }
  return t0 <= t1;
}

Hit traverse(const BuiltTree& t, const Mesh& m, const Ray& r) {
  Hit h;
  std::vector<uint32_t> stack{0};
  while (!stack.empty()) {
    const RtNode& n = t.nodes[stack.back()];
    stack.pop_back();
    if (!hits_box(n, r, h.t)) continue;
    if (n.count > 0) {
      for (uint32_t k = n.left_first; k < n.left_first + n.count; ++k) hit_triangle(m, t.order[k], r, h);
    } else {
      stack.push_back(n.left_first);
      stack.push_back(n.left_first + 1);
    }
  }
  return h;
}

/// Rays from around the mesh: half aimed at random triangles' centroids, half at random points.
std::vector<Ray> random_rays(const Mesh& m, const Aabb& bounds, size_t count, uint32_t seed) {
  std::mt19937 rng(seed);
  test::Uniform<double> unit(0, 1);
  const Vec3d lo{bounds.min}, ext = Vec3d{bounds.max} - lo;
  auto point = [&](double grow) {
    return lo - ext * (grow / 2) + Vec3d{ext.x * unit(rng), ext.y * unit(rng), ext.z * unit(rng)} * (1 + grow);
  };
  std::vector<Ray> rays;
  for (size_t i = 0; i < count; ++i) {
    Ray r;
    r.o = point(1.0);
    Vec3d target = point(0.0);
    if (i % 2 == 0) {
      const uint32_t prim = uint32_t(rng() % m.triangle_count());
      target = (Vec3d{m.vertex(prim, 0)} + Vec3d{m.vertex(prim, 1)} + Vec3d{m.vertex(prim, 2)}) / 3.0;
    }
    r.d = target - r.o;
    rays.push_back(r);
  }
  return rays;
}

/// The optimised tree's closest hits equal brute force's over every triangle, ray by ray.
void check_hits(const BuiltTree& t, const Mesh& m, size_t ray_count) {
  const std::vector<Ray> rays = random_rays(m, node_box(t.nodes[0]), ray_count, 5);
  size_t hits = 0;
  for (size_t i = 0; i < rays.size(); ++i) {
    Hit brute;
    for (uint32_t p = 0; p < m.triangle_count(); ++p) hit_triangle(m, p, rays[i], brute);
    const Hit h = traverse(t, m, rays[i]);
    hits += brute.prim != RT_INVALID;
    INFO("ray " << i << ": tree t " << h.t << " prim " << h.prim << ", brute force t " << brute.t << " prim "
                << brute.prim);
    REQUIRE(h.prim == brute.prim);
    REQUIRE(h.t == brute.t);
  }
  CHECK(hits > ray_count / 3);
}

/// Optimises a copy of t and checks everything; returns the optimised tree.
BuiltTree check_optimize(const BuiltTree& t, const std::string& what, const ReinsertOptions& options = {}) {
  INFO(what);
  BuiltTree opt = t;
  reinsert_optimize(opt, options);
  check_canonical(opt);
  CHECK(opt.nodes.size() == t.nodes.size());
  CHECK(opt.order.size() == t.order.size());
  CHECK(leaf_keys(opt) == leaf_keys(t));
  const BuildStats before = tree_stats(t.nodes), after = tree_stats(opt.nodes);
  CHECK(after.sah_cost <= before.sah_cost);
  CHECK(after.depth <= options.max_depth);
  MESSAGE(what << ": SAH " << before.sah_cost << " -> " << after.sah_cost << ", depth " << before.depth << " -> "
               << after.depth);
  return opt;
}

}  // namespace

TEST_CASE("reinsertion on generated meshes: canonical, same leaves, no higher SAH, same hits") {
  const Mesh sphere = test::uv_sphere({0, 0, 0}, 1, 48, 32);
  const Mesh torus = test::torus(2, 0.5, 64, 24);
  const Mesh grid = test::height_grid(40, [](double x, double z) { return 0.2 * std::sin(7 * x) * std::cos(5 * z); });
  for (const Mesh* m : {&sphere, &torus, &grid}) {
    const BuiltTree t = build_binned_sah(triangle_boxes(*m));
    const BuiltTree opt = check_optimize(t, m->name);
    // The regular torus and grid leave the binned build nothing to gain; the sphere's poles do.
    if (m == &sphere) CHECK(tree_stats(opt.nodes).sah_cost < tree_stats(t.nodes).sah_cost);
    check_hits(opt, *m, 2000);
  }
}

TEST_CASE("reinsertion keeps duplicated references and leaf boxes as given") {
  // Spatial splits put a primitive in several leaves, with leaf boxes tighter than the
  // primitives' boxes: here every fifth leaf also gets its neighbour's first primitive, and
  // each leaf box is widened by its own random margin that no recomputation would give.
  const Mesh m = test::torus(2, 0.5, 48, 16);
  const std::vector<Aabb> boxes = triangle_boxes(m);
  BuiltTree t = build_binned_sah(boxes);
  std::vector<uint32_t> leaves;
  for (uint32_t i = 0; i < t.nodes.size(); ++i)
    if (t.nodes[i].count > 0) leaves.push_back(i);
  std::vector<uint32_t> order;
  std::mt19937 rng(9);
  test::Uniform<float> margin(0, 0.05f);
  for (size_t j = 0; j < leaves.size(); ++j) {
    RtNode& n = t.nodes[leaves[j]];
    const uint32_t first = uint32_t(order.size());
    order.insert(order.end(), t.order.begin() + n.left_first, t.order.begin() + n.left_first + n.count);
    if (j % 5 == 0 && j + 1 < leaves.size()) order.push_back(t.order[t.nodes[leaves[j + 1]].left_first]);
    n.left_first = first;
    n.count = uint32_t(order.size()) - first;
  }
  t.order = order;
  refit_tree(t.nodes, [&](uint32_t first, uint32_t count) {
    Aabb b;
    for (uint32_t k = first; k < first + count; ++k) b.grow(boxes[t.order[k]]);
    const float e = margin(rng);
    b.min = b.min - Vec3{e, e, e}, b.max = b.max + Vec3{e, e, e};
    return b;
  });
  const BuiltTree opt = check_optimize(t, "torus with duplicates");
  std::map<uint32_t, int> before, after;
  for (uint32_t p : t.order) before[p]++;
  for (uint32_t p : opt.order) after[p]++;
  CHECK(before == after);
  CHECK(t.order.size() > m.triangle_count());
  check_hits(opt, m, 1000);
}

TEST_CASE("reinsertion: small trees, the depth limit and no work") {
  const Mesh tiny = test::uv_sphere({0, 0, 0}, 1, 4, 3);
  for (int n : {1, 2, 5, 9, 20}) {
    Mesh m = tiny;
    m.indices.resize(3 * std::min<size_t>(n, tiny.triangle_count()));
    BuildOptions small_leaves;
    small_leaves.max_leaf = 1;
    check_optimize(build_binned_sah(triangle_boxes(m), small_leaves), std::to_string(n) + " triangles");
  }
  const Mesh sphere = test::uv_sphere({0, 0, 0}, 1, 32, 16);
  const BuiltTree t = build_binned_sah(triangle_boxes(sphere));
  ReinsertOptions shallow;
  shallow.max_depth = tree_stats(t.nodes).depth;
  check_optimize(t, "depth kept", shallow);
  ReinsertOptions none;
  none.max_passes = 0;
  BuiltTree same = t;
  reinsert_optimize(same, none);
  CHECK(same.order == t.order);
}

TEST_CASE("reinsertion on a real mesh lowers the SAH cost and keeps the hits") {
  const Mesh m = load_obj(test::cached_mesh("dragon_48k.obj"), "dragon_48k");
  const BuiltTree t = build_binned_sah(triangle_boxes(m));
  const BuiltTree opt = check_optimize(t, "dragon_48k");
  CHECK(tree_stats(opt.nodes).sah_cost < 0.999 * tree_stats(t.nodes).sah_cost);
  check_hits(opt, m, 1000);
}
