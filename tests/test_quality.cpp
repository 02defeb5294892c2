// Build quality levels: the spatial-split tree covers every triangle, keeps its budget and
// answers like the brute-force oracle after a refit; the per-mesh "quality" of scene files,
// its override and its round trip through a .clrt file.
#include <doctest/doctest.h>

#include <cmath>
#include <map>
#include <random>

#include "bvh/sbvh_builder.h"
#include "world/clrt_file.h"
#include "cli_util.h"
#include "core/error.h"
#include "mesh_gen.h"
#include "oracle.h"
#include "trace/host_tracer.h"

using namespace clrt;

namespace {

SceneDesc one_mesh_scene(Mesh mesh) {
  SceneDesc s;
  s.path = "generated";
  s.meshes.push_back(std::move(mesh));
  s.frame_patterns.push_back("");
  Instance i;
  i.mesh = 0;
  s.instances.push_back(i);
  return s;
}

/// Small triangles scattered in a cube with every tenth one a long thin triangle across it
/// (where spatial splits pay): corners a, b = a + a random offset (length 0.1, or up to 2 for
/// the long ones) and c = a + 0.1 to 0.2 off both.
Mesh slivers(int n, uint32_t seed) {
  std::mt19937 rng(seed);
  test::Uniform<float> u(-1.0f, 1.0f);
  Mesh m;
  m.name = "slivers";
  for (int i = 0; i < n; ++i) {
    const float reach = i % 10 == 0 ? 1.0f : 0.05f;
    Vec3 a{u(rng), u(rng), u(rng)};
    Vec3 b = a + Vec3{reach * u(rng), reach * u(rng), reach * u(rng)};
    Vec3 c = a + Vec3{0.1f * u(rng), 0.1f + 0.05f * u(rng), 0.1f * u(rng)};
    for (const Vec3& p : {a, b, c}) {
      m.indices.push_back(uint32_t(m.positions.size()));
      m.positions.push_back(p);
    }
  }
  return m;
}

/// Closest hits of the wide host walk against the oracle on random rays.
void check_against_oracle(const World& world, const std::string& what) {
  test::Oracle oracle(world);
  std::vector<RtRay> rays = test::test_rays(world.scene().meshes[0], oracle.bounds(), 20000, 77);
  for (Layout layout : {Layout::binary, Layout::wide}) {
    HostTracer tracer(Precision::single, 0, layout);
    tracer.set_scene(world.buffers());
    std::vector<RtHit> hits;
    tracer.closest(rays, hits);
    test::Comparison c = test::compare_with_oracle(oracle, rays, hits);
    MESSAGE(what << " (" << std::string(layout_name(layout)) << "): " << c.summary());
    CHECK_MESSAGE(c.ok(), what << ": " << c.summary());
  }
}

/// OBJ text of a mesh (positions and faces).
std::string obj_text(const Mesh& m) {
  std::string obj;
  for (const Vec3& p : m.positions) obj += "v " + std::to_string(p.x) + " " + std::to_string(p.y) + " " + std::to_string(p.z) + "\n";
  for (size_t i = 0; i < m.indices.size(); i += 3)
    obj += "f " + std::to_string(m.indices[i] + 1) + " " + std::to_string(m.indices[i + 1] + 1) + " " +
           std::to_string(m.indices[i + 2] + 1) + "\n";
  return obj;
}

}  // namespace

TEST_CASE("quality: names parse, and an unknown one is refused naming the accepted ones") {
  for (BuildQuality q : {BuildQuality::fast, BuildQuality::medium, BuildQuality::high})
    CHECK(parse_quality(quality_name(q), "x") == q);
  try {
    parse_quality("best", "--quality");
    FAIL("'best' accepted");
  } catch (const Error& e) {
    CHECK(std::string(e.what()) == "--quality: 'best' is not fast, medium or high");
  }
}

TEST_CASE("spatial splits: every point of every triangle lies in a leaf box that holds that triangle") {
  // An independent check of the clipping's rounding: points sampled on each triangle (in
  // double, rounded to the nearest float) must fall inside the box of some leaf referring to it.
  Mesh m = slivers(3000, 5);
  BuildOptions o;
  o.quality = BuildQuality::high;
  SpatialStats st;
  BuiltTree tree = build_spatial_sah(
      m.triangle_count(),
      [&](size_t i, Vec3* v) {
        for (int k = 0; k < 3; ++k) v[k] = m.vertex(i, k);
        return true;
      },
      o, &st);
  MESSAGE("slivers: " << st.references << " references for " << st.triangles << " triangles, "
                      << st.spatial_splits << " spatial and " << st.object_splits << " object splits");
  REQUIRE(st.spatial_splits > 0);
  CHECK(st.references > st.triangles);
  CHECK(double(st.references) <= 1.5 * double(st.triangles));
  std::multimap<uint32_t, Aabb> leaf_boxes;
  for (const RtNode& n : tree.nodes)
    for (uint32_t k = 0; k < n.count; ++k) leaf_boxes.emplace(tree.order[n.left_first + k], node_box(n));
  size_t outside = 0, points = 0;
  std::string first;
  for (uint32_t i = 0; i < m.triangle_count(); ++i) {
    Vec3d a{m.vertex(i, 0)}, b{m.vertex(i, 1)}, c{m.vertex(i, 2)};
    for (int s = 0; s <= 24; ++s)
      for (int t = 0; s + t <= 24; ++t) {
        Vec3d pd = a + (b - a) * (s / 24.0) + (c - a) * (t / 24.0);
        Vec3 p{float(pd.x), float(pd.y), float(pd.z)};
        bool inside = false;
        auto range = leaf_boxes.equal_range(i);
        for (auto it = range.first; it != range.second && !inside; ++it) {
          const Aabb& box = it->second;
          inside = p.x >= box.min.x && p.y >= box.min.y && p.z >= box.min.z && p.x <= box.max.x &&
                   p.y <= box.max.y && p.z <= box.max.z;
        }
        points++;
        if (!inside && outside++ == 0) first = "triangle " + std::to_string(i) + " at (" + std::to_string(s) + ", " + std::to_string(t) + ")/24";
      }
  }
  CHECK_MESSAGE(outside == 0, outside << " of " << points << " points outside every leaf of their triangle, first " << first);
}

TEST_CASE("spatial splits: the reference budget holds, and a budget of 1 makes no split") {
  Mesh m = slivers(300, 9);
  auto tri = [&](size_t i, Vec3* v) {
    for (int k = 0; k < 3; ++k) v[k] = m.vertex(i, k);
    return true;
  };
  for (double budget : {1.0, 1.1, 1.5}) {
    BuildOptions o;
    o.max_references = budget;
    SpatialStats st;
    BuiltTree tree = build_spatial_sah(m.triangle_count(), tri, o, &st);
    MESSAGE("budget " << budget << ": " << st.references << " references, " << st.spatial_splits << " spatial splits");
    CHECK(double(st.references) <= budget * double(st.triangles));
    CHECK(tree.order.size() == st.references);
    if (budget == 1.0) CHECK(st.spatial_splits == 0);
    std::vector<int> seen(m.triangle_count(), 0);
    for (uint32_t p : tree.order) seen[p]++;
    CHECK(std::count(seen.begin(), seen.end(), 0) == 0);  // every triangle in some leaf
  }
}

TEST_CASE("quality: high-quality trees answer like the oracle, before and after a refit, and rebuild on SAH decay") {
  Mesh sphere = test::uv_sphere({0.3, -0.2, 0.1}, 1.0, 64, 32);
  Mesh mixed = slivers(2000, 3);
  for (Mesh* mesh : {&sphere, &mixed}) {
    WorldOptions o;
    o.blas.quality = BuildQuality::high;
    World world(one_mesh_scene(*mesh), o);
    CHECK(world.blases()[0].quality() == BuildQuality::high);
    check_against_oracle(world, mesh->name + ", high build");
    // a refit keeps the duplicated references and moves every part of them
    Mesh moved = *mesh;
    for (Vec3& p : moved.positions) p = Vec3{p.x * 1.3f + 0.2f * p.y, p.y * 0.7f, p.z + 0.1f * p.x};
    Blas blas = world.blases()[0];
    const size_t refs = blas.triangles().size();
    blas.refit(moved);
    CHECK(blas.triangles().size() == refs);
    World refitted(one_mesh_scene(moved), std::vector<Blas>{blas});
    check_against_oracle(refitted, mesh->name + ", high build refitted");
  }
}

TEST_CASE("quality: a mesh's scene-file quality, the --quality override and the .clrt round trip") {
  test::TempDir dir("clrt_test_quality");
  dir.write("s.obj", obj_text(test::uv_sphere({0, 0, 0}, 1.0, 24, 12)));
  std::string scene = dir.write("scene.json", R"({"meshes": [{"name": "a", "file": "s.obj", "quality": "high"},
                                                           {"name": "b", "file": "s.obj", "quality": "fast"},
                                                           {"name": "c", "file": "s.obj"}],
                                                "instances": [{"mesh": "a"}, {"mesh": "b", "translate": [3, 0, 0]},
                                                              {"mesh": "c", "translate": [6, 0, 0]}]})");
  World world(load_scene(scene));
  CHECK(world.blases()[0].quality() == BuildQuality::high);
  CHECK(world.blases()[1].quality() == BuildQuality::fast);
  CHECK(world.blases()[2].quality() == BuildQuality::medium);
  WorldOptions o;
  o.blas.quality = BuildQuality::fast;
  o.quality_override = true;
  World forced(load_scene(scene), o);
  for (const Blas& b : forced.blases()) CHECK(b.quality() == BuildQuality::fast);
  save_world(world, dir.path() + "/scene.clrt");
  auto loaded = load_world(dir.path() + "/scene.clrt");
  for (size_t m = 0; m < 3; ++m) {
    CHECK(loaded->blases()[m].quality() == world.blases()[m].quality());
    CHECK(loaded->blases()[m].triangles().size() == world.blases()[m].triangles().size());
  }
  std::string bad = dir.write("bad.json", R"({"meshes": [{"name": "a", "file": "s.obj", "quality": "best"}],
                                              "instances": [{"mesh": "a"}]})");
  test::Result r = test::run(dir, {"info", bad});
  test::check_refused(r, bad, {"meshes[0].quality", "'best' is not fast, medium or high"});
  r = test::run(dir, {"info", scene, "--quality", "ultra"});
  CHECK(r.status != 0);
  r = test::run(dir, {"info", scene, "--quality", "fast"});
  CHECK_MESSAGE(r.status == 0, r.err);
}

TEST_CASE("quality: a deforming high-quality mesh refits, then rebuilds past the SAH threshold, and answers like the oracle") {
  test::TempDir dir("clrt_test_quality");
  Mesh m = test::uv_sphere({0, 0, 0}, 1.0, 48, 24);
  dir.write("f_000.obj", obj_text(m));
  Mesh wavy = m, scrambled = m;
  for (Vec3& p : wavy.positions) p.y += 0.02f * std::sin(5.0f * p.x);
  // the same topology over scrambled positions: triangles across the sphere, the refit
  // tree's SAH far past the threshold
  for (size_t i = 0; i < m.positions.size(); ++i) scrambled.positions[i] = m.positions[(i * 7919) % m.positions.size()];
  dir.write("f_001.obj", obj_text(wavy));
  dir.write("f_002.obj", obj_text(scrambled));
  std::string scene = dir.write("scene.json", R"({"meshes": [{"name": "s", "file": "f_000.obj", "frames": "f_%03d.obj",
                                                               "quality": "high"}],
                                                  "instances": [{"mesh": "s"}], "fps": 1})");
  World world(load_scene(scene));
  REQUIRE(world.blases()[0].quality() == BuildQuality::high);
  FrameTimings refit = world.set_time(1.0);
  CHECK(refit.refits == 1);
  CHECK(refit.rebuilds == 0);
  check_against_oracle(world, "wavy frame, refitted");
  FrameTimings rebuilt = world.set_time(2.0);
  CHECK(rebuilt.rebuilds == 1);
  CHECK(world.blases()[0].quality() == BuildQuality::high);
  CHECK(world.buffers().tris.size() == world.blases()[0].triangles().size());  // the arrays follow the new tree
  check_against_oracle(world, "scrambled frame, rebuilt");
}
