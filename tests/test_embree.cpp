// The Embree peer tracer against the brute-force oracle and, ray by ray, the host tracer.
#include <doctest/doctest.h>

#include <cmath>
#include <cstdlib>
#include <random>
#include <set>
#include <sstream>

#include "core/error.h"
#include "oracle.h"
#include "render/render.h"
#include "trace/embree_tracer.h"
#include "trace/host_tracer.h"

using namespace clrt;

#ifndef CLRT_HAVE_EMBREE

namespace {

/// Prints why and exits with 77, which ctest reports as skipped (never as passed).
[[noreturn]] void skip_without_embree() {
  MESSAGE("SKIPPED: clrt was built without Embree (CMake did not find libembree-dev 3)");
  std::exit(77);
}

}  // namespace

TEST_CASE("embree vs oracle and host tracer: bunny") { skip_without_embree(); }
TEST_CASE("embree vs oracle and host tracer: 50 mirrored, scaled, rotated instances") {
  skip_without_embree();
}
TEST_CASE("embree packets of 8 and 16 (the bench's peer rows) vs oracle and host tracer") { skip_without_embree(); }

// What can be tested without Embree: the factory refuses with clrt's error.
TEST_CASE("embree: factory without Embree") {
  CHECK_FALSE(embree_available());
  World world(load_scene(test::cached_mesh("bunny.obj")));
  CHECK_THROWS_AS(make_embree_tracer(world, 1), Error);
}

#else

namespace {

/// UV sphere of radius 1: triangle fans at the poles, quads split in two between them.
Mesh uv_sphere(int stacks, int slices) {
  Mesh m;
  m.name = "sphere";
  m.positions.push_back({0, 1, 0});
  for (int i = 1; i < stacks; ++i) {
    double theta = M_PI * i / stacks;
    for (int j = 0; j < slices; ++j) {
      double phi = 2 * M_PI * j / slices;
      m.positions.push_back(Vec3{float(std::sin(theta) * std::cos(phi)), float(std::cos(theta)),
                                 float(std::sin(theta) * std::sin(phi))});
    }
  }
  m.positions.push_back({0, -1, 0});
  auto ring = [&](int i, int j) { return uint32_t(1 + (i - 1) * slices + (j % slices)); };
  uint32_t south = uint32_t(m.positions.size() - 1);
  for (int j = 0; j < slices; ++j) {
    m.indices.insert(m.indices.end(), {0u, ring(1, j + 1), ring(1, j)});
    m.indices.insert(m.indices.end(), {south, ring(stacks - 1, j), ring(stacks - 1, j + 1)});
    for (int i = 1; i + 1 < stacks; ++i) {
      m.indices.insert(m.indices.end(), {ring(i, j), ring(i, j + 1), ring(i + 1, j)});
      m.indices.insert(m.indices.end(), {ring(i, j + 1), ring(i + 1, j + 1), ring(i + 1, j)});
    }
  }
  return m;
}

/// Open height field over [-1, 1]^2 in xz: n x n quads of two triangles, with free edges.
Mesh wave_grid(int n) {
  Mesh m;
  m.name = "wave";
  for (int i = 0; i <= n; ++i)
    for (int j = 0; j <= n; ++j) {
      double x = -1 + 2.0 * j / n, z = -1 + 2.0 * i / n;
      m.positions.push_back(Vec3{float(x), float(0.2 * std::sin(4 * x) * std::cos(3 * z)), float(z)});
    }
  auto at = [&](int i, int j) { return uint32_t(i * (n + 1) + j); };
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      m.indices.insert(m.indices.end(), {at(i, j), at(i + 1, j), at(i, j + 1)});
      m.indices.insert(m.indices.end(), {at(i, j + 1), at(i + 1, j), at(i + 1, j + 1)});
    }
  return m;
}

/// Two meshes, 50 instances: random rotations, non-uniform scales, about a third mirrored,
/// overlapping in a box a few instances wide. Fixed seed.
SceneDesc instanced_scene() {
  SceneDesc s;
  s.path = "embree test scene";
  s.meshes = {uv_sphere(16, 24), wave_grid(32)};
  s.frame_patterns.assign(s.meshes.size(), "");
  std::mt19937 rng(77);
  test::Uniform<double> uni(0.0, 1.0);
  for (int i = 0; i < 50; ++i) {
    Instance inst;
    inst.mesh = uint32_t(i % 2);
    Vec3d axis{uni(rng) - 0.5, uni(rng) - 0.5, uni(rng) - 0.5};
    if (!(length(axis) > 1e-3)) axis = {0, 1, 0};
    Vec3d scale{0.4 + 1.2 * uni(rng), 0.4 + 1.2 * uni(rng), 0.4 + 1.2 * uni(rng)};
    if (uni(rng) < 0.35) scale.x = -scale.x;
    Vec3d at{8 * uni(rng) - 4, 4 * uni(rng) - 2, 8 * uni(rng) - 4};
    inst.world_from_object = Mat4::translate(at) * Mat4::rotate(axis, 360 * uni(rng)) * Mat4::scale(scale);
    s.instances.push_back(inst);
  }
  s.camera = frame_bounds(s.world_bounds());
  return s;
}

std::string describe(size_t i, const RtRay& r, const RtHit& a, const RtHit& b) {
  std::ostringstream s;
  s.precision(9);
  s << "ray " << i << " o=(" << r.o_x << "," << r.o_y << "," << r.o_z << ") d=(" << r.d_x << "," << r.d_y
    << "," << r.d_z << "): embree t=" << a.t << " inst " << a.instance_id << " prim " << a.prim_id
    << ", host t=" << b.t << " inst " << b.instance_id << " prim " << b.prim_id;
  return s.str();
}

/// |cos| of the angle between the ray and the world-space normal of triangle (instance, prim).
double obliquity(const World& world, const RtRay& r, uint32_t instance, uint32_t prim) {
  const Mat4& m = world.world_from_object(instance);
  const Mesh& mesh = world.scene().meshes[world.scene().instances[instance].mesh];
  Vec3d a = m.point(Vec3d(mesh.vertex(prim, 0))), b = m.point(Vec3d(mesh.vertex(prim, 1)));
  Vec3d c = m.point(Vec3d(mesh.vertex(prim, 2))), d{r.d_x, r.d_y, r.d_z};
  Vec3d n = cross(b - a, c - a);
  return std::fabs(dot(n, d)) / (length(n) * length(d));
}

/// Embree against the oracle on every ray; against the host tracer ray by ray, where every
/// disagreement must be a tie for the oracle on the host's side too (the host tracer's own
/// comparison with the oracle is test_host_tracer's) and at most max_differ of the rays;
/// barycentrics against the host's; any-hit against closest-hit.
void check_world(const World& world, const std::vector<RtRay>& rays, const std::string& what,
                 double max_differ, int packet = 1) {
  test::Oracle oracle(world);
  EmbreeTracer embree(world, 0, false, packet);
  HostTracer host;
  host.set_scene(world.buffers());
  std::vector<RtHit> eh, hh;
  embree.closest(rays, eh);
  host.closest(rays, hh);

  // Embree's default triangle test is not guaranteed watertight (that takes
  // RTC_SCENE_FLAG_ROBUST), but every difference from the oracle has been a tie within the
  // oracle's tolerance (16 float ulps, scaled by the ray's obliquity), as for the host tracer.
  test::Comparison c = test::compare_with_oracle(oracle, rays, eh);
  MESSAGE(what << ": embree vs oracle: " << c.summary());
  CHECK_MESSAGE(c.ok(), what << ": embree vs oracle: " << c.summary());

  std::vector<RtRay> differing_rays;
  std::vector<RtHit> differing_host;
  std::string first;
  size_t steep = 0;
  double max_uv_error = 0;
  for (size_t i = 0; i < rays.size(); ++i) {
    const RtHit& a = eh[i];
    const RtHit& b = hh[i];
    if (a.instance_id != b.instance_id || a.prim_id != b.prim_id) {
      if (first.empty()) first = describe(i, rays[i], a, b);
      differing_rays.push_back(rays[i]);
      differing_host.push_back(b);
    } else if (a.instance_id != RT_INVALID && obliquity(world, rays[i], a.instance_id, a.prim_id) > 0.1) {
      // Grazing rays place their hits, so u and v, only loosely; steeper ones must agree.
      steep++;
      max_uv_error = std::max({max_uv_error, double(std::fabs(a.u - b.u)), double(std::fabs(a.v - b.v))});
    }
  }
  test::Comparison ch = test::compare_with_oracle(oracle, differing_rays, differing_host);
  MESSAGE(what << ": embree and host differ on " << differing_rays.size() << " of " << rays.size()
               << " rays; there the host vs oracle: " << ch.summary() << "; max u, v difference on " << steep
               << " common hits at over 0.1 cosine: " << max_uv_error);
  CHECK_MESSAGE(ch.ok(),
                what << ": embree and host differ beyond a tie; " << ch.summary() << "; first: " << first);
  CHECK_MESSAGE(double(differing_rays.size()) <= max_differ * double(rays.size()),
                what << ": embree and host differ on " << differing_rays.size() << " rays; first: " << first);
  CHECK_MESSAGE(max_uv_error < 1e-3, what << ": u, v differ by " << max_uv_error << " on a common hit");

  std::vector<uint8_t> occ;
  embree.occluded(rays, occ);
  size_t disagree = 0;
  for (size_t i = 0; i < rays.size(); ++i) disagree += (occ[i] != 0) != (eh[i].instance_id != RT_INVALID);
  CHECK_MESSAGE(disagree == 0,
                what << ": " << disagree << " rays where embree any-hit and closest-hit disagree");
}

}  // namespace

TEST_CASE("embree vs oracle and host tracer: bunny") {
  World world(load_scene(test::cached_mesh("bunny.obj")));
  REQUIRE(world.buffers().single);
  check_world(world, camera_rays(world.scene(), 320, 180), "bunny camera rays", 1e-3);
  // One ray in eight of test_rays runs along a vertex's coordinate line and meets the mesh
  // exactly at that vertex, where each tracer may pick any triangle around it: a third of
  // those rays differ (all ties for the oracle).
  test::Oracle oracle(world);
  check_world(world, test::test_rays(world.scene().meshes[0], oracle.bounds(), 100000, 1234),
              "bunny test rays", 0.06);
}

TEST_CASE("embree vs oracle and host tracer: 50 mirrored, scaled, rotated instances") {
  World world(instanced_scene());
  REQUIRE_FALSE(world.buffers().single);
  check_world(world, camera_rays(world.scene(), 320, 180), "instances camera rays", 1e-3);
  test::Oracle oracle(world);
  for (uint32_t m = 0; m < 2; ++m)
    check_world(world, test::test_rays(world.scene().meshes[m], oracle.bounds(), 50000, 99 + m),
                "instances test rays (mesh " + std::to_string(m) + ")", 0.06);
}

TEST_CASE("embree packets of 8 and 16 (the bench's peer rows) vs oracle and host tracer") {
  World bunny(load_scene(test::cached_mesh("bunny.obj")));
  World instances(instanced_scene());
  for (int packet : {8, 16}) {
    const std::string k = " (packets of " + std::to_string(packet) + ")";
    check_world(bunny, camera_rays(bunny.scene(), 320, 180), "bunny camera rays" + k, 1e-3, packet);
    check_world(instances, camera_rays(instances.scene(), 320, 180), "instances camera rays" + k, 1e-3, packet);
    test::Oracle oracle(instances);
    check_world(instances, test::test_rays(instances.scene().meshes[0], oracle.bounds(), 20000, 7), "instances test rays" + k,
                0.06, packet);
  }
  CHECK(EmbreeTracer(bunny, 1, false, 8).name().find("packets of 8") != std::string::npos);
  CHECK_THROWS_AS(EmbreeTracer(bunny, 1, false, 4), Error);
}

TEST_CASE("embree: factory, name and build times") {
  CHECK(embree_available());
  World world(instanced_scene());
  std::unique_ptr<Tracer> t = make_embree_tracer(world, 2);
  CHECK(t->name().find("embree") == 0);
  auto* e = dynamic_cast<EmbreeTracer*>(t.get());
  REQUIRE(e != nullptr);
  CHECK(e->blas_build_ms() > 0);
  CHECK(e->tlas_build_ms() > 0);
  // The single-ray entry point gives the batch's hits, over many of the instances.
  std::vector<RtRay> rays = camera_rays(world.scene(), 64, 36);
  std::vector<RtHit> hits;
  t->closest(rays, hits);
  std::set<uint32_t> seen;
  size_t differ = 0;
  for (size_t i = 0; i < rays.size(); ++i) {
    RtHit one = e->closest(rays[i]);
    differ += one.instance_id != hits[i].instance_id || one.prim_id != hits[i].prim_id || one.t != hits[i].t;
    if (one.instance_id != RT_INVALID) seen.insert(one.instance_id);
  }
  CHECK_MESSAGE(differ == 0, differ << " rays where single-ray and batch closest differ");
  CHECK(seen.size() > 10);
  CHECK(*seen.rbegin() < world.scene().instances.size());
  // A miss is t = +inf with both ids invalid.
  RtRay away{100, 100, 100, 0, 1, 1, 1, INFINITY};
  RtHit miss = e->closest(away);
  CHECK(std::isinf(miss.t));
  CHECK(miss.instance_id == RT_INVALID);
  CHECK(miss.prim_id == RT_INVALID);
  CHECK_FALSE(e->occluded(away));
}

#endif
