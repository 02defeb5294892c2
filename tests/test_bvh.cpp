// BLAS and TLAS invariants, refit against rebuild.
#include <doctest/doctest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <random>

#include "bvh/blas.h"
#include "bvh/cluster_builder.h"
#include "bvh/morton.h"
#include "bvh/tlas.h"
#include "core/error.h"
#include "mesh_gen.h"
#include "oracle.h"
#include "scene/mesh.h"

using namespace clrt;

namespace {

/// Checks the flat-tree invariants: every primitive of `order` in exactly one leaf, children
/// inside their parents, primitive boxes inside their leaves, depth within the stack.
void check_tree(const BigVector<RtNode>& nodes, const std::vector<Aabb>& prim_boxes,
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

void check_blas(const Mesh& mesh, BuildQuality quality = BuildQuality::medium) {
  BuildOptions options;
  options.quality = quality;
  Blas b = Blas::build(mesh, options);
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
  MESSAGE(mesh.name << " (" << std::string(quality_name(quality)) << "): " << mesh.triangle_count() << " triangles, " << b.stats().nodes << " nodes, depth "
                    << b.stats().depth << ", SAH " << b.stats().sah_cost << ", " << b.stats().build_ms << " ms");
}

Mesh grid_mesh(int n, uint32_t seed) {
  std::mt19937 rng(seed);
  test::Uniform<float> jitter(-0.2f, 0.2f);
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

TEST_CASE("random: the tests' uniform and normal numbers are the standard library's, bit for bit") {
  // tests/random.h stands in for std::uniform_real_distribution and std::normal_distribution,
  // so that every seeded test draws the rays it drew with the library
  std::mt19937 lib(7), ours(7);
  std::uniform_real_distribution<float> lib_f(0.02f, 0.9f);
  std::uniform_real_distribution<double> lib_d(-1.5, 4.0);
  std::normal_distribution<double> lib_n;
  std::normal_distribution<float> lib_nf(0.5f, 2.0f);
  test::Uniform<float> ours_f(0.02f, 0.9f);
  test::Uniform<double> ours_d(-1.5, 4.0);
  test::Normal<double> ours_n;
  test::Normal<float> ours_nf(0.5f, 2.0f);
  size_t differ = 0;
  for (int i = 0; i < 200000; ++i) {
    float a = lib_f(lib), b = ours_f(ours);
    double c = lib_d(lib), d = ours_d(ours), e = lib_n(lib), f = ours_n(ours);
    float g = lib_nf(lib), h = ours_nf(ours);
    differ += std::memcmp(&a, &b, sizeof a) != 0;
    differ += std::memcmp(&c, &d, sizeof c) != 0;
    differ += std::memcmp(&e, &f, sizeof e) != 0;
    differ += std::memcmp(&g, &h, sizeof g) != 0;
  }
  CHECK(differ == 0);
  CHECK(lib() == ours());  // and the engines stand at the same place
}

TEST_CASE("BigVector: arrays of 2 MB or more start on a 2 MB boundary, advised as huge pages, and keep their elements") {
  // the BVH arrays' allocator (core/big_array.h): whole 2 MB pages of their own, so that an
  // array under 4 MB gets huge pages too; smaller blocks and every block under ASan: operator new
  BigVector<RtWideNode> v;
  std::vector<RtWideNode> want;
  for (uint32_t i = 0; i < 40000; ++i) {  // 10 MB, grown through every size class
    RtWideNode n{};
    n.child[0] = i;
    n.min_x[3] = float(i);
    v.push_back(n);
    want.push_back(n);
    if (v.capacity() * sizeof(RtWideNode) >= (size_t(2) << 20) && BigAllocator<RtWideNode>::maps(v.capacity() * sizeof(RtWideNode)))
      REQUIRE(reinterpret_cast<uintptr_t>(v.data()) % (uintptr_t(2) << 20) == 0);
    else
      REQUIRE(reinterpret_cast<uintptr_t>(v.data()) % alignof(RtWideNode) == 0);
  }
  CHECK(std::memcmp(v.data(), want.data(), want.size() * sizeof(RtWideNode)) == 0);
  if (!BigAllocator<RtWideNode>::maps(v.capacity() * sizeof(RtWideNode))) {
    MESSAGE("under AddressSanitizer: BigVector takes operator new's blocks, so the sanitizer sees them");
    return;
  }
  // the kernel's record of the mapping: "hg" (MADV_HUGEPAGE) in its VmFlags, where the kernel has THP
  std::ifstream smaps("/proc/self/smaps");
  const uintptr_t at = reinterpret_cast<uintptr_t>(v.data());
  std::string line;
  bool inside = false, advised = false, found = false;
  while (std::getline(smaps, line)) {
    unsigned long lo = 0, hi = 0;
    if (std::sscanf(line.c_str(), "%lx-%lx ", &lo, &hi) == 2 && line.find(':') > line.find(' ')) {
      inside = lo <= at && at < hi;
      found = found || inside;
    } else if (inside && line.rfind("VmFlags:", 0) == 0) {
      advised = line.find(" hg") != std::string::npos;
    }
  }
  REQUIRE(found);
  if (std::ifstream("/sys/kernel/mm/transparent_hugepage/enabled"))
    CHECK_MESSAGE(advised, "the array's mapping is not advised as huge pages");
}

TEST_CASE("InstanceVector: per-instance arrays of 512 KB or more start on a 2 MB boundary and keep their elements") {
  using IV = InstanceVector<Mat4>;
  using A = IV::allocator_type;
  CHECK(!A::maps((size_t(512) << 10) - 1));
  CHECK(A::maps(size_t(512) << 10) == BigAllocator<RtWideNode>::maps(size_t(4) << 20));  // off under ASan alone
  IV v;
  std::vector<Mat4> want;
  for (int i = 0; i < 20000; ++i) {  // 2.5 MB of matrices, grown through every size class
    Mat4 m = Mat4::translate({double(i), 0.5 * i, -1.0 * i});
    v.push_back(m);
    want.push_back(m);
    if (A::maps(v.capacity() * sizeof(Mat4)))
      REQUIRE(reinterpret_cast<uintptr_t>(v.data()) % (uintptr_t(2) << 20) == 0);
  }
  CHECK(std::memcmp(v.data(), want.data(), want.size() * sizeof(Mat4)) == 0);
  // what the world fills its per-instance arrays with keeps the same rule through a copy
  IV copy = v;
  CHECK(std::memcmp(copy.data(), want.data(), want.size() * sizeof(Mat4)) == 0);
  if (A::maps(copy.capacity() * sizeof(Mat4))) CHECK(reinterpret_cast<uintptr_t>(copy.data()) % (uintptr_t(2) << 20) == 0);
}

TEST_CASE("BLAS invariants on real meshes") {
  for (const char* f : {"bunny.obj", "armadillo.obj", "dragon_871k.obj"}) {
    Mesh m = load_obj(test::cached_mesh(f), f);
    check_blas(m);
    check_blas(m, BuildQuality::fast);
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
  check_blas(same, BuildQuality::fast);
  Mesh one;
  one.name = "one";
  one.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  one.indices = {0, 1, 2};
  check_blas(one);
  check_blas(one, BuildQuality::fast);
  Mesh empty;
  Mesh zero;  // zero-area only: nothing to hit, empty BVH
  zero.positions = {{0, 0, 0}, {1, 1, 1}, {2, 2, 2}};
  zero.indices = {0, 1, 2, 0, 0, 0};
  for (BuildQuality q : {BuildQuality::fast, BuildQuality::medium, BuildQuality::high}) {
    BuildOptions o;
    o.quality = q;
    CHECK(Blas::build(empty, o).empty());
    CHECK(Blas::build(zero, o).empty());
  }
}

TEST_CASE("refit after deformation matches the boxes of a fresh build's triangles") {
  Mesh m = grid_mesh(60, 7);
  Blas b = Blas::build(m);
  std::mt19937 rng(3);
  test::Uniform<float> wobble(-0.5f, 0.5f);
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
  test::Uniform<float> pos(-100, 100), size(0.1f, 5);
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
  BigVector<RtNode> chain(60, b.nodes()[0]);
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

namespace {

/// Morton code by the definition: bit 3k + 2 of the code is bit k of x's 10-bit cell, 3k + 1
/// of y's, 3k of z's (cells floor(1024 v) clamped to 0..1023), computed in double.
uint32_t morton_by_definition(double x, double y, double z) {
  auto cell = [](double v) { return uint32_t(std::min(1023.0, std::max(0.0, std::floor(v * 1024.0)))); };
  const uint32_t c[3] = {cell(x), cell(y), cell(z)};
  uint32_t code = 0;
  for (int k = 0; k < 10; ++k)
    for (int a = 0; a < 3; ++a) code |= (c[a] >> k & 1u) << (3 * k + 2 - a);
  return code;
}

/// Boxes scattered in a slab, with repeats (equal codes), empty, NaN and infinite ones.
std::vector<Aabb> scattered_boxes(size_t n, uint32_t seed) {
  std::mt19937 rng(seed);
  test::Uniform<float> u(-3.0f, 5.0f), size(0.0f, 0.05f);
  std::vector<Aabb> boxes(n);
  for (size_t i = 0; i < n; ++i) {
    if (i % 97 == 5) continue;  // empty
    if (i % 13 == 0 && i > 0) {
      boxes[i] = boxes[i - 1 - i % 7];  // a repeat of an earlier box
      continue;
    }
    Vec3 lo{u(rng), 0.25f * u(rng), u(rng)};
    boxes[i].grow(lo);
    boxes[i].grow(lo + Vec3{size(rng), size(rng), size(rng)});
    if (i % 101 == 7) boxes[i].max.y = NAN;
    if (i % 103 == 9) boxes[i].min.x = -INFINITY;
  }
  return boxes;
}

}  // namespace

TEST_CASE("Morton order: the codes of the valid box centres ascending, equal codes in index order, on any thread count") {
  CHECK(morton_by_definition(1.0, 1.0, 1.0) == (1u << 30) - 1u);
  for (size_t n : {size_t(0), size_t(1), size_t(1000), size_t(70000)}) {
    const std::vector<Aabb> boxes = scattered_boxes(n, 11);
    // The oracle: centre bounds, codes by definition, a stable sort.
    std::vector<uint32_t> valid;
    Aabb centres;
    for (size_t i = 0; i < n; ++i)
      if (box_ok(boxes[i])) valid.push_back(uint32_t(i)), centres.grow(boxes[i].center());
    const Vec3 e = centres.extent();
    std::vector<uint32_t> code(n, 0);
    for (uint32_t i : valid) {
      const Vec3 c = boxes[i].center() - centres.min;
      code[i] = morton_by_definition(e.x > 0 ? c.x / e.x : 0, e.y > 0 ? c.y / e.y : 0, e.z > 0 ? c.z / e.z : 0);
    }
    std::vector<uint32_t> expected = valid;
    std::stable_sort(expected.begin(), expected.end(), [&](uint32_t a, uint32_t b) { return code[a] < code[b]; });
    for (int threads : {1, 2, 5}) {
      const std::vector<uint64_t> keys = morton_sorted(boxes, threads);
      INFO(n << " boxes, " << threads << " threads");
      REQUIRE(keys.size() == expected.size());
      for (size_t k = 0; k < keys.size(); ++k) {
        INFO("place " << k);
        REQUIRE(uint32_t(keys[k]) == expected[k]);
        REQUIRE(uint32_t(keys[k] >> 32) == code[expected[k]]);
      }
    }
  }
}

TEST_CASE("clustered build (fast quality): leaves are Morton cells of at most 8, in Morton order, the same on any thread count") {
  const std::vector<Aabb> boxes = scattered_boxes(60000, 5);
  std::vector<uint32_t> place(boxes.size(), RT_INVALID);  // each valid box's place in Morton order
  const std::vector<uint64_t> keys = morton_sorted(boxes, 1);
  for (size_t k = 0; k < keys.size(); ++k) place[uint32_t(keys[k])] = uint32_t(k);
  auto box_of = [&](size_t i) { return boxes[i]; };
  BuildOptions o;
  o.threads = 1;
  const BuiltTree tree = build_clustered_sah(boxes.size(), box_of, o, 8);
  check_tree(tree.nodes, boxes, tree.order, keys.size());
  size_t leaves = 0;
  for (const RtNode& n : tree.nodes) {
    if (n.count == 0) continue;
    leaves++;
    INFO("leaf at slot " << n.left_first);
    REQUIRE(n.count <= 8);
    // a cell: consecutive places in Morton order whose codes share every bit above the
    // highest one that differs between the cell and its neighbours
    const uint32_t first = place[tree.order[n.left_first]];
    for (uint32_t k = 0; k < n.count; ++k) REQUIRE(place[tree.order[n.left_first + k]] == first + k);
    const uint32_t lo = uint32_t(keys[first] >> 32), hi = uint32_t(keys[first + n.count - 1] >> 32);
    const uint32_t span = lo == hi ? 0u : 32u - uint32_t(__builtin_clz(lo ^ hi));  // bits that vary inside
    if (first > 0 && span > 0) CHECK((uint32_t(keys[first - 1] >> 32) >> span) != (lo >> span));
    if (first + n.count < keys.size() && span > 0) CHECK((uint32_t(keys[first + n.count] >> 32) >> span) != (hi >> span));
  }
  CHECK(leaves >= keys.size() / 8);
  for (int threads : {2, 4}) {
    o.threads = threads;
    const BuiltTree again = build_clustered_sah(boxes.size(), box_of, o, 8);
    CHECK(again.order == tree.order);
    REQUIRE(again.nodes.size() == tree.nodes.size());
    CHECK(std::memcmp(again.nodes.data(), tree.nodes.data(), tree.nodes.size() * sizeof(RtNode)) == 0);
  }
}
