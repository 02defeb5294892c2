// Two-level traversal: randomly transformed instances against the brute-force double oracle,
// any hit against closest hit, per-frame rebuilds and refits against fresh builds.
#include <doctest/doctest.h>

#include <cstdio>
#include <cstring>
#include <random>
#include <unistd.h>

#include "core/error.h"
#include "core/file_util.h"
#include "mesh_gen.h"
#include "oracle.h"
#include "trace/host_tracer.h"

using namespace clrt;

namespace {

/// Random affine transform: rotation, non-uniform scale, optional shear and mirror.
Mat4 random_transform(std::mt19937& rng, double extent) {
  test::Uniform<double> uni(0, 1);
  Vec3d axis{uni(rng) - 0.5, uni(rng) - 0.5, uni(rng) - 0.5};
  if (!(length(axis) > 1e-3)) axis = {0, 1, 0};
  Vec3d s{0.3 + 2.5 * uni(rng), 0.3 + 2.5 * uni(rng), 0.3 + 2.5 * uni(rng)};
  if (uni(rng) < 0.3) s.x = -s.x;  // mirror
  Mat4 shear;
  if (uni(rng) < 0.3) shear(0, 1) = uni(rng) - 0.5, shear(2, 0) = uni(rng) - 0.5;
  Vec3d t{(uni(rng) - 0.5) * extent, (uni(rng) - 0.5) * extent, (uni(rng) - 0.5) * extent};
  return Mat4::translate(t) * Mat4::rotate(axis, 360 * uni(rng)) * shear * Mat4::scale(s);
}

SceneDesc random_scene(size_t instances, uint32_t seed) {
  std::mt19937 rng(seed);
  SceneDesc s;
  s.path = "random";
  s.meshes.push_back(test::uv_sphere({0, 0, 0}, 1, 24, 12));
  s.meshes.push_back(test::torus(1, 0.3, 32, 12));
  s.meshes.push_back(load_obj(test::cached_mesh("dragon_11k.obj"), "dragon"));
  for (Mesh& m : s.meshes) (void)m;
  s.frame_patterns.assign(s.meshes.size(), "");
  for (size_t i = 0; i < instances; ++i) {
    Instance inst;
    inst.mesh = uint32_t(i % s.meshes.size());
    Mat4 m = random_transform(rng, 30);
    if (inst.mesh == 2) m = m * Mat4::scale({8, 8, 8});  // the dragon is 0.2 units wide
    inst.world_from_object = m;
    s.instances.push_back(inst);
  }
  return s;
}

std::vector<RtRay> scene_rays(const Aabb& b, size_t n, uint32_t seed) {
  n = test::scaled_ray_count(n);  // fewer in the sanitizer pass
  std::mt19937 rng(seed);
  test::Uniform<float> uni(0, 1);
  std::vector<RtRay> rays;
  Vec3 ext = b.extent();
  for (size_t i = 0; i < n; ++i) {
    Vec3 o{b.min.x + uni(rng) * ext.x, b.min.y + uni(rng) * ext.y, b.min.z + uni(rng) * ext.z};
    Vec3 p{b.min.x + uni(rng) * ext.x, b.min.y + uni(rng) * ext.y, b.min.z + uni(rng) * ext.z};
    Vec3 d = (p - o) * (0.2f + uni(rng));
    float tmax = i % 3 == 0 ? 0.5f + uni(rng) : INFINITY;  // some bounded rays (shadow-like)
    rays.push_back({o.x, o.y, o.z, 0.0f, d.x, d.y, d.z, tmax});
  }
  return rays;
}

void check_against_oracle(const World& world, const std::vector<RtRay>& rays, const char* what) {
  test::Oracle oracle(world);
  const std::vector<test::OracleHit> expected = test::oracle_hits(oracle, rays);
  for (Layout layout : {Layout::binary, Layout::wide, Layout::compressed}) {
  INFO(std::string(layout_name(layout)));
  HostTracer tracer(Precision::single, 0, layout);
  tracer.set_scene(world.buffers());
  std::vector<RtHit> hits;
  tracer.closest(rays, hits);
  test::Comparison c = test::compare_with_oracle(oracle, rays, hits, expected);
  MESSAGE(std::string(what) << ": " << c.summary());
  CHECK_MESSAGE(c.ok(), c.summary());
  std::vector<uint8_t> occ;
  tracer.occluded(rays, occ);
  size_t disagree = 0;
  for (size_t i = 0; i < rays.size(); ++i) disagree += (occ[i] != 0) != (hits[i].instance_id != RT_INVALID);
  CHECK_MESSAGE(disagree == 0, what << ": " << disagree << " rays where any-hit and closest-hit disagree");
  }
}

}  // namespace

TEST_CASE("TLAS: 300 randomly transformed instances (mirror, shear, non-uniform scale) vs oracle") {
  for (TlasBuilder b : {TlasBuilder::binned_sah, TlasBuilder::ploc}) {
    WorldOptions opt;
    opt.tlas_builder = b;
    World world(random_scene(300, 42), opt);
    CHECK(!world.buffers().single);
    std::vector<RtRay> rays = scene_rays(world.scene().world_bounds(), 60000, 7);
    check_against_oracle(world, rays, tlas_builder_name(b));
  }
}

TEST_CASE("TLAS: instance world boxes contain their transformed BLAS") {
  World world(random_scene(200, 3));
  for (size_t i = 0; i < world.scene().instances.size(); ++i) {
    const Mesh& m = world.scene().meshes[world.scene().instances[i].mesh];
    Aabb b = world.world_from_object(i).transform_box(world.blases()[world.scene().instances[i].mesh].bounds());
    for (const Vec3& p : m.positions) {
      Vec3d w = world.world_from_object(i).point(Vec3d{p});
      INFO("instance " << i);
      CHECK((w.x >= b.min.x && w.y >= b.min.y && w.z >= b.min.z && w.x <= b.max.x && w.y <= b.max.y && w.z <= b.max.z));
    }
  }
}

TEST_CASE("TLAS: instance boxes from the BLAS root's lanes are the union of the lanes' boxes, inside the bounds' box, around every vertex") {
  World world(random_scene(200, 3));  // mirrored, sheared, non-uniformly scaled instances
  double tight_area = 0, loose_area = 0;
  for (size_t i = 0; i < world.scene().instances.size(); ++i) {
    INFO("instance " << i);
    const uint32_t mesh = world.scene().instances[i].mesh;
    const Blas& blas = world.blases()[mesh];
    const Mat4& m = world.world_from_object(i);
    REQUIRE(!blas.wide().nodes.empty());
    const RtWideNode& root = blas.wide().nodes[0];
    const Aabb tight = instance_world_box(m, root), loose = instance_world_box(m, blas.bounds());
    Aabb united;
    for (int l = 0; l < RT_WIDTH; ++l) {
      if (root.child[l] == RT_INVALID) continue;
      Aabb lane;
      lane.min = {root.min_x[l], root.min_y[l], root.min_z[l]};
      lane.max = {root.max_x[l], root.max_y[l], root.max_z[l]};
      united.grow(instance_world_box(m, lane));
    }
    CHECK(std::memcmp(&tight, &united, sizeof tight) == 0);
    CHECK((tight.min.x >= loose.min.x && tight.min.y >= loose.min.y && tight.min.z >= loose.min.z &&
           tight.max.x <= loose.max.x && tight.max.y <= loose.max.y && tight.max.z <= loose.max.z));
    size_t outside = 0;
    for (const Vec3& p : world.scene().meshes[mesh].positions) {
      Vec3d w = m.point(Vec3d{p});
      outside += !(w.x >= tight.min.x && w.y >= tight.min.y && w.z >= tight.min.z && w.x <= tight.max.x &&
                   w.y <= tight.max.y && w.z <= tight.max.z);
    }
    CHECK(outside == 0);
    tight_area += tight.half_area(), loose_area += loose.half_area();
  }
  MESSAGE("the lanes' boxes cover " << tight_area / loose_area << " of the bounds' boxes' surface area");
}

TEST_CASE("animation: set_time rebuilds the TLAS exactly as a fresh build of that frame") {
  SceneDesc s = random_scene(120, 9);
  std::mt19937 rng(5);
  test::Uniform<double> uni(0, 1);
  for (Instance& i : s.instances) {
    i.motion.spin_axis = {uni(rng), 1, uni(rng)};
    i.motion.spin_deg_per_s = 90 * uni(rng);
    i.motion.bounce = {0, 3 * uni(rng), 0};
    i.motion.period = 0.5 + uni(rng);
  }
  World animated(s);
  for (double t : {0.25, 1.0, 2.7}) {
    animated.set_time(t);
    SceneDesc baked = s;
    for (Instance& i : baked.instances) {
      i.world_from_object = i.world_from_object_at(t);
      i.motion = Motion{};
    }
    World fresh(baked);
    std::vector<RtRay> rays = scene_rays(fresh.scene().world_bounds(), 20000, uint32_t(t * 100));
    HostTracer a, b;
    a.set_scene(animated.buffers());
    b.set_scene(fresh.buffers());
    std::vector<RtHit> ha, hb;
    a.closest(rays, ha);
    b.closest(rays, hb);
    size_t differ = 0;
    for (size_t k = 0; k < rays.size(); ++k)
      differ += ha[k].instance_id != hb[k].instance_id || ha[k].prim_id != hb[k].prim_id || ha[k].t != hb[k].t;
    CHECK_MESSAGE(differ == 0, "t=" << t << ": " << differ << " hits differ between set_time and a fresh build");
    check_against_oracle(animated, rays, "animated frame");
  }
}

TEST_CASE("animation: deforming mesh frames are refit (or rebuilt) and trace like the frame itself") {
  char tmpl[] = "/tmp/clrt_frames_XXXXXX";
  REQUIRE(mkdtemp(tmpl));
  std::string dir = tmpl;
  for (int f = 0; f < 4; ++f) {
    Mesh m = test::height_grid(40, [&](double x, double z) { return 0.15 * std::sin(6 * x + f * 0.8) * std::cos(5 * z - f * 1.7) * (1 + f); });
    char name[64];
    std::snprintf(name, sizeof name, "/wave_%03d.obj", f);
    save_obj(m, dir + name);
  }
  save_obj(test::height_grid(12, [](double x, double z) { return 0.3 * x * z; }), dir + "/still.obj");
  // A static mesh after the deforming one: a rebuilt tree of another size moves its arrays.
  std::string json = R"({"meshes":[{"name":"wave","file":"wave_000.obj","frames":"wave_%03d.obj"},
                                   {"name":"still","file":"still.obj"}],
    "instances":[{"mesh":"wave","scale":4},{"mesh":"wave","translate":[5,0,0],"rotate":[0,1,0,30],"scale":[4,2,4]},
                 {"mesh":"still","translate":[0,-1,0],"scale":8}],
    "fps": 1})";
  write_file_atomic(dir + "/scene.json", json);
  World world(load_scene(dir + "/scene.json"));
  size_t refits = 0, rebuilds = 0;
  for (int f = 1; f < 4; ++f) {
    FrameTimings ft = world.set_time(f);
    refits += ft.refits;
    rebuilds += ft.rebuilds;
    std::vector<RtRay> rays = scene_rays(world.scene().world_bounds(), 20000, uint32_t(f));
    check_against_oracle(world, rays, ("frame " + std::to_string(f)).c_str());
  }
  CHECK(refits == 3);
  CHECK(rebuilds > 0);  // the frames deform enough that the SAH threshold is passed
  MESSAGE("3 frames: " << refits << " refits, " << rebuilds << " rebuilds past the SAH threshold");
  for (int f = 0; f < 4; ++f) {
    char name[64];
    std::snprintf(name, sizeof name, "/wave_%03d.obj", f);
    std::remove((dir + name).c_str());
  }
  std::remove((dir + "/scene.json").c_str());
  std::remove((dir + "/still.obj").c_str());
  rmdir(dir.c_str());
}

TEST_CASE("singular and nearly singular transforms are rejected, mirrors are not") {
  CHECK_THROWS_WITH_AS(check_transform(Mat4::scale({1, 0, 1}), "s.json: instances[0]"),
                       doctest::Contains("singular"), Error);
  CHECK_THROWS_WITH_AS(check_transform(Mat4::scale({1, 1e-8, 1}), "s.json: instances[0]"),
                       doctest::Contains("condition number"), Error);
  CHECK_NOTHROW(check_transform(Mat4::scale({-1, 1, 1}), "mirror"));
  CHECK_NOTHROW(check_transform(Mat4::scale({1, 1e-6 * 1e3, 1}), "1e-3 scale"));
  Mat4 m;
  m(3, 0) = 1;
  CHECK_THROWS_WITH_AS(check_transform(m, "s.json: instances[0]"), doctest::Contains("last row"), Error);
}
