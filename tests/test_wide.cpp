// The wide layout: the collapse's structure, and the wide walk against the binary one (the
// reference layout) ray by ray on the real meshes and the anchor scenes.
#include <doctest/doctest.h>

#include <algorithm>
#include <cstring>

#include "core/error.h"
#include "mesh_gen.h"
#include "oracle.h"
#include "render/render.h"
#include "trace/host_tracer.h"
#include "trace/traverse.h"

using namespace clrt;

namespace {

Aabb lane_aabb(const RtWideNode& n, int i) {
  Aabb b;
  b.min = {n.min_x[i], n.min_y[i], n.min_z[i]};
  b.max = {n.max_x[i], n.max_y[i], n.max_z[i]};
  return b;
}

/// Every triangle slot appears in exactly one packet lane with its own vertices and prim id,
/// every lane box contains what is below it, children follow parents, depth and stack bounds.
void check_wide(const Blas& b, const Mesh& mesh, const std::string& what) {
  const WideTree& w = b.wide();
  INFO(what);
  REQUIRE(!w.nodes.empty());
  std::vector<int> seen(b.triangles().size(), 0);
  for (const RtTriPacket& p : w.packets)
    for (int l = 0; l < RT_PACKET; ++l) {
      if (p.tri_index[l] == RT_INVALID) {
        CHECK(p.prim_id[l] == RT_INVALID);
        CHECK((p.v0[0][l] == 0 && p.v1[1][l] == 0 && p.v2[2][l] == 0));
        continue;
      }
      REQUIRE(p.tri_index[l] < b.triangles().size());
      const RtTriangle& t = b.triangles()[p.tri_index[l]];
      seen[p.tri_index[l]]++;
      CHECK(p.prim_id[l] == t.prim_id);
      CHECK((p.v0[0][l] == t.v0_x && p.v1[1][l] == t.v1_y && p.v2[2][l] == t.v2_z && p.v0[2][l] == t.v0_z));
    }
  size_t missing = std::count(seen.begin(), seen.end(), 0), twice = 0;
  for (int s : seen) twice += s > 1;
  CHECK_MESSAGE(missing == 0, missing << " triangles in no packet");
  CHECK_MESSAGE(twice == 0, twice << " triangles in several packets");
  // Boxes: a lane's box contains its child node's lanes, or its packets' triangles.
  size_t bad = 0;
  for (const RtWideNode& n : w.nodes)
    for (int i = 0; i < RT_WIDTH; ++i) {
      if (n.child[i] == RT_INVALID) continue;
      Aabb box = lane_aabb(n, i), inner;
      if (leaf_size(n.meta[i]) == 0) {
        CHECK(n.child[i] < w.nodes.size());
        for (int k = 0; k < RT_WIDTH; ++k) inner.grow(lane_aabb(w.nodes[n.child[i]], k));
      } else {
        for (uint32_t p = n.child[i]; p < n.child[i] + leaf_size(n.meta[i]); ++p)
          for (int l = 0; l < RT_PACKET; ++l)
            if (w.packets[p].tri_index[l] != RT_INVALID) {
              const RtTriangle& t = b.triangles()[w.packets[p].tri_index[l]];
              inner.grow(Vec3{t.v0_x, t.v0_y, t.v0_z});
              inner.grow(Vec3{t.v1_x, t.v1_y, t.v1_z});
              inner.grow(Vec3{t.v2_x, t.v2_y, t.v2_z});
            }
      }
      bad += !box.contains(inner);
    }
  CHECK_MESSAGE(bad == 0, bad << " lane boxes do not contain their contents");
  WideStats s = wide_stats(w.nodes);
  CHECK(s.depth <= b.stats().depth);
  CHECK((RT_WIDTH - 1) * s.depth + 1 <= RT_WIDE_STACK);
  CHECK(s.lanes_used == s.nodes - 1 + s.leaves);  // every node but the root fills one lane
  CHECK_NOTHROW(validate_wide(w, b.triangles().size(), mesh.triangle_count(), what));
  MESSAGE(what << ": binary " << b.stats().nodes << " nodes depth " << b.stats().depth << " -> wide " << s.nodes
               << " nodes depth " << s.depth << ", " << s.packets << " packets, "
               << double(s.lanes_used) / double(s.nodes) << " lanes/node, SAH " << s.sah_cost);
}

/// t of the scalar watertight test (rt_triangle) of the ray on the hit's triangle, in the
/// hit's instance space: the independent check that a hit is a hit of that triangle.
float scalar_t(const SceneBuffers& sb, const RtRay& ray, const RtHit& h) {
  namespace F = rt_float;
  F::RtVec o = F::rt_vec(ray.o_x, ray.o_y, ray.o_z), d = F::rt_vec(ray.d_x, ray.d_y, ray.d_z);
  F::RtRaySetup r = sb.single ? F::rt_setup(o, d, ray.tmin) : F::rt_instance_ray(&sb.instances[h.instance_slot], o, d, ray.tmin);
  F::RtHitR hit = F::rt_hit_init(ray.tmax);
  return F::rt_triangle(&r, &sb.tris[h.tri_index], h.tri_index, &hit) ? hit.t : NAN;
}

/// Distance in float steps between two finite floats of the same sign.
uint32_t ulps(float a, float b) {
  int32_t ia, ib;
  std::memcpy(&ia, &a, 4);
  std::memcpy(&ib, &b, 4);
  return uint32_t(ia > ib ? ia - ib : ib - ia);
}

/// The wide walk against the binary walk on the same rays. Every lane does the scalar
/// arithmetic, so a triangle's t, u, v are bit for bit the binary layout's; the walks differ
/// only in which boxes they test and in what order, which can change the answer only where
/// two triangles are (nearly) equally near: either an exact tie on another triangle, or
/// triangles within a few float steps of t where the box culling of the ordered walk
/// (entry < t of the hit so far) meets them in another order. Every such answer must be a
/// real hit of its triangle (the scalar watertight test gives the same t), within 4 float
/// steps of the other layout's t. Hit/miss and any-hit never differ.
void compare_layouts(const World& world, const std::vector<RtRay>& rays, const std::string& what,
                     Layout layout = Layout::wide) {
  HostTracer binary(Precision::single, 0, Layout::binary), wide(Precision::single, 0, layout);
  binary.set_scene(world.buffers());
  wide.set_scene(world.buffers());
  std::vector<RtHit> hb, hw;
  binary.closest(rays, hb);
  wide.closest(rays, hw);
  size_t hits = 0, hit_miss = 0, near_ties = 0, exact_ties = 0, other = 0, bad_ties = 0;
  uint32_t max_ulps = 0;
  uint64_t steps_b = 0, steps_w = 0;
  std::string first;
  for (size_t i = 0; i < rays.size(); ++i) {
    bool b_hit = hb[i].instance_id != RT_INVALID, w_hit = hw[i].instance_id != RT_INVALID;
    hits += b_hit;
    steps_b += hb[i].steps, steps_w += hw[i].steps;
    bool same_t = std::memcmp(&hb[i].t, &hw[i].t, 4) == 0;
    bool same_id = hb[i].instance_id == hw[i].instance_id && hb[i].prim_id == hw[i].prim_id;
    bool same_rest = std::memcmp(&hb[i].u, &hw[i].u, 8) == 0 && hb[i].tri_index == hw[i].tri_index &&
                     hb[i].instance_slot == hw[i].instance_slot;
    bool bad = false;
    if (b_hit != w_hit) {
      hit_miss++, bad = true;
    } else if (b_hit && !same_id) {
      same_t ? exact_ties++ : near_ties++;
      uint32_t u = ulps(hb[i].t, hw[i].t);
      max_ulps = std::max(max_ulps, u);
      bool real = scalar_t(world.buffers(), rays[i], hb[i]) == hb[i].t && scalar_t(world.buffers(), rays[i], hw[i]) == hw[i].t;
      if (!real || u > 4) bad_ties++, bad = true;
    } else if (!same_t || !same_rest) {
      other++, bad = true;
    }
    if (bad && first.empty())
      first = "ray " + std::to_string(i) + ": binary t=" + std::to_string(hb[i].t) + " prim " +
              std::to_string(hb[i].prim_id) + ", wide t=" + std::to_string(hw[i].t) + " prim " +
              std::to_string(hw[i].prim_id);
  }
  std::vector<uint8_t> ob, ow;
  binary.occluded(rays, ob);
  wide.occluded(rays, ow);
  size_t occ = 0;
  for (size_t i = 0; i < rays.size(); ++i) occ += ob[i] != ow[i];
  MESSAGE(what << " (" << std::string(layout_name(layout)) << "): " << rays.size() << " rays, " << hits << " hits; hit/miss differ " << hit_miss
               << ", another triangle at the same t " << exact_ties << ", within " << max_ulps << " float steps "
               << near_ties << " (not real or too far: " << bad_ties << "), same triangle but other fields differ "
               << other << ", occlusion differs " << occ << "; nodes visited per ray binary "
               << double(steps_b) / double(rays.size()) << ", wide " << double(steps_w) / double(rays.size()));
  CHECK_MESSAGE(hit_miss == 0, what << ": " << first);
  CHECK_MESSAGE(bad_ties == 0, what << ": " << first);
  CHECK_MESSAGE(other == 0, what << ": " << first);
  CHECK_MESSAGE(occ == 0, what << ": " << occ << " occlusion answers differ");
}


}  // namespace

void check_collapse(const Mesh& mesh, const std::string& what) { check_wide(Blas::build(mesh), mesh, what); }

TEST_CASE("wide refit: new positions of the same topology keep the wide shape and refit its boxes and packets") {
  Mesh m = test::height_grid(32, [](double x, double z) { return 0.1 * x * z; });
  Blas b = Blas::build(m);
  size_t nodes = b.wide().nodes.size(), packets = b.wide().packets.size();
  for (Vec3& p : m.positions) p = Vec3{p.x * 2.0f, p.y + 3.0f * p.x, -p.z};
  b.refit(m);
  CHECK(b.wide().nodes.size() == nodes);
  CHECK(b.wide().packets.size() == packets);
  check_wide(b, m, "refit grid");
}

TEST_CASE("wide collapse: every triangle in one packet lane, boxes contain their contents, bounded depth") {
  for (const char* f : {"bunny.obj", "armadillo.obj", "dragon_871k.obj"}) {
    SceneDesc s = load_scene(test::cached_mesh(f));
    check_collapse(s.meshes[0], f);
  }
  check_collapse(test::height_grid(1, [](double, double) { return 0.0; }), "two-triangle grid");
  Mesh one;
  one.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  one.indices = {0, 1, 2};
  check_collapse(one, "one triangle");
}

TEST_CASE("wide collapse: a large tree's parallel collapse gives the same arrays on 1, 2 and 4 threads") {
  SceneDesc s = load_scene(test::cached_mesh("dragon_202k.obj"));
  for (BuildQuality q : {BuildQuality::fast, BuildQuality::high}) {
    BuildOptions o;
    o.quality = q;
    Blas b = Blas::build(s.meshes[0], o);
    REQUIRE(b.nodes().size() >= 65536);  // the parallel path
    const WideTree one = collapse_blas(b.nodes(), b.triangles(), RT_WIDTH, 1);
    for (int threads : {2, 4}) {
      const WideTree w = collapse_blas(b.nodes(), b.triangles(), RT_WIDTH, threads);
      INFO(quality_name(q) << " build, " << threads << " threads");
      REQUIRE(w.nodes.size() == one.nodes.size());
      REQUIRE(w.packets.size() == one.packets.size());
      CHECK(std::memcmp(w.nodes.data(), one.nodes.data(), one.nodes.size() * sizeof(RtWideNode)) == 0);
      CHECK(std::memcmp(w.packets.data(), one.packets.data(), one.packets.size() * sizeof(RtTriPacket)) == 0);
    }
    validate_wide(one, b.triangles().size(), s.meshes[0].triangle_count(), "dragon_202k");
  }
}

TEST_CASE("wide collapse: narrower collapses leave the upper lanes empty and make more nodes") {
  SceneDesc s = load_scene(test::cached_mesh("bunny.obj"));
  Blas b = Blas::build(s.meshes[0]);
  size_t prev_nodes = 0;
  for (int width : {8, 4, 2}) {
    WideTree w = collapse_blas(b.nodes(), b.triangles(), width);
    WideStats st = wide_stats(w.nodes);
    for (const RtWideNode& n : w.nodes)
      for (int i = width; i < RT_WIDTH; ++i) CHECK(n.child[i] == RT_INVALID);
    MESSAGE("width " << width << ": " << st.nodes << " nodes, depth " << st.depth << ", SAH " << st.sah_cost);
    CHECK(st.nodes > prev_nodes);
    prev_nodes = st.nodes;
  }
  CHECK_THROWS_AS(collapse_blas(b.nodes(), b.triangles(), 9), Error);
}

TEST_CASE("wide walk vs binary walk: real meshes (single) and anchor scenes (two-level)") {
  for (const char* f : {"bunny.obj", "armadillo.obj", "dragon_871k.obj"}) {
    World world(load_scene(test::cached_mesh(f)));
    REQUIRE(world.buffers().single);
    for (Layout l : {Layout::wide, Layout::compressed}) compare_layouts(world, test::mixed_rays(world, 100000, 7), f, l);
  }
  for (const char* f : {"armadillos.json", "swarm.json", "mixed.json", "default.json"}) {
    World world(load_scene(std::string(CLRT_ASSET_DIR) + "/scenes/" + f));
    REQUIRE(!world.buffers().single);
    for (Layout l : {Layout::wide, Layout::compressed}) compare_layouts(world, test::mixed_rays(world, 50000, 8), f, l);
  }
}

TEST_CASE("compressed nodes: decoded child boxes contain the wide node's, same children, tight grid") {
  for (const char* f : {"bunny.obj", "dragon_871k.obj"}) {
    SceneDesc s = load_scene(test::cached_mesh(f));
    Blas b = Blas::build(s.meshes[0]);
    const BigVector<RtWideNode>& w = b.wide().nodes;
    BigVector<RtQuantNode> q(w.size());
    quantize_wide(w.data(), 0, w.size(), q);
    size_t lanes = 0, outside = 0, wrong = 0;
    double growth = 0;
    for (size_t k = 0; k < w.size(); ++k) {
      uint32_t e = q[k].exps;
      for (int i = 0; i < RT_WIDTH; ++i) {
        wrong += q[k].child[i] != w[k].child[i] || q[k].meta[i] != w[k].meta[i];
        bool used = w[k].child[i] != RT_INVALID;
        wrong += used != bool(e >> (24 + i) & 1u);
        if (!used) continue;
        lanes++;
        const float o[3] = {q[k].o_x, q[k].o_y, q[k].o_z};
        const uchar_t* lo[3] = {q[k].lo_x, q[k].lo_y, q[k].lo_z};
        const uchar_t* hi[3] = {q[k].hi_x, q[k].hi_y, q[k].hi_z};
        const float wl[3] = {w[k].min_x[i], w[k].min_y[i], w[k].min_z[i]};
        const float wh[3] = {w[k].max_x[i], w[k].max_y[i], w[k].max_z[i]};
        double area_q = 0, area_w = 0, eq[3], ew[3];
        for (int a = 0; a < 3; ++a) {
          int bits = int(((e >> (8 * a)) & 0xFFu) << 23);
          float step;
          std::memcpy(&step, &bits, 4);
          float dl = o[a] + step * float(lo[a][i]), dh = o[a] + step * float(hi[a][i]);
          outside += !(dl <= wl[a] && dh >= wh[a]);
          eq[a] = double(dh) - dl, ew[a] = double(wh[a]) - wl[a];
        }
        area_q = eq[0] * eq[1] + eq[1] * eq[2] + eq[2] * eq[0];
        area_w = ew[0] * ew[1] + ew[1] * ew[2] + ew[2] * ew[0];
        if (area_w > 0) growth += area_q / area_w;
      }
    }
    MESSAGE(f << ": " << lanes << " lanes, mean surface area of the decoded boxes " << growth / double(lanes)
              << "x the exact ones");
    CHECK_MESSAGE(outside == 0, outside << " decoded planes inside the exact box");
    CHECK(wrong == 0);
    CHECK(growth / double(lanes) < 1.5);  // 8 bits per plane: a few percent larger, not a loose grid
  }
}

TEST_CASE("wide arrays from a file: forged nodes and packets are refused naming the file") {
  Mesh m = test::height_grid(8, [](double x, double z) { return 0.1 * x * z; });
  Blas b = Blas::build(m);
  auto refused = [&](WideTree w, const char* expect) {
    try {
      Blas::from_arrays(b.nodes(), b.triangles(), std::move(w), m.triangle_count(), "forged.clrt");
      FAIL("forged wide arrays accepted: " << expect);
    } catch (const Error& e) {
      std::string msg = e.what();
      CHECK_MESSAGE(msg.find("forged.clrt") != std::string::npos, msg);
      CHECK_MESSAGE(msg.find(expect) != std::string::npos, msg);
    }
  };
  CHECK_NOTHROW(Blas::from_arrays(b.nodes(), b.triangles(), b.wide(), m.triangle_count(), "ok.clrt"));
  REQUIRE(b.wide().nodes.size() >= 2);
  WideTree w = b.wide();
  int inner = -1;
  for (int i = 0; i < RT_WIDTH; ++i)
    if (w.nodes[0].child[i] != RT_INVALID && leaf_size(w.nodes[0].meta[i]) == 0) inner = i;
  REQUIRE(inner >= 0);
  w.nodes[0].child[inner] = 0;  // the root its own child: a cycle
  refused(w, "child out of range");
  w = b.wide();
  w.nodes.push_back(w.nodes.back());  // a node nobody points to
  refused(w, "not reachable");
  w = b.wide();
  for (int i = 0; i < RT_WIDTH; ++i)
    if (w.nodes[0].child[i] == RT_INVALID) w.nodes[0].min_x[i] = 0, w.nodes[0].max_x[i] = 1;
  if (w.nodes[0].child[RT_WIDTH - 1] == RT_INVALID) refused(w, "empty lane");
  w = b.wide();
  w.packets[0].tri_index[0] = uint32_t(b.triangles().size());
  refused(w, "outside its mesh");
  w = b.wide();
  for (RtWideNode& n : w.nodes)
    for (int i = 0; i < RT_WIDTH; ++i)
      if (leaf_size(n.meta[i]) > 0) n.meta[i] = (n.meta[i] & ~RT_LEAF_MASK) | (uint32_t(w.packets.size()) + 1);
  refused(w, "outside the packet array");
  w = b.wide();
  w.nodes[0].meta[0] ^= 1u << RT_ORDER_SHIFT;  // two ranks name the same slot in one order row
  refused(w, "not a permutation");
  refused(WideTree{}, "wide BVH missing");
}

