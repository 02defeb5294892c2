// Numerical robustness of the one traversal on both of its runners, the host tracer and the
// OpenCL kernels: watertightness, self-intersection, axis-aligned and degenerate rays,
// non-finite rays, degenerate geometry, extreme transforms and 32-bit limits. Every case is
// seeded and prints its figures (rays, failures) per runner.
#include <doctest/doctest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <random>
#include <sstream>

#include "bvh/index_limits.h"
#include "core/error.h"
#include "device_util.h"
#include "mesh_gen.h"
#include "oracle.h"
#include "render/render.h"
#include "trace/cl_tracer.h"
#include "trace/host_tracer.h"
#include "trace/traverse.h"

using namespace clrt;

namespace {

/// The runners of the shared traversal over one world, in every layout: the host tracer
/// (float) and the OpenCL kernels (PoCL on the test machines, with the any-hit kernel built),
/// each walking the binary, the wide and the compressed layout; then both walking the wide
/// layout of the same scene built at the high quality (spatial splits, so triangles in
/// several leaves, and reinsertion), at the world's time; then the packet walk over both
/// wide layouts on the host and over the first on OpenCL, and the GPU-shaped walks of the wide,
/// binary and compressed layouts on OpenCL.
class Runners {
 public:
  static constexpr size_t count = 14;
  explicit Runners(const World& world) {
    for (Layout l : {Layout::binary, Layout::wide, Layout::compressed}) {
      tracers_.push_back(std::make_unique<HostTracer>(Precision::single, 0, l));
      tracers_.push_back(std::make_unique<ClTracer>(test::cl_context_or_skip(), true, "trace.cl",
                                                    std::vector<std::string>{}, l));
    }
    for (auto& t : tracers_) t->set_scene(world.buffers());
    WorldOptions high;
    high.blas.quality = BuildQuality::high;
    high_ = std::make_unique<World>(world.scene(), high);
    high_->set_time(world.time());
    for (int k = 0; k < 2; ++k) {
      tracers_.push_back(k == 0 ? std::unique_ptr<Tracer>(std::make_unique<HostTracer>(Precision::single, 0, Layout::wide))
                                : std::make_unique<ClTracer>(test::cl_context_or_skip(), true, "trace.cl",
                                                             std::vector<std::string>{}, Layout::wide));
      tracers_.back()->set_scene(high_->buffers());
    }
    // the packet walk, forced on for every batch, over both builds' wide layouts
    tracers_.push_back(std::make_unique<HostTracer>(Precision::single, 0, Layout::wide, Packets::on));
    tracers_.back()->set_scene(world.buffers());
    tracers_.push_back(std::make_unique<HostTracer>(Precision::single, 0, Layout::wide, Packets::on));
    tracers_.back()->set_scene(high_->buffers());
    tracers_.push_back(std::make_unique<ClTracer>(test::cl_context_or_skip(), true, "trace.cl",
                                                  std::vector<std::string>{}, Layout::wide, Packets::on));
    tracers_.back()->set_scene(world.buffers());
    for (Layout l : {Layout::wide, Layout::binary, Layout::compressed}) {  // the walks GPUs get
      tracers_.push_back(std::make_unique<ClTracer>(test::cl_context_or_skip(), true, "trace.cl",
                                                    std::vector<std::string>{"RT_GPU"}, l));
      tracers_.back()->set_scene(world.buffers());
    }
  }
  Tracer& operator[](size_t i) { return *tracers_[i]; }
  static std::string label(size_t i) {
    const char* names[count] = {"host", "opencl", "host wide", "opencl wide", "host compressed", "opencl compressed",
                                "host wide, high build", "opencl wide, high build", "host wide packets",
                                "host wide packets, high build", "opencl wide packets",
                                "opencl wide GPU walk", "opencl binary GPU walk", "opencl compressed GPU walk"};
    return names[i];
  }

 private:
  std::vector<std::unique_ptr<Tracer>> tracers_;
  std::unique_ptr<World> high_;
};

/// "o=(x,y,z) d=(x,y,z) [tmin,tmax]" with every digit of each float (and the sign of zeros).
std::string ray_text(const RtRay& r) {
  std::ostringstream s;
  s.precision(9);
  s << "o=(" << r.o_x << "," << r.o_y << "," << r.o_z << ") d=(" << r.d_x << "," << r.d_y << "," << r.d_z
    << ") [" << r.tmin << "," << r.tmax << "]";
  return s.str();
}

/// "t=... inst ... prim ..." of a closest hit.
std::string hit_text(const RtHit& h) {
  std::ostringstream s;
  s.precision(9);
  s << "t=" << h.t << " inst " << h.instance_id << " prim " << h.prim_id;
  return s.str();
}

/// Ray from o along d over [tmin, tmax].
RtRay make_ray(const Vec3& o, const Vec3& d, float tmin = 0.0f, float tmax = INFINITY) {
  return RtRay{o.x, o.y, o.z, tmin, d.x, d.y, d.z, tmax};
}

/// A scene of the given meshes and (mesh, world_from_object) instances.
SceneDesc make_scene(std::vector<Mesh> meshes, const std::vector<std::pair<uint32_t, Mat4>>& instances,
                 const std::string& path) {
  SceneDesc s;
  s.path = path;
  s.meshes = std::move(meshes);
  s.frame_patterns.assign(s.meshes.size(), "");
  for (const auto& [mesh, m] : instances) {
    Instance inst;
    inst.mesh = mesh;
    inst.world_from_object = m;
    s.instances.push_back(inst);
  }
  return s;
}

/// One mesh, one identity instance: the world takes the single-BLAS path.
SceneDesc single_scene(Mesh mesh, const std::string& path) {
  std::vector<Mesh> meshes;
  meshes.push_back(std::move(mesh));
  return make_scene(std::move(meshes), {{0, Mat4{}}}, path);
}

/// The mesh with its positions moved by m (in double, then rounded to float).
Mesh baked(Mesh mesh, const Mat4& m) {
  for (Vec3& p : mesh.positions) p = Vec3(m.point(Vec3d{p}));
  return mesh;
}

/// Uniformly distributed unit vector.
Vec3d random_unit(std::mt19937& rng) {
  test::Normal<double> g;
  for (;;) {
    Vec3d v{g(rng), g(rng), g(rng)};
    double l = length(v);
    if (l > 1e-6) return v / l;
  }
}

/// World-space corners of triangle prim of instance i, in double.
std::array<Vec3d, 3> world_triangle(const World& world, uint32_t instance, uint32_t prim) {
  const Mesh& m = world.scene().meshes[world.scene().instances[instance].mesh];
  const Mat4& wfo = world.world_from_object(instance);
  return {wfo.point(Vec3d{m.vertex(prim, 0)}), wfo.point(Vec3d{m.vertex(prim, 1)}),
          wfo.point(Vec3d{m.vertex(prim, 2)})};
}

/// Both runners' closest hits against the double-precision brute-force oracle: ok() for each
/// (ties on edges allowed). Returns the largest relative t error over the runners.
double check_with_oracle(const test::Oracle& oracle, Runners& runners, const std::vector<RtRay>& rays,
                         const std::string& what) {
  double max_rel = 0;
  const std::vector<test::OracleHit> expected = test::oracle_hits(oracle, rays);
  for (size_t k = 0; k < Runners::count; ++k) {
    std::vector<RtHit> hits;
    runners[k].closest(rays, hits);
    test::Comparison c = test::compare_with_oracle(oracle, rays, hits, expected);
    max_rel = std::max(max_rel, c.max_rel_t_error);
    MESSAGE(what << ", " << Runners::label(k) << ": " << c.summary());
    CHECK_MESSAGE(c.ok(), what << ", " << Runners::label(k) << ": " << c.summary());
  }
  return max_rel;
}

/// Every ray must hit: counts, per runner, rays whose closest hit is a miss and rays that
/// the any-hit query calls unoccluded, and names the first of each. Prints the figures when
/// `report`; adds each runner's leaks (closest + any hit) to leaks[runner] when given.
void require_all_hit(Runners& runners, const std::vector<RtRay>& rays, const std::string& what,
                     bool report = true, size_t* leak_sums = nullptr) {
  for (size_t k = 0; k < Runners::count; ++k) {
    std::vector<RtHit> hits;
    std::vector<uint8_t> occ;
    runners[k].closest(rays, hits);
    runners[k].occluded(rays, occ);
    size_t leaks = 0, occ_leaks = 0;
    std::string first, first_occ;
    for (size_t i = 0; i < rays.size(); ++i) {
      if (hits[i].instance_id == RT_INVALID && leaks++ == 0)
        first = "ray " + std::to_string(i) + " " + ray_text(rays[i]);
      if (!occ[i] && occ_leaks++ == 0) first_occ = "ray " + std::to_string(i) + " " + ray_text(rays[i]);
    }
    if (leak_sums) leak_sums[k] += leaks + occ_leaks;
    if (report)
      MESSAGE(what << ", " << Runners::label(k) << ": " << rays.size() << " rays, " << leaks
                   << " leaks (closest), " << occ_leaks << " leaks (any hit)");
    CHECK_MESSAGE(leaks == 0, what << ", " << Runners::label(k) << ": " << leaks << " of " << rays.size()
                                   << " rays miss; first: " << first);
    CHECK_MESSAGE(occ_leaks == 0, what << ", " << Runners::label(k) << ": " << occ_leaks << " of "
                                       << rays.size() << " rays unoccluded; first: " << first_occ);
  }
}

/// Rays from random points of the ball of radius max_radius around center, in random
/// directions of random length (0.05 to 3); seeded.
std::vector<RtRay> rays_from_inside(Vec3d center, double max_radius, size_t n, uint32_t seed) {
  std::mt19937 rng(seed);
  test::Uniform<double> uni(0, 1);
  std::vector<RtRay> rays;
  rays.reserve(n);
  for (size_t i = 0; i < n; ++i) {
    Vec3d p = center + random_unit(rng) * (max_radius * std::cbrt(uni(rng)));
    rays.push_back(make_ray(Vec3(p), Vec3(random_unit(rng) * (0.05 + 3 * uni(rng)))));
  }
  return rays;
}

/// Random rays through a box: from a point of the box grown by half its size towards a
/// point inside it; every fourth ray bounded (tmax 0.5 to 1.5); seeded.
std::vector<RtRay> box_rays(const Aabb& b, size_t n, uint32_t seed) {
  std::mt19937 rng(seed);
  test::Uniform<double> uni(0, 1);
  Vec3d lo{b.min}, ext{b.extent()};
  auto at = [&](double grow) {
    return Vec3d{lo.x + ext.x * (uni(rng) * (1 + 2 * grow) - grow),
                 lo.y + ext.y * (uni(rng) * (1 + 2 * grow) - grow),
                 lo.z + ext.z * (uni(rng) * (1 + 2 * grow) - grow)};
  };
  std::vector<RtRay> rays;
  rays.reserve(n);
  for (size_t i = 0; i < n; ++i) {
    Vec3d o = at(0.5), p = at(0);
    float tmax = i % 4 == 3 ? float(0.5 + uni(rng)) : INFINITY;
    rays.push_back(make_ray(Vec3(o), Vec3((p - o) * (0.5 + uni(rng))), 0.0f, tmax));
  }
  return rays;
}

}  // namespace

TEST_CASE("watertight: rays from inside a closed 200x200 sphere far from the origin never leak" * doctest::test_suite("opencl")) {
  const Vec3d center{148376, 1234, -223423};
  std::vector<RtRay> rays = rays_from_inside(center, 1.9, 150000, 11);
  {
    World world(single_scene(test::uv_sphere(center, 2, 200, 200), "sphere-far"));
    CHECK(world.buffers().single);
    Runners runners(world);
    require_all_hit(runners, rays, "sphere vertices at the far position (single BLAS)");
  }
  {
    std::vector<Mesh> meshes{test::uv_sphere({0, 0, 0}, 2, 200, 200)};
    World world(make_scene(std::move(meshes), {{0, Mat4::translate(center)}}, "sphere-instance"));
    CHECK(!world.buffers().single);
    Runners runners(world);
    require_all_hit(runners, rays, "sphere at the origin, instance translated there (TLAS)");
  }
}

namespace {

/// Rays aimed exactly at point p of a fan (as exactly as float allows), each crossing the
/// surface: its direction makes an angle of more than about 1 degree with the plane of every
/// fan triangle, downwards (normals are oriented up), so that at the raised centre of a
/// cone or along a crease no ray merely touches the surface. A vertical ray down through p
/// (x and z exact, so it passes through p exactly) where it qualifies, and `tilted` rays
/// aimed at p from 2 fan radii away in float.
void aim_at(const Vec3& p, const std::vector<Vec3d>& normals, const Vec3d& up, float radius, int tilted,
            std::mt19937& rng, std::vector<RtRay>& rays) {
  test::Uniform<double> uni(0, 1);
  auto crosses = [&](const Vec3d& d) {
    for (const Vec3d& n : normals)
      if (!(dot(d, n) < -0.02)) return false;
    return true;
  };
  if (crosses({0, -1, 0})) rays.push_back(make_ray({p.x, p.y + 3 * radius, p.z}, {0.0f, -1.0f, 0.0f}));
  for (int j = 0; j < tilted;) {
    double c = 0.1 + 0.9 * uni(rng);
    Vec3d side = normalize(cross(up, random_unit(rng)));
    Vec3d d = -(up * c + side * std::sqrt(1 - c * c));
    if (!crosses(d)) continue;
    rays.push_back(make_ray(p - Vec3(d) * (2 * radius), Vec3(d)));
    ++j;
  }
}

}  // namespace

TEST_CASE("watertight: rays at the shared centre vertex and along the shared edges of triangle fans" * doctest::test_suite("opencl")) {
  std::mt19937 rng(5);
  test::Uniform<float> uni(0.02f, 0.9f);
  const Mat4 tilt = Mat4::rotate({1, 2, 3}, 37);
  struct Placement {
    const char* what;
    Mat4 m;
    bool instance;  // placed by an instance transform rather than baked into the vertices
    float radius;   // of the fan, so that float rounding of its vertices stays well below its size
  };
  const Placement placements[] = {
      {"at the origin", Mat4{}, false, 1},
      {"rotated at (1000.3 -20.7 517.9)", Mat4::translate({1000.3, -20.7, 517.9}) * tilt, false, 1},
      {"rotated at (1000.3 -20.7 517.9) as an instance", Mat4::translate({1000.3, -20.7, 517.9}) * tilt, true,
       1},
      {"radius 64 at (148376 1234 -223423)",
       Mat4::translate({148376, 1234, -223423}) * Mat4::scale({64, 64, 64}), false, 64},
  };
  size_t total = 0, leaks[Runners::count] = {};
  for (int segments : {3, 5, 16, 64, 257})
    for (double apex : {0.0, 0.4})
      for (const Placement& pl : placements) {
        Mesh fan = test::fan(segments, apex);
        World world(pl.instance ? make_scene({fan}, {{0, pl.m}}, "fan")
                                : single_scene(baked(fan, pl.m), "fan"));
        // World-space vertices as the rays see them: the baked mesh's floats, or the
        // instance's double transform rounded to float.
        auto vertex = [&](size_t i) {
          return pl.instance ? Vec3(pl.m.point(Vec3d{fan.positions[i]}))
                             : world.scene().meshes[0].positions[i];
        };
        Vec3d up = normalize(pl.m.vector({0, 1, 0}));
        std::vector<Vec3d> normals;
        for (int i = 0; i < segments; ++i) {
          Vec3d a{vertex(0)}, b{vertex(size_t(1 + i))}, c{vertex(size_t(1 + (i + 1) % segments))};
          Vec3d n = normalize(cross(b - a, c - a));
          normals.push_back(dot(n, up) < 0 ? -n : n);
        }
        std::vector<RtRay> rays;
        Vec3 c = vertex(0);
        aim_at(c, normals, up, pl.radius, 63, rng, rays);
        for (int i = 0; i < segments; ++i) {
          Vec3 r = vertex(size_t(1 + i));
          for (int j = 0; j < 12; ++j) aim_at(c + (r - c) * uni(rng), normals, up, pl.radius, 3, rng, rays);
        }
        total += rays.size();
        Runners runners(world);
        std::ostringstream what;
        what << segments << "-triangle fan, apex " << apex << ", " << pl.what;
        require_all_hit(runners, rays, what.str(), false, leaks);
      }
  for (size_t k = 0; k < Runners::count; ++k)
    MESSAGE("40 fans (3 to 257 triangles, flat and raised, 4 placements), "
            << Runners::label(k) << ": " << total << " rays, " << leaks[k] << " leaks");
}

namespace {

/// Outcome of the self-intersection experiment on one world and runner.
struct SelfHits {
  size_t primary = 0, hits = 0, leaving = 0, shadow = 0;
  size_t offset_leaving = 0, offset_shadow = 0;  ///< own-triangle hits with the offset origin
  size_t bare_leaving = 0, bare_shadow = 0;      ///< own-triangle hits from the hit point itself
  std::string first_offset_failure;
  /// Adds another experiment's counts (not its first failure).
  SelfHits& operator+=(const SelfHits& o) {
    primary += o.primary, hits += o.hits, leaving += o.leaving, shadow += o.shadow;
    offset_leaving += o.offset_leaving, offset_shadow += o.offset_shadow;
    bare_leaving += o.bare_leaving, bare_shadow += o.bare_shadow;
    return *this;
  }
};

/// From hits on the world's triangles (surface_point, as the renderer computes it), rays
/// leave in the hemisphere of the geometric normal (uniform, near the normal, grazing) and
/// towards a point light on that side: with the Waechter-Binder offset origin and from the
/// hit point itself, tmin = 0. A hit on the triangle the ray leaves is a false hit.
SelfHits self_hits(const World& world, Tracer& tracer, const std::vector<RtRay>& primary, double scale,
                   uint32_t seed) {
  std::mt19937 rng(seed);
  test::Uniform<double> uni(0, 1);
  SelfHits r;
  r.primary = primary.size();
  std::vector<RtHit> hits;
  tracer.closest(primary, hits);
  std::vector<RtRay> rays[4];  // leaving with offset, leaving bare, shadow with offset, shadow bare
  std::vector<RtHit> own[2];   // the hit each leaving / shadow ray starts from
  for (size_t i = 0; i < primary.size(); ++i) {
    if (hits[i].instance_id == RT_INVALID) continue;
    r.hits++;
    SurfacePoint sp = surface_point(world, primary[i], hits[i]);
    const Vec3d& n = sp.n_geo;
    Vec3d d;
    switch (i % 3) {
      case 0:
        d = random_unit(rng);
        if (dot(d, n) < 0) d = -d;
        break;
      case 1:
        d = normalize(n + random_unit(rng) * 0.3);
        break;
      default: {
        double c = 1e-3 + 2e-2 * uni(rng);
        d = normalize(cross(n, random_unit(rng))) * std::sqrt(1 - c * c) + n * c;
      }
    }
    rays[0].push_back(make_ray(offset_point(sp.p, n), Vec3(d)));
    rays[1].push_back(make_ray(sp.p, Vec3(d)));
    own[0].push_back(hits[i]);
    // The light at a few triangle sizes, but never closer than the offset origin moves near
    // the world origin (RT_OFFSET_FLOAT_SCALE = 1/65536), which would put it behind that origin.
    Light light;
    light.position =
        Vec3d{sp.p} + (n * (1.2 + 2 * uni(rng)) + random_unit(rng) * uni(rng)) * (2 * std::max(scale, 1e-3));
    RtRay sr;
    double ndl, dist2;
    if (!shadow_ray(sp, light, sr, ndl, dist2)) continue;
    rays[2].push_back(sr);
    rays[3].push_back(make_ray(sp.p, Vec3(light.position - Vec3d{sp.p}), 0.0f, 1.0f - 1e-4f));
    own[1].push_back(hits[i]);
  }
  r.leaving = rays[0].size();
  r.shadow = rays[2].size();
  size_t* counts[4] = {&r.offset_leaving, &r.bare_leaving, &r.offset_shadow, &r.bare_shadow};
  for (int b = 0; b < 4; ++b) {
    tracer.closest(rays[b], hits);
    for (size_t i = 0; i < rays[b].size(); ++i) {
      const RtHit& from = own[b / 2][i];
      if (hits[i].instance_id != from.instance_id || hits[i].prim_id != from.prim_id) continue;
      ++*counts[b];
      if (b % 2 == 0 && r.first_offset_failure.empty())
        r.first_offset_failure = std::string(b == 0 ? "leaving" : "shadow") + " ray " + ray_text(rays[b][i]) +
                                 " from " + hit_text(from) + " hits it again at " + hit_text(hits[i]);
    }
  }
  return r;
}

/// 16 random triangles of size about `scale` around offsets of about 2 `scale` (or around
/// the origin, for an instance to move there); none is thin.
Mesh random_triangles(double scale, bool centred, std::mt19937& rng) {
  test::Uniform<double> uni(0, 1);
  Mesh m;
  m.name = "triangles";
  while (m.triangle_count() < 16) {
    auto sign = [&] { return uni(rng) < 0.5 ? -1.0 : 1.0; };
    Vec3d c = centred ? Vec3d{uni(rng) - 0.5, uni(rng) - 0.5, uni(rng) - 0.5} * (2 * scale)
                      : Vec3d{sign() * (1 + 2 * uni(rng)), sign() * (1 + 2 * uni(rng)),
                              sign() * (1 + 2 * uni(rng))} *
                            scale;
    Vec3d a = c + random_unit(rng) * (0.6 * scale), b = c + random_unit(rng) * (0.6 * scale),
          d = c + random_unit(rng) * (0.6 * scale);
    if (length(cross(b - a, d - a)) < 0.1 * scale * scale) continue;
    uint32_t base = uint32_t(m.positions.size());
    for (const Vec3d& p : {a, b, d}) m.positions.push_back(Vec3(p));
    m.indices.insert(m.indices.end(), {base, base + 1, base + 2});
  }
  return m;
}

/// 64 rays at random interior points of every triangle, from about 3 `scale` away.
std::vector<RtRay> primary_rays(const World& world, double scale, std::mt19937& rng) {
  test::Uniform<double> uni(0, 1);
  std::vector<RtRay> rays;
  for (uint32_t inst = 0; inst < world.scene().instances.size(); ++inst)
    for (uint32_t p = 0; p < world.scene().meshes[world.scene().instances[inst].mesh].triangle_count(); ++p) {
      std::array<Vec3d, 3> t = world_triangle(world, inst, p);
      for (int j = 0; j < 64; ++j) {
        double u = uni(rng), v = uni(rng);
        if (u + v > 1) u = 1 - u, v = 1 - v;
        u = 1.0 / 3 + (u - 1.0 / 3) * 0.9, v = 1.0 / 3 + (v - 1.0 / 3) * 0.9;  // off the edges
        Vec3d q = t[0] * (1 - u - v) + t[1] * u + t[2] * v;
        Vec3d o = q + random_unit(rng) * (3 * scale);
        rays.push_back(make_ray(Vec3(o), Vec3(q - o)));
      }
    }
  return rays;
}

}  // namespace

TEST_CASE(
    "self-intersection: rays leaving triangles of size 1e-8 to 1e8 do not hit them again from the offset "
    "origin" * doctest::test_suite("opencl")) {
  for (bool instanced : {false, true}) {
    SelfHits total[Runners::count];
    std::string bare_by_k[Runners::count];
    for (int k = -8; k <= 8; ++k) {
      double scale = std::pow(10.0, k);
      std::mt19937 rng(uint32_t(1000 + k));
      test::Uniform<double> uni(0, 1);
      SceneDesc scene;
      if (instanced) {
        Vec3d offset{(1 + uni(rng)) * scale, -(1 + uni(rng)) * scale, (1 + 2 * uni(rng)) * scale};
        std::vector<Mesh> meshes{random_triangles(scale, true, rng)};
        scene = make_scene(std::move(meshes),
                           {{0, Mat4::translate(offset) * Mat4::rotate(random_unit(rng), 360 * uni(rng))}},
                           "triangles");
      } else {
        scene = single_scene(random_triangles(scale, false, rng), "triangles");
      }
      World world(scene);
      std::vector<RtRay> primary = primary_rays(world, scale, rng);
      Runners runners(world);
      for (size_t t = 0; t < Runners::count; ++t) {
        SelfHits s = self_hits(world, runners[t], primary, scale, uint32_t(77 + k));
        CHECK_MESSAGE((s.hits > s.primary / 2 && s.shadow > s.hits / 2),
                      "scale 1e" << k << ": only " << s.hits << " of " << s.primary << " primary rays hit, "
                                 << s.shadow << " shadow rays");
        CHECK_MESSAGE(s.offset_leaving + s.offset_shadow == 0,
                      std::string(instanced ? "instanced" : "plain")
                          << " scale 1e" << k << ", " << Runners::label(t) << ": " << s.offset_leaving
                          << " leaving and " << s.offset_shadow
                          << " shadow rays hit their own triangle; first: " << s.first_offset_failure);
        char buf[96];
        std::snprintf(buf, sizeof buf, "%s1e%d %.1f%%/%.1f%%", k == -8 ? "" : ", ", k,
                      100.0 * s.bare_leaving / std::max<size_t>(1, s.leaving),
                      100.0 * s.bare_shadow / std::max<size_t>(1, s.shadow));
        bare_by_k[t] += buf;
        total[t] += s;
      }
    }
    for (size_t t = 0; t < Runners::count; ++t) {
      const SelfHits& a = total[t];
      MESSAGE(
          std::string(instanced ? "instanced triangles" : "plain triangles")
          << ", " << Runners::label(t) << ", scales 1e-8..1e8: " << a.primary << " primary rays, " << a.hits
          << " hits; " << a.leaving << " leaving rays, " << a.shadow << " shadow rays. Offset origin: "
          << a.offset_leaving << " + " << a.offset_shadow << " false hits (rate "
          << double(a.offset_leaving + a.offset_shadow) / double(std::max<size_t>(1, a.leaving + a.shadow))
          << "). No offset: " << a.bare_leaving << " leaving ("
          << 100.0 * a.bare_leaving / std::max<size_t>(1, a.leaving) << "%), " << a.bare_shadow << " shadow ("
          << 100.0 * a.bare_shadow / std::max<size_t>(1, a.shadow)
          << "%) false hits; by scale (leaving/shadow): " << bare_by_k[t]);
    }
  }
}

namespace {

/// Zero with a random sign.
float signed_zero(std::mt19937& rng) { return rng() & 1 ? 0.0f : -0.0f; }

/// Rays whose origin lies exactly on a face of a BLAS node (world = object space: identity
/// instances), at random points of the face, on its edges and at its corners: random
/// directions, directions in the face's plane (that component +-0) and along its normal
/// (the other components +-0). Such an origin may lie on a triangle (a flat box's face is
/// its triangle's plane), where a hit at t = 0 is the ill-conditioned self-intersection of
/// the self-intersection case; tmin, a little above 0, leaves it out.
std::vector<RtRay> node_face_rays(const BigVector<RtNode>& nodes, size_t n, float tmin, std::mt19937& rng) {
  test::Uniform<float> uni(0.0f, 1.0f);
  std::vector<RtRay> rays;
  for (size_t i = 0; i < n; ++i) {
    Aabb b = node_box(nodes[rng() % nodes.size()]);
    int axis = int(rng() % 3);
    Vec3 o;
    for (int k = 0; k < 3; ++k) {
      unsigned where = rng() % 3;
      o[k] = where == 0 ? b.min[k] : where == 1 ? b.max[k] : b.min[k] + uni(rng) * (b.max[k] - b.min[k]);
    }
    o[axis] = rng() & 1 ? b.max[axis] : b.min[axis];
    Vec3 d;
    switch (i % 3) {
      case 0:
        d = Vec3(random_unit(rng));
        break;
      case 1: {
        int along = (axis + 1 + int(rng() % 2)) % 3, third = 3 - axis - along;
        d[axis] = signed_zero(rng);
        d[along] = rng() & 1 ? 1.0f : -1.0f;
        d[third] = rng() & 1 ? signed_zero(rng) : uni(rng) - 0.5f;
        break;
      }
      default:
        d = {signed_zero(rng), signed_zero(rng), signed_zero(rng)};
        d[axis] = rng() & 1 ? 1.0f : -1.0f;
    }
    rays.push_back(make_ray(o, d, tmin));
  }
  return rays;
}

/// Rays at the flat grid height_grid(n, 0) (plane y = 0, vertices (i/n, 0, j/n)): in its
/// plane (y and d.y +-0), and crossing it exactly at vertices, on the quads' edges and
/// diagonals (as exactly as float allows), vertically (d.x, d.z +-0) and tilted.
std::vector<RtRay> flat_grid_rays(int n, size_t count, std::mt19937& rng) {
  test::Uniform<float> uni(0.0f, 1.0f);
  std::vector<RtRay> rays;
  for (size_t i = 0; i < count; ++i) {
    int x = int(rng() % uint32_t(n + 1)), z = int(rng() % uint32_t(n + 1));
    float fx = float(x) / float(n), fz = float(z) / float(n), s = uni(rng) / float(n);
    Vec3 p;
    switch (i % 5) {
      case 0: {  // in the plane
        Vec3 o{uni(rng) * 2 - 0.5f, signed_zero(rng), uni(rng) * 2 - 0.5f};
        Vec3 d{signed_zero(rng), signed_zero(rng), signed_zero(rng)};
        unsigned kind = rng() % 3;
        if (kind != 1) d.x = rng() & 1 ? 1.0f : -1.0f;
        if (kind != 0) d.z = rng() & 1 ? 1.0f : -1.0f;
        if (kind == 2) d.x *= uni(rng), d.z *= uni(rng);
        rays.push_back(make_ray(o, d));
        continue;
      }
      case 1:
        p = {fx, 0.0f, fz};
        break;
      case 2:
        p = rng() & 1 ? Vec3{fx, 0.0f, std::min(1.0f, fz + s)} : Vec3{std::min(1.0f, fx + s), 0.0f, fz};
        break;
      default:
        p = {std::min(1.0f, fx + s), 0.0f, std::min(1.0f, fz + s)};
    }
    float side = rng() & 1 ? 1.0f : -1.0f;
    if (rng() & 1) {
      rays.push_back(make_ray({p.x, side, p.z}, {signed_zero(rng), -side, signed_zero(rng)}));
    } else {
      Vec3d dd = random_unit(rng);
      dd.y = -side * (0.1 + std::fabs(dd.y));
      Vec3 d = Vec3(dd);
      rays.push_back(make_ray(p - d * 2.0f, d));
    }
  }
  return rays;
}

/// Rays in the plane x - y = 4 of the diagonal quad (4,0,-1) (5,1,-1) (5,1,1) (4,0,1), exactly:
/// origins (4 + t, t, z) with dyadic t and directions (a, a, dz).
std::vector<RtRay> diagonal_plane_rays(size_t count, std::mt19937& rng) {
  test::Uniform<float> uni(-1.5f, 1.5f);
  std::vector<RtRay> rays;
  for (size_t i = 0; i < count; ++i) {
    float t = float(int(rng() % 193) - 32) / 64.0f, a = uni(rng);
    if (a == 0) a = 1;
    rays.push_back(make_ray({4 + t, t, uni(rng)}, {a, a, i % 2 ? uni(rng) : signed_zero(rng)}));
  }
  return rays;
}

/// Rays exactly in the planes of a mesh's triangles: from vertex a along the edge to b, and
/// from a across the triangle towards the middle of its edge bc, kept only where float
/// forms the direction exactly (b - a and (b - a) + (c - a) / 2 without rounding). tmin
/// leaves out the contacts at a itself, where the ray starts.
std::vector<RtRay> triangle_plane_rays(const Mesh& mesh, size_t count, std::mt19937& rng) {
  std::vector<RtRay> rays;
  for (size_t tries = 0; rays.size() < count && tries < 100 * count; ++tries) {
    size_t t = rng() % mesh.triangle_count();
    Vec3 a = mesh.vertex(t, 0), b = mesh.vertex(t, 1), c = mesh.vertex(t, 2);
    bool edge = rays.size() % 2 == 0;
    Vec3 d = edge ? b - a : (b - a) + (c - a) * 0.5f;
    Vec3d exact = edge ? Vec3d{b} - Vec3d{a} : (Vec3d{b} - Vec3d{a}) + (Vec3d{c} - Vec3d{a}) * 0.5;
    if (Vec3d{d}.x == exact.x && Vec3d{d}.y == exact.y && Vec3d{d}.z == exact.z)
      rays.push_back(make_ray(a, d, 1e-3f));
  }
  return rays;
}

/// Rays with axis-aligned directions whose other components are +-0, from outside a box
/// and from inside it; every other one starts on a coordinate plane of a mesh vertex.
std::vector<RtRay> axis_rays(const Aabb& b, const Mesh& mesh, size_t count, std::mt19937& rng) {
  test::Uniform<float> uni(-0.1f, 1.1f);
  std::vector<RtRay> rays;
  Vec3 ext = b.extent();
  for (size_t i = 0; i < count; ++i) {
    int axis = int(rng() % 3);
    float s = rng() & 1 ? 1.0f : -1.0f;
    Vec3 o{b.min.x + uni(rng) * ext.x, b.min.y + uni(rng) * ext.y, b.min.z + uni(rng) * ext.z};
    if (i % 4 < 2) o[axis] = s > 0 ? b.min[axis] - 0.5f * ext[axis] : b.max[axis] + 0.5f * ext[axis];
    if (i % 2) {
      Vec3 v = mesh.positions[rng() % mesh.positions.size()];
      for (int k = 0; k < 3; ++k)
        if (k != axis) o[k] = v[k];
    }
    Vec3 d{signed_zero(rng), signed_zero(rng), signed_zero(rng)};
    d[axis] = s;
    rays.push_back(make_ray(o, d));
  }
  return rays;
}

/// The same rays with the sign of every zero direction component flipped: +0 and -0
/// describe the same ray.
std::vector<RtRay> flip_zero_signs(const std::vector<RtRay>& rays) {
  std::vector<RtRay> out = rays;
  for (RtRay& r : out)
    for (float* c : {&r.d_x, &r.d_y, &r.d_z})
      if (*c == 0) *c = -*c;
  return out;
}

/// The world of the axis-aligned cases: a closed box mesh, a sphere, a flat grid at y = 0
/// and a quad in the plane x - y = 4, all by identity instances (node faces are world faces).
World axis_world() {
  std::vector<Mesh> meshes{
      test::box_mesh({-1, -1, -1}, {1, 1, 1}, 8), test::uv_sphere({3, 0.5, 0}, 1, 24, 12),
      baked(test::height_grid(16, [](double, double) { return 0.0; }), Mat4::translate({-3.5, 0, -0.5})),
      Mesh{}};
  Mesh& quad = meshes[3];
  quad.name = "diagonal";
  quad.positions = {{4, 0, -1}, {5, 1, -1}, {5, 1, 1}, {4, 0, 1}};
  quad.indices = {0, 1, 2, 0, 2, 3};
  return World(make_scene(std::move(meshes), {{0, Mat4{}}, {1, Mat4{}}, {2, Mat4{}}, {3, Mat4{}}}, "axis"));
}

/// All the axis-aligned and in-plane rays of the axis world.
std::vector<RtRay> axis_world_rays(const World& world, std::mt19937& rng) {
  std::vector<RtRay> rays = axis_rays(world.scene().world_bounds(), world.scene().meshes[0], 8000, rng);
  for (size_t m = 0; m < world.blases().size(); ++m) {
    std::vector<RtRay> r = node_face_rays(world.blases()[m].nodes(), 4000, 1e-4f, rng);
    rays.insert(rays.end(), r.begin(), r.end());
  }
  std::vector<RtRay> grid = flat_grid_rays(16, 4000, rng);
  for (RtRay& r : grid) r.o_x -= 3.5f, r.o_z -= 0.5f;  // as the grid was moved (exact for vertical rays)
  std::vector<RtRay> diag = diagonal_plane_rays(2000, rng),
                     tri = triangle_plane_rays(world.scene().meshes[1], 2000, rng);
  for (const std::vector<RtRay>* v : {&grid, &diag, &tri}) rays.insert(rays.end(), v->begin(), v->end());
  return rays;
}

}  // namespace

TEST_CASE("axis-aligned rays: origins on node faces and flat boxes and in-plane rays agree with the oracle" * doctest::test_suite("opencl")) {
  std::mt19937 rng(21);
  {
    World world(single_scene(test::height_grid(32, [](double, double) { return 0.0; }), "flat-grid"));
    CHECK(world.buffers().single);
    const RtNode& root = world.blases()[0].nodes()[0];
    CHECK_MESSAGE((root.min_y == 0 && root.max_y == 0), "the flat grid's root box is not flat");
    std::vector<RtRay> rays = flat_grid_rays(32, 20000, rng);
    std::vector<RtRay> faces = node_face_rays(world.blases()[0].nodes(), 8000, 1e-4f, rng);
    rays.insert(rays.end(), faces.begin(), faces.end());
    test::Oracle oracle(world);
    Runners runners(world);
    check_with_oracle(oracle, runners, rays, "flat grid at y = 0 (single BLAS, zero-thickness boxes)");
  }
  World world = axis_world();
  std::vector<RtRay> rays = axis_world_rays(world, rng);
  test::Oracle oracle(world);
  Runners runners(world);
  check_with_oracle(oracle, runners, rays, "box, sphere, flat grid and diagonal quad (TLAS)");
}

TEST_CASE(
    "axis-aligned rays: -0 and +0 direction components give the same answers and nothing leaks along node "
    "faces" * doctest::test_suite("opencl")) {
  std::mt19937 rng(22);
  World world = axis_world();
  Runners runners(world);
  std::vector<RtRay> rays = axis_world_rays(world, rng), flipped;
  rays.erase(std::remove_if(rays.begin(), rays.end(),
                            [](const RtRay& r) { return r.d_x != 0 && r.d_y != 0 && r.d_z != 0; }),
             rays.end());
  flipped = flip_zero_signs(rays);
  for (size_t k = 0; k < Runners::count; ++k) {
    std::vector<RtHit> a, b;
    std::vector<uint8_t> oa, ob;
    runners[k].closest(rays, a);
    runners[k].closest(flipped, b);
    runners[k].occluded(rays, oa);
    runners[k].occluded(flipped, ob);
    size_t differ = 0, occ_differ = 0;
    std::string first;
    for (size_t i = 0; i < rays.size(); ++i) {
      bool same = a[i].instance_id == b[i].instance_id && a[i].prim_id == b[i].prim_id &&
                  std::memcmp(&a[i].t, &b[i].t, 12) == 0;
      occ_differ += oa[i] != ob[i];
      if (!same && differ++ == 0)
        first = "ray " + std::to_string(i) + " " + ray_text(rays[i]) + ": " + hit_text(a[i]) +
                "; with zero signs flipped " + ray_text(flipped[i]) + ": " + hit_text(b[i]);
    }
    MESSAGE("zero-sign twins, " << Runners::label(k) << ": " << rays.size()
                                << " rays with a zero direction component, " << differ << " closest hits and "
                                << occ_differ << " occlusion answers differ");
    CHECK_MESSAGE(
        differ == 0, Runners::label(k)
                         << ": " << differ << " of " << rays.size()
                         << " rays change their closest hit with the sign of a zero; first: " << first);
    CHECK_MESSAGE(occ_differ == 0, Runners::label(k) << ": " << occ_differ << " occlusion answers differ");
  }
  // Rays from inside the closed box mesh, lying in the planes of its BLAS node faces that cut
  // through it, axis-aligned with +-0 elsewhere: a closed surface lets none of them out.
  World box(single_scene(test::box_mesh({-1, -1, -1}, {1, 1, 1}, 8), "box"));
  std::vector<std::pair<int, float>> planes;
  for (const RtNode& n : box.blases()[0].nodes()) {
    Aabb b = node_box(n);
    for (int axis = 0; axis < 3; ++axis)
      for (float v : {b.min[axis], b.max[axis]})
        if (v > -1 && v < 1 &&
            std::find(planes.begin(), planes.end(), std::make_pair(axis, v)) == planes.end())
          planes.emplace_back(axis, v);
  }
  test::Uniform<float> uni(-0.9f, 0.9f);
  std::vector<RtRay> inside;
  for (const auto& [axis, v] : planes)
    for (int j = 0; j < 32; ++j) {
      Vec3 o{uni(rng), uni(rng), uni(rng)};
      o[axis] = v;
      Vec3 d{signed_zero(rng), signed_zero(rng), signed_zero(rng)};
      d[(axis + 1 + j % 2) % 3] = j % 4 < 2 ? 1.0f : -1.0f;
      d[axis] = j % 8 < 4 ? 0.0f : -0.0f;
      inside.push_back(make_ray(o, d));
    }
  Runners box_runners(box);
  require_all_hit(box_runners, inside,
                  "box mesh, rays from inside in " + std::to_string(planes.size()) + " node-face planes");
}

namespace {

/// One way of spoiling a ray, by name.
struct Spoiler {
  const char* what;
  void (*apply)(RtRay&);
};

const Spoiler kSpoilers[] = {
    {"NaN origin", [](RtRay& r) { r.o_x = NAN; }},
    {"+inf origin", [](RtRay& r) { r.o_y = INFINITY; }},
    {"-inf origin", [](RtRay& r) { r.o_z = -INFINITY; }},
    {"NaN direction", [](RtRay& r) { r.d_x = NAN; }},
    {"+inf direction", [](RtRay& r) { r.d_y = INFINITY; }},
    {"-inf direction", [](RtRay& r) { r.d_z = -INFINITY; }},
    {"zero direction", [](RtRay& r) { r.d_x = r.d_y = r.d_z = 0.0f; }},
    {"-0 direction", [](RtRay& r) { r.d_x = r.d_y = r.d_z = -0.0f; }},
    {"NaN tmin", [](RtRay& r) { r.tmin = NAN; }},
    {"NaN tmax", [](RtRay& r) { r.tmax = NAN; }},
    {"+inf tmin", [](RtRay& r) { r.tmin = INFINITY; }},
    {"-inf tmax", [](RtRay& r) { r.tmax = -INFINITY; }},
    {"tmin > tmax", [](RtRay& r) { r.tmin = 2.0f, r.tmax = 1.0f; }},
    {"tmin = tmax = +inf", [](RtRay& r) { r.tmin = r.tmax = INFINITY; }},
    {"everything NaN",
     [](RtRay& r) { r.o_x = r.o_y = r.o_z = r.d_x = r.d_y = r.d_z = r.tmin = r.tmax = NAN; }},
    {"inf origin, NaN direction", [](RtRay& r) { r.o_x = INFINITY, r.o_y = -INFINITY, r.d_z = NAN; }},
};
constexpr size_t kSpoilerCount = sizeof kSpoilers / sizeof kSpoilers[0];

/// Milliseconds per ray of the fastest of three runs of a batch (closest hit).
double ms_per_ray(Tracer& tracer, const std::vector<RtRay>& rays) {
  std::vector<RtHit> hits;
  double best = INFINITY;
  for (int i = 0; i < 3; ++i) {
    tracer.closest(rays, hits);
    best = std::min(best, tracer.timings().kernel_ms);
  }
  return best / double(rays.size());
}

}  // namespace

TEST_CASE(
    "non-finite rays: NaN or infinite components and empty intervals are misses at no more than the cost of "
    "a valid ray" * doctest::test_suite("opencl")) {
  Mesh sphere = test::uv_sphere({0, 0, 0}, 1, 96, 48);
  std::vector<Mesh> two{sphere, test::torus(1, 0.3, 48, 16)};
  World worlds[] = {World(single_scene(sphere, "sphere")),
                    World(make_scene(two,
                                     {{0, Mat4::translate({0, 0, -1}) * Mat4::rotate({1, 1, 0}, 30)},
                                      {1, Mat4::translate({1, 0.5, 0}) * Mat4::scale({1.5, 1.5, 1.5})}},
                                     "sphere-torus"))};
  for (World& world : worlds) {
    // Valid rays from around the scene into it; each spoiled in every way in turn.
    std::mt19937 rng(31);
    test::Uniform<double> uni(0, 1);
    std::vector<RtRay> valid, spoiled;
    for (size_t i = 0; i < test::scaled_ray_count(size_t(1) << 17); ++i) {
      Vec3d o = random_unit(rng) * 4.0, p = random_unit(rng) * std::cbrt(uni(rng));
      valid.push_back(make_ray(Vec3(o), Vec3(p - o)));
    }
    for (size_t i = 0; i < valid.size(); ++i) {
      spoiled.push_back(valid[i]);
      kSpoilers[i % kSpoilerCount].apply(spoiled.back());
    }
    std::string what = world.buffers().single ? "sphere (single BLAS)" : "sphere and torus (TLAS)";
    Runners runners(world);
    for (size_t k = 0; k < Runners::count; ++k) {
      std::vector<RtHit> hits;
      std::vector<uint8_t> occ;
      runners[k].closest(spoiled, hits);
      runners[k].occluded(spoiled, occ);
      size_t bad[kSpoilerCount] = {}, bad_total = 0;
      std::string first;
      for (size_t i = 0; i < spoiled.size(); ++i) {
        const RtHit& h = hits[i];
        bool miss =
            h.instance_id == RT_INVALID && h.prim_id == RT_INVALID && std::isinf(h.t) && h.t > 0 && !occ[i];
        if (miss) continue;
        bad[i % kSpoilerCount]++;
        if (bad_total++ == 0)
          first = std::string(kSpoilers[i % kSpoilerCount].what) + " ray " + ray_text(spoiled[i]) + ": " +
                  hit_text(h) + ", occluded " + std::to_string(occ[i]);
      }
      std::string per_kind;
      for (size_t s = 0; s < kSpoilerCount; ++s)
        if (bad[s]) per_kind += std::string(" ") + kSpoilers[s].what + ": " + std::to_string(bad[s]) + ";";
      // Constant cost: an invalid ray is refused before the walk, so it visits no node at all.
      size_t walked = 0;
      for (const RtHit& h : hits) walked += h.steps != 0;
      CHECK_MESSAGE(walked == 0, what << ", " << Runners::label(k) << ": " << walked << " invalid rays entered the walk");
      std::vector<RtHit> valid_hits;
      runners[k].closest(valid, valid_hits);
      CHECK_MESSAGE(std::any_of(valid_hits.begin(), valid_hits.end(), [](const RtHit& h) { return h.steps > 0; }),
                    "the runner reports no walk steps even for valid rays");
      double t_valid = ms_per_ray(runners[k], valid), t_spoiled = ms_per_ray(runners[k], spoiled);
      MESSAGE(what << ", " << Runners::label(k) << ": " << spoiled.size() << " invalid rays ("
                   << kSpoilerCount << " kinds), " << bad_total << " not a miss, " << walked
                   << " entered the walk;" << per_kind
                   << " time per ray invalid/valid " << t_spoiled * 1e6 << "/" << t_valid * 1e6
                   << " ns = " << t_spoiled / t_valid);
      CHECK_MESSAGE(bad_total == 0, what << ", " << Runners::label(k) << ": " << bad_total
                                         << " invalid rays are not a clean miss:" << per_kind
                                         << " first: " << first);
    }
  }
}

TEST_CASE("self-intersection: small triangles 10^4 times their size from the origin (to 1e7), baked and instanced" * doctest::test_suite("opencl")) {
  // Far from the origin a float step is large against the triangle: the case the offset's
  // growth with magnitude is for. Triangles of size s at distance 1e4 s are still ~1,700
  // float steps across, so they are real triangles, not rounding noise.
  for (bool instanced : {false, true}) {
    SelfHits total[Runners::count];
    for (int k = -4; k <= 3; ++k) {
      double scale = std::pow(10.0, k);
      std::mt19937 rng(uint32_t(3000 + k + (instanced ? 100 : 0)));
      Vec3d where = random_unit(rng) * (1e4 * scale);
      Mesh m = random_triangles(scale, true, rng);
      SceneDesc scene = instanced ? make_scene({m}, {{0, Mat4::translate(where)}}, "far triangles")
                              : single_scene(baked(m, Mat4::translate(where)), "far triangles");
      World world(scene);
      std::vector<RtRay> primary = primary_rays(world, scale, rng);
      Runners runners(world);
      for (size_t t = 0; t < Runners::count; ++t) {
        SelfHits h = self_hits(world, runners[t], primary, scale, uint32_t(91 + k));
        CHECK_MESSAGE(h.hits > h.primary / 2, "scale 1e" << k << ": only " << h.hits << " of " << h.primary << " hit");
        CHECK_MESSAGE(h.offset_leaving + h.offset_shadow == 0,
                      std::string(instanced ? "instanced" : "baked") << " scale 1e" << k << " at " << length(where) << ", "
                                                         << Runners::label(t) << ": " << h.first_offset_failure);
        total[t] += h;
      }
    }
    for (size_t t = 0; t < Runners::count; ++t) {
      const SelfHits& a = total[t];
      MESSAGE(std::string(instanced ? "far instanced triangles" : "far baked triangles")
              << ", " << Runners::label(t) << ", size 1e-4..1e3 at 1e4 x size: " << a.hits << " hits, "
              << a.leaving << " leaving and " << a.shadow << " shadow rays; offset origin: " << a.offset_leaving
              << " + " << a.offset_shadow << " false hits; no offset: " << a.bare_leaving << " ("
              << 100.0 * a.bare_leaving / std::max<size_t>(1, a.leaving) << "%) + " << a.bare_shadow << " ("
              << 100.0 * a.bare_shadow / std::max<size_t>(1, a.shadow) << "%)");
    }
  }
}

namespace {

/// Appends triangle (a, b, c) with its own three vertices; returns its prim id.
uint32_t add_triangle(Mesh& m, Vec3 a, Vec3 b, Vec3 c) {
  uint32_t base = uint32_t(m.positions.size());
  m.positions.insert(m.positions.end(), {a, b, c});
  m.indices.insert(m.indices.end(), {base, base + 1, base + 2});
  return uint32_t(m.triangle_count() - 1);
}

/// The scene with every non-finite vertex replaced by a finite corner of its triangle (or
/// the origin), so the oracle sees those triangles as zero-area ones it never hits.
SceneDesc finite_copy(SceneDesc s) {
  for (Mesh& m : s.meshes)
    for (size_t t = 0; t < m.triangle_count(); ++t) {
      Vec3 keep{0, 0, 0};
      for (int c = 0; c < 3; ++c)
        if (finite(m.vertex(t, c))) keep = m.vertex(t, c);
      for (int c = 0; c < 3; ++c)
        if (!finite(m.vertex(t, c))) m.positions[m.indices[3 * t + c]] = keep;
    }
  return s;
}

/// Oracle of a world whose meshes may hold non-finite vertices.
test::Oracle finite_oracle(const World& world) {
  std::vector<Mat4> wfo;
  for (size_t i = 0; i < world.scene().instances.size(); ++i) wfo.push_back(world.world_from_object(i));
  return test::Oracle(finite_copy(world.scene()), wfo);
}

/// Checks a BLAS against the builder's contract: no deeper than max_depth (by default the
/// traversal stack, RT_MAX_DEPTH), and no leaf over BuildOptions::max_leaf primitives above
/// that depth ("split even when SAH prefers a leaf"). Prints its statistics.
void check_tree(const Blas& b, const std::string& what, int max_depth = RT_MAX_DEPTH) {
  const BuildStats& s = b.stats();
  const size_t max_leaf = size_t(BuildOptions{}.max_leaf);
  size_t oversized = 0, worst = 0;
  std::vector<std::pair<uint32_t, int>> stack;
  if (!b.empty()) stack.emplace_back(0u, 1);
  while (!stack.empty()) {
    auto [node, depth] = stack.back();
    stack.pop_back();
    const RtNode& n = b.nodes()[node];
    if (n.count == 0) {
      stack.emplace_back(n.left_first, depth + 1);
      stack.emplace_back(n.left_first + 1, depth + 1);
    } else if (n.count > max_leaf && depth < max_depth) {
      oversized++, worst = std::max<size_t>(worst, n.count);
    }
  }
  MESSAGE(what << ": BLAS of " << b.triangles().size() << " triangles, " << s.nodes << " nodes, depth "
               << s.depth << ", largest leaf " << s.max_leaf_size << ", built in " << s.build_ms << " ms");
  CHECK_MESSAGE(s.depth <= max_depth, what << ": BLAS depth " << s.depth << " exceeds " << max_depth);
  CHECK_MESSAGE(oversized == 0, what << ": " << oversized << " leaves above depth " << max_depth
                                     << " hold more than " << max_leaf << " triangles (largest " << worst
                                     << ")");
}

/// Rays at point p of a triangle lying (about) in a plane z = const: straight down the z
/// axis through p (exact), and `tilted` rays from random directions above, aimed at p.
void aim_down_at(const Vec3& p, int tilted, std::mt19937& rng, std::vector<RtRay>& rays) {
  rays.push_back(make_ray({p.x, p.y, p.z + 1.0f}, {signed_zero(rng), signed_zero(rng), -1.0f}));
  for (int j = 0; j < tilted; ++j) {
    Vec3d d = random_unit(rng);
    d.z = -0.2 - std::fabs(d.z);
    rays.push_back(make_ray(p - Vec3(d) * 2.0f, Vec3(d)));
  }
}

}  // namespace

TEST_CASE(
    "degenerate geometry: zero-area and needle and non-finite triangles build and trace like the oracle" * doctest::test_suite("opencl")) {
  std::mt19937 rng(41);
  test::Uniform<float> uni(0.0f, 1.0f);
  Mesh m;
  m.name = "degenerate";
  std::vector<uint32_t> zero_area, non_finite, needles;
  float x = 0;
  auto slot = [&] { return Vec3{x += 3, 0, 0}; };
  Vec3 o = slot();
  zero_area.push_back(
      add_triangle(m, o + Vec3{0.5f, 0.5f, 0}, o + Vec3{0.5f, 0.5f, 0}, o + Vec3{0.5f, 0.5f, 0}));
  o = slot();
  zero_area.push_back(add_triangle(m, o, o, o + Vec3{1, 0.5f, 0}));
  o = slot();
  zero_area.push_back(add_triangle(m, o, o + Vec3{1, 0.5f, 0}, o + Vec3{0.5f, 0.25f, 0}));
  o = slot();
  zero_area.push_back(add_triangle(m, o, o + Vec3{0.25f, 0.5f, 0.75f}, o + Vec3{0.5f, 1, 1.5f}));
  o = slot();
  non_finite.push_back(add_triangle(m, {NAN, 0, 0}, o + Vec3{1, 0, 0}, o + Vec3{0, 1, 0}));
  o = slot();
  non_finite.push_back(add_triangle(m, o, {o.x + 1, INFINITY, 0}, o + Vec3{0, 1, 0}));
  o = slot();
  non_finite.push_back(add_triangle(m, {NAN, NAN, NAN}, {NAN, NAN, NAN}, {-INFINITY, NAN, INFINITY}));
  for (float w : {1e-3f, 1e-5f, 1e-7f}) {
    o = slot();
    needles.push_back(add_triangle(m, o, o + Vec3{1, 0, 0}, o + Vec3{0.5f, w, 0}));
  }
  o = {0.125f, -3, 0.25f};
  Vec3d u = random_unit(rng), v = normalize(cross(u, random_unit(rng)));
  needles.push_back(add_triangle(m, o, o + Vec3(u * 2.0), o + Vec3(u + v * 1e-5)));
  needles.push_back(add_triangle(m, {0, 10, 0}, {100, 10, 0}, {50, 10.0001f, 0}));
  o = slot();
  uint32_t plain = add_triangle(m, o, o + Vec3{1, 0, 0}, o + Vec3{0, 1, 0});

  World world(single_scene(m, "degenerate"));
  const Blas& blas = world.blases()[0];
  check_tree(blas, "zero-area, non-finite and needle triangles");
  CHECK_MESSAGE(blas.triangles().size() == m.triangle_count() - zero_area.size() - non_finite.size(),
                "the BLAS keeps " << blas.triangles().size() << " of " << m.triangle_count() << " triangles");
  std::vector<RtRay> rays;
  for (uint32_t t : zero_area) {
    for (int c = 0; c < 3; ++c) aim_down_at(m.vertex(t, c), 7, rng, rays);
    for (int j = 0; j < 40; ++j) {
      float s = uni(rng);
      aim_down_at(m.vertex(t, 0) + (m.vertex(t, 1) - m.vertex(t, 0)) * s, 0, rng, rays);
      aim_down_at(m.vertex(t, 0) + (m.vertex(t, 2) - m.vertex(t, 0)) * s, 1, rng, rays);
    }
  }
  for (uint32_t t : non_finite)
    for (int c = 0; c < 3; ++c)
      if (finite(m.vertex(t, c))) aim_down_at(m.vertex(t, c), 15, rng, rays);
  for (uint32_t t : needles) {
    Vec3d a{m.vertex(t, 0)}, b{m.vertex(t, 1)}, c{m.vertex(t, 2)};
    for (int j = 0; j < 128; ++j) {
      double s = uni(rng), r = uni(rng) * (j % 4 == 0 ? 2.0 : 1.0);  // every fourth just outside
      Vec3d p = a + (b - a) * s + (c - (a + b) * 0.5) * (r * (1 - std::fabs(2 * s - 1)));
      aim_down_at(Vec3(p), 1, rng, rays);
    }
  }
  for (int c = 0; c < 3; ++c) aim_down_at(m.vertex(plain, c), 7, rng, rays);
  Aabb finite_bounds;
  for (const Vec3& p : m.positions)
    if (finite(p)) finite_bounds.grow(p);
  std::vector<RtRay> random = box_rays(finite_bounds, 4000, 42);
  rays.insert(rays.end(), random.begin(), random.end());
  test::Oracle oracle = finite_oracle(world);
  Runners runners(world);
  auto is = [](const std::vector<uint32_t>& set, uint32_t p) {
    return std::count(set.begin(), set.end(), p) > 0;
  };
  for (size_t k = 0; k < Runners::count; ++k) {
    std::vector<RtHit> hits;
    runners[k].closest(rays, hits);
    // Ray by ray against the oracle. On a needle, hit/miss and triangle must agree, but t only
    // within the needle's depth range: Woop's t is the vertices' depths weighted by the edge
    // functions, whose rounding is large against a needle's tiny area.
    size_t on_zero = 0, on_nan = 0, on_needle = 0, differ = 0, needle_t = 0, needle_t_out_of_range = 0,
           ties = 0;
    double needle_rel = 0;
    std::string first;
    for (size_t i = 0; i < rays.size(); ++i) {
      const RtHit& h = hits[i];
      bool zero = is(zero_area, h.prim_id), nan = is(non_finite, h.prim_id), needle = is(needles, h.prim_id);
      on_zero += zero, on_nan += nan, on_needle += needle;
      if ((zero || nan) && first.empty())
        first = "ray " + ray_text(rays[i]) + " hits a degenerate triangle: " + hit_text(h);
      test::Comparison one = test::compare_with_oracle(oracle, {rays[i]}, {h});
      ties += one.ties;
      if (one.ok()) continue;
      if (one.hit_miss_differs == 0 && one.prim_differs == 0 && needle) {
        std::array<Vec3d, 3> t = world_triangle(world, 0, h.prim_id);
        Vec3d o{rays[i].o_x, rays[i].o_y, rays[i].o_z}, d{rays[i].d_x, rays[i].d_y, rays[i].d_z};
        double z0 = dot(t[0] - o, d) / dot(d, d), z1 = dot(t[1] - o, d) / dot(d, d),
               z2 = dot(t[2] - o, d) / dot(d, d);
        double slack = 1e-6 * (std::fabs(h.t) + 1);
        needle_t++;
        needle_rel = std::max(needle_rel, one.max_rel_t_error);
        if (h.t < std::min({z0, z1, z2}) - slack || h.t > std::max({z0, z1, z2}) + slack) {
          if (needle_t_out_of_range++ == 0 && first.empty())
            first = one.first_failure + " (outside the needle's depth range)";
        }
        continue;
      }
      if (differ++ == 0 && first.empty()) first = one.first_failure;
    }
    MESSAGE("zero-area, non-finite and needle triangles, "
            << Runners::label(k) << ": " << rays.size() << " rays, " << on_zero << " hits on zero-area, "
            << on_nan << " on non-finite, " << on_needle << " on needles; " << differ
            << " differ from the oracle (ties " << ties << "); on needles " << needle_t
            << " t outside the oracle's tolerance (max relative error " << needle_rel << "), "
            << needle_t_out_of_range << " outside the needle's depth range");
    CHECK_MESSAGE(on_zero + on_nan + differ + needle_t_out_of_range == 0, Runners::label(k) << ": " << first);
  }
}

TEST_CASE(
    "degenerate geometry: 10000 triangles at one centroid and a geometric chain build within RT_MAX_DEPTH" * doctest::test_suite("opencl")) {
  std::mt19937 rng(43);
  test::Uniform<double> uni(0, 1);
  const Vec3d c{0.3, -0.2, 0.7}, cb{0.5, 0.25, -0.75};
  Mesh same;
  same.name = "same-centroid";
  for (int i = 0; i < 5000; ++i) {  // vertex centroid c, random orientation and size
    Vec3d a = random_unit(rng) * (0.01 + uni(rng)), b = random_unit(rng) * (0.01 + uni(rng));
    add_triangle(same, Vec3(c + a), Vec3(c + b), Vec3(c - a - b));
  }
  auto dyadic = [&](int bits) { return double(1 + rng() % (1u << bits)) / double(1u << (bits + 1)); };
  for (int i = 0; i < 5000; ++i) {  // box centre exactly cb: extents symmetric, dyadic
    double w = dyadic(9), h = dyadic(9), d = dyadic(9), x2 = (2 * uni(rng) - 1) * w,
           z2 = (2 * uni(rng) - 1) * d;
    add_triangle(same, Vec3(cb + Vec3d{-w, -h, -d}), Vec3(cb + Vec3d{w, -h, d}), Vec3(cb + Vec3d{x2, h, z2}));
  }
  Mesh chain;
  chain.name = "chain";
  for (int i = 0; i < 1200; ++i) {  // x from 1 to 2e10: each binned split peels off the largest few
    double x = std::pow(1.02, i);
    add_triangle(chain, Vec3(Vec3d{x, 0, 0}), Vec3(Vec3d{1.03 * x, 0, 0.02 * x}),
                 Vec3(Vec3d{1.02 * x, 0, -0.02 * x}));
  }
  {
    World world(single_scene(same, "same-centroid"));
    check_tree(world.blases()[0], "10,000 triangles with one centroid");
    std::vector<RtRay> rays = box_rays(world.scene().world_bounds(), 3000, 44);
    for (const Vec3d& p : {c, cb})
      for (int j = 0; j < 1000; ++j) {
        Vec3 d = Vec3(random_unit(rng));
        rays.push_back(make_ray(Vec3(p) - d * 3.0f, d));
      }
    test::Oracle oracle(world);
    Runners runners(world);
    check_with_oracle(oracle, runners, rays, "10,000 triangles with one centroid");
    // The depth cap itself, reached here by asking for a shallow tree: every triangle kept.
    WorldOptions shallow;
    shallow.blas.max_depth = 5;
    World capped(single_scene(same, "same-centroid"), shallow);
    check_tree(capped.blases()[0], "10,000 triangles with one centroid, max_depth 5", 5);
    CHECK(capped.blases()[0].triangles().size() == same.triangle_count());
    Runners capped_runners(capped);
    check_with_oracle(oracle, capped_runners, rays, "10,000 triangles with one centroid, max_depth 5");
  }
  {
    World world(single_scene(chain, "chain"));
    check_tree(world.blases()[0], "1,200 triangles at x = 1.02^i");
    std::vector<RtRay> rays;
    std::vector<uint32_t> expect;
    for (uint32_t t = 0; t < chain.triangle_count(); ++t) {
      Vec3d p = (Vec3d{chain.vertex(t, 0)} + Vec3d{chain.vertex(t, 1)} + Vec3d{chain.vertex(t, 2)}) / 3.0;
      rays.push_back(make_ray(Vec3(p + Vec3d{0, p.x, 0}), {0.0f, -1.0f, -0.0f}));
      expect.push_back(t);
    }
    test::Oracle oracle(world);
    Runners runners(world);
    check_with_oracle(oracle, runners, rays, "chain of 1,200 triangles, one vertical ray each");
    for (size_t k = 0; k < Runners::count; ++k) {
      std::vector<RtHit> hits;
      runners[k].closest(rays, hits);
      size_t wrong = 0;
      std::string first;
      for (size_t i = 0; i < rays.size(); ++i)
        if (hits[i].prim_id != expect[i] && wrong++ == 0)
          first = "ray " + ray_text(rays[i]) + " at triangle " + std::to_string(expect[i]) + ": " +
                  hit_text(hits[i]);
      CHECK_MESSAGE(wrong == 0, "chain, " << Runners::label(k) << ": " << wrong
                                          << " rays miss their triangle; first: " << first);
    }
  }
}

TEST_CASE("degenerate geometry: a one-triangle mesh and empty meshes instanced beside a normal one" * doctest::test_suite("opencl")) {
  std::mt19937 rng(45);
  {
    Mesh one;
    one.name = "one";
    add_triangle(one, {0.25f, -0.5f, 0.1f}, {1.5f, 0.2f, -0.3f}, {-0.4f, 0.9f, 0.6f});
    World world(single_scene(one, "one-triangle"));
    check_tree(world.blases()[0], "one triangle");
    std::vector<RtRay> rays = test::test_rays(one, world.scene().world_bounds(), 4000, 46);
    for (int c = 0; c < 3; ++c) {
      Vec3 p = one.vertex(0, c);
      for (int j = 0; j < 32; ++j) {
        Vec3 d = Vec3(random_unit(rng));
        rays.push_back(make_ray(p - d * 2.0f, d));
      }
    }
    test::Oracle oracle(world);
    Runners runners(world);
    check_with_oracle(oracle, runners, rays, "one-triangle mesh (single BLAS)");
  }
  Mesh empty, all_zero_area;
  empty.name = "empty";
  all_zero_area.name = "all-zero-area";
  for (int i = 0; i < 10; ++i)
    add_triangle(all_zero_area, {float(i), 0, 0}, {float(i) + 1, 1, 1}, {float(i) + 0.5f, 0.5f, 0.5f});
  std::vector<Mesh> meshes{empty, test::uv_sphere({0, 0, 0}, 1, 32, 16), all_zero_area};
  World world(make_scene(
      meshes, {{0, Mat4{}}, {1, Mat4::translate({1, 0, 0})}, {0, Mat4::translate({5, 5, 5})}, {2, Mat4{}}},
      "empty-beside"));
  CHECK(world.blases()[0].empty());
  CHECK(world.blases()[2].empty());
  check_tree(world.blases()[1], "sphere beside empty meshes");
  CHECK(world.buffers().instance_count == 4);
  Aabb b = world.scene().meshes[1].bounds();
  b.min = b.min - Vec3{2, 2, 2}, b.max = b.max + Vec3{6, 6, 6};
  std::vector<RtRay> rays = box_rays(b, 6000, 47);
  test::Oracle oracle(world);
  Runners runners(world);
  check_with_oracle(oracle, runners, rays, "empty and all-zero-area meshes instanced beside a sphere (TLAS)");
  for (size_t k = 0; k < Runners::count; ++k) {
    std::vector<RtHit> hits;
    runners[k].closest(rays, hits);
    size_t wrong = 0, hit_count = 0;
    for (const RtHit& h : hits)
      hit_count += h.instance_id == 1, wrong += h.instance_id != 1 && h.instance_id != RT_INVALID;
    CHECK_MESSAGE(wrong == 0, Runners::label(k) << ": " << wrong << " hits on instances of empty meshes");
    MESSAGE("empty meshes beside a sphere, " << Runners::label(k) << ": " << rays.size() << " rays, "
                                             << hit_count << " hits on the sphere, " << wrong
                                             << " elsewhere");
  }
}

TEST_CASE("degenerate geometry: load_obj refuses a NaN vertex naming the file and the line and the mesh") {
  char dir[] = "/tmp/clrt_robust_XXXXXX";
  REQUIRE(mkdtemp(dir));
  std::string path = std::string(dir) + "/nan.obj";
  {
    std::ofstream f(path);
    f << "# one good triangle, then one with a NaN\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 nan 1\nf 1 2 3\nf 1 2 4\n";
  }
  std::string message;
  try {
    load_obj(path, "bad-mesh");
  } catch (const Error& e) {
    message = e.what();
  }
  std::remove(path.c_str());
  rmdir(dir);
  MESSAGE("load_obj: " << message);
  CHECK_MESSAGE(!message.empty(), "load_obj accepted a NaN vertex");
  CHECK_MESSAGE(message.find(path + ":5") != std::string::npos, "no file:line in '" << message << "'");
  CHECK_MESSAGE(message.find("bad-mesh") != std::string::npos, "no mesh name in '" << message << "'");
}

namespace {

/// A 1 x 1 x e scale between two rotations, e chosen so that the condition number (infinity
/// norm) is `condition`; with `mixed` false the scale acts along an object axis (no rotation
/// before it), with `mixed` true the thin direction is a mix of the object axes.
Mat4 squash(double condition, bool mixed) {
  const Mat4 spin = Mat4::rotate({1, 2, 3}, 40), spin2 = mixed ? Mat4::rotate({-2, 1, 0.5}, 75) : Mat4{};
  double e = 1 / condition;
  for (int i = 0; i < 6; ++i) e *= (spin * Mat4::scale({1, 1, e}) * spin2).condition() / condition;
  return spin * Mat4::scale({1, 1, e}) * spin2;
}

/// A sphere and a torus placed by m (the torus 2.5 units along object z) and a torus by a
/// plain translation; rays through the world and through the first instance's box.
struct TransformCase {
  World world;
  std::vector<RtRay> rays;
  explicit TransformCase(const Mat4& m, const std::string& what)
      : world(make_scene({test::uv_sphere({0, 0, 0}, 1, 32, 16), test::torus(1, 0.3, 32, 12)},
                         {{0, m}, {1, m * Mat4::translate({0, 0, 2.5})}, {1, Mat4::translate({3, 0, 0})}},
                         what)) {
    rays = box_rays(world.scene().world_bounds(), 12000, 51);
    std::vector<RtRay> inst = box_rays(m.transform_box(world.scene().meshes[0].bounds()), 4000, 52);
    rays.insert(rays.end(), inst.begin(), inst.end());
  }
};

/// "%.3g" of a number.
std::string g3(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g", x);
  return buf;
}

}  // namespace

TEST_CASE(
    "extreme transforms: far translations and thin or anisotropic scales and shear and mirror agree with the "
    "oracle" * doctest::test_suite("opencl")) {
  const Mat4 spin = Mat4::rotate({1, 2, 3}, 40);
  Mat4 shear;
  shear(0, 1) = 1.5, shear(2, 0) = -0.8, shear(1, 2) = 0.6;
  const std::pair<const char*, Mat4> cases[] = {
      {"translation 1e5", Mat4::translate({1e5, -1e5, 1e5}) * spin},
      {"translation 1e6", Mat4::translate({-1e6, 1e6, 1e6}) * spin},
      {"translation 1e7", Mat4::translate({1e7, 1e7, -1e7}) * spin},
      {"scale 1e-6 on z", Mat4::scale({1, 1, 1e-6})},
      {"scale (1 1e3 1e-3) rotated", spin * Mat4::scale({1, 1e3, 1e-3})},
      {"shear", Mat4::translate({2, -1, 0.5}) * shear},
      {"mirror", Mat4::translate({-1, 0, 2}) * spin * Mat4::scale({-1, 1, 1})},
      {"condition 9.8e6 along an object axis", squash(0.98 * kMaxCondition, false)},
  };
  std::string table;
  for (const auto& what_m : cases) {
    const auto& what = what_m.first;
    const auto& m = what_m.second;
    CHECK_NOTHROW_MESSAGE(check_transform(m, what), std::string(what) << " is refused");
    TransformCase c(m, what);
    test::Oracle oracle(c.world);
    Runners runners(c.world);
    double rel = check_with_oracle(oracle, runners, c.rays,
                                   std::string(what) + " (condition " + g3(m.condition()) + ")");
    table += std::string(table.empty() ? "" : "; ") + what + " " + g3(rel);
  }
  MESSAGE("max relative t error per case (both runners): " << table);
  Mat4 rank2, nan_entry, inf_translation;
  rank2(0, 1) = 2, rank2(1, 0) = 2, rank2(1, 1) = 4;
  nan_entry(1, 2) = NAN;
  inf_translation(0, 3) = INFINITY;
  const std::pair<const char*, Mat4> rejected[] = {
      {"zero scale", Mat4::scale({1, 0, 1})},
      {"rank 2 (row 1 = 2 x row 0)", rank2},
      {"condition 1.05e7", squash(1.05 * kMaxCondition, true)},
      {"NaN entry", nan_entry},
      {"infinite translation", inf_translation},
      {"zero matrix", Mat4::scale({0, 0, 0})},
  };
  for (const auto& what_m : rejected)
    CHECK_THROWS_AS_MESSAGE(check_transform(what_m.second, what_m.first), Error,
                            std::string(what_m.first) << " (condition " << what_m.second.condition() << ") is accepted");
}

// Every transform check_transform accepts must trace like the oracle; a transform it refuses
// is reported and passed over.
TEST_CASE("extreme transforms: nearly singular instances up to the condition bound agree with the oracle" * doctest::test_suite("opencl")) {
  std::string table;
  for (bool mixed : {false, true})
    for (double condition : {1e3, 1e4, 1e5, 1e6, 0.98 * kMaxCondition}) {
      Mat4 m = squash(condition, mixed);
      std::string what =
          std::string(mixed ? "thin direction mixing the object axes" : "thin along an object axis") +
          ", condition " + g3(m.condition());
      try {
        check_transform(m, what);
      } catch (const Error&) {
        table += "; " + what + ": refused";
        continue;
      }
      TransformCase c(m, what);
      test::Oracle oracle(c.world);
      HostTracer host;
      host.set_scene(c.world.buffers());
      std::vector<RtHit> hits;
      host.closest(c.rays, hits);
      test::Comparison cmp = test::compare_with_oracle(oracle, c.rays, hits);
      table += "; " + what + ": " + std::to_string(cmp.hit_miss_differs + cmp.prim_differs + cmp.t_outside);
      Runners runners(c.world);  // both runners, each against the oracle, with their figures
      check_with_oracle(oracle, runners, c.rays, what);
    }
  MESSAGE("nearly singular instances, host, rays of 16000 per case that differ from the oracle" << table);
}

TEST_CASE("limits: 70000 instances report full 32-bit instance ids" * doctest::test_suite("opencl")) {
  Mesh tri;
  tri.name = "tri";
  add_triangle(tri, {0, 0, 0}, {1, 0, 0}, {0, 0, 1});
  const uint32_t columns = 280, count = 70000;
  SceneDesc scene = make_scene({tri}, {}, "70k");
  for (uint32_t i = 0; i < count; ++i) {
    Instance inst;
    inst.world_from_object = Mat4::translate({2.0 * (i % columns), 0, 2.0 * (i / columns)});
    scene.instances.push_back(inst);
  }
  World world(scene);
  std::mt19937 rng(61);
  std::vector<RtRay> rays;
  std::vector<uint32_t> expect;
  for (uint32_t j = 0; j < 3000; ++j) {  // the last 2,000 instances, then 1,000 anywhere
    uint32_t i = j < 2000 ? count - 1 - j : uint32_t(rng() % count);
    Vec3 p{2.0f * float(i % columns) + 0.3f, 0, 2.0f * float(i / columns) + 0.3f};
    Vec3 d = j % 2 ? Vec3{0.0f, -1.0f, 0.0f} : Vec3{0.05f, -1.0f, -0.03f};
    rays.push_back(make_ray(p - d * 5.0f, d));
    expect.push_back(i);
  }
  test::Oracle oracle(world);
  Runners runners(world);
  check_with_oracle(oracle, runners, rays, "70,000 one-triangle instances");
  for (size_t k = 0; k < Runners::count; ++k) {
    std::vector<RtHit> hits;
    runners[k].closest(rays, hits);
    size_t wrong = 0, above = 0;
    std::string first;
    for (size_t r = 0; r < rays.size(); ++r) {
      above += hits[r].instance_id > 65535;
      if ((hits[r].instance_id != expect[r] || hits[r].prim_id != 0) && wrong++ == 0)
        first = "ray " + ray_text(rays[r]) + " at instance " + std::to_string(expect[r]) + ": " +
                hit_text(hits[r]);
    }
    MESSAGE("70,000 instances, " << Runners::label(k) << ": " << rays.size() << " rays, " << above
                                 << " hits on instance ids > 65535, " << wrong << " wrong ids");
    CHECK_MESSAGE(wrong == 0, Runners::label(k)
                                  << ": " << wrong << " rays report the wrong instance; first: " << first);
  }
}

TEST_CASE("limits: a BLAS of 1.1M triangles reports prim ids above 2^20" * doctest::test_suite("opencl")) {
  const int n = 742;  // 2 n^2 = 1,101,128 triangles
  Mesh grid =
      test::height_grid(n, [](double x, double z) { return 0.02 * std::sin(40 * x) * std::cos(35 * z); });
  REQUIRE(grid.triangle_count() > (size_t(1) << 20));
  World world(single_scene(grid, "grid-1.1M"));
  check_tree(world.blases()[0], "1.1M-triangle grid");
  std::mt19937 rng(71);
  std::vector<RtRay> rays;
  std::vector<uint32_t> expect;
  const uint32_t first_big = 1u << 20, tris = uint32_t(grid.triangle_count());
  for (int j = 0; j < 3000; ++j) {
    uint32_t t = j < 2000 ? first_big + uint32_t(rng() % (tris - first_big)) : uint32_t(rng() % tris);
    Vec3d p = (Vec3d{grid.vertex(t, 0)} + Vec3d{grid.vertex(t, 1)} + Vec3d{grid.vertex(t, 2)}) / 3.0;
    Vec3 d = j % 2 ? Vec3{-0.0f, -1.0f, 0.0f} : Vec3{0.01f, -1.0f, 0.02f};
    rays.push_back(make_ray(Vec3(p) - d * 0.5f, d));
    expect.push_back(t);
  }
  std::vector<RtRay> random = box_rays(world.scene().world_bounds(), 1000, 72);
  rays.insert(rays.end(), random.begin(), random.end());
  test::Oracle oracle(world);
  Runners runners(world);
  check_with_oracle(oracle, runners, rays, "1.1M-triangle grid");
  for (size_t k = 0; k < Runners::count; ++k) {
    std::vector<RtHit> hits;
    runners[k].closest(rays, hits);
    size_t wrong = 0, above = 0;
    std::string first;
    for (size_t r = 0; r < expect.size(); ++r) {
      above += hits[r].prim_id != RT_INVALID && hits[r].prim_id >= first_big;
      if (hits[r].prim_id != expect[r] && wrong++ == 0)
        first = "ray " + ray_text(rays[r]) + " at triangle " + std::to_string(expect[r]) + ": " +
                hit_text(hits[r]);
    }
    MESSAGE("1.1M triangles, " << Runners::label(k) << ": " << expect.size() << " rays at centroids, "
                               << above << " hits on prim ids >= 2^20, " << wrong << " wrong ids");
    CHECK_MESSAGE(wrong == 0, Runners::label(k)
                                  << ": " << wrong << " rays report the wrong triangle; first: " << first);
  }
}

namespace {

/// Runs test case `name` of this executable in a fresh process, with CLRT_ROBUST_PART=part in
/// its environment (fork and exec, so that it starts without this process's OpenCL state,
/// and a crash cannot take this process down). Returns its wait status.
int run_isolated(const std::string& name, const std::string& part) {
  std::string filter = "--test-case=" + name, env = "CLRT_ROBUST_PART=" + part;
  std::vector<char*> envp;
  for (char** e = environ; *e; ++e) envp.push_back(*e);
  envp.push_back(env.data());
  envp.push_back(nullptr);
  std::fflush(stdout);
  pid_t pid = fork();
  if (pid == 0) {
    execle("/proc/self/exe", "test_robustness", "--no-skip", filter.c_str(), static_cast<char*>(nullptr),
           envp.data());
    _exit(127);
  }
  int status = 0;
  waitpid(pid, &status, 0);
  return status;
}

const char* const kNothingToHit = "isolated: a world with nothing to hit";

}  // namespace

// Run by the next case, one world and runner per process (CLRT_ROBUST_PART "none:0" ...).
TEST_CASE("isolated: a world with nothing to hit" * doctest::skip() * doctest::test_suite("opencl")) {
  const char* part = std::getenv("CLRT_ROBUST_PART");
  REQUIRE(part);
  bool none = part[0] == 'n';
  size_t k = part[std::strlen(part) - 1] == '1' ? 1 : 0;
  std::vector<Mesh> meshes{Mesh{}};
  meshes[0].name = "empty";
  World world(none ? make_scene(meshes, {}, "no instances")
                   : make_scene(meshes, {{0, Mat4{}}, {0, Mat4::translate({1, 2, 3})}}, "only empty meshes"));
  Runners runners(world);
  std::vector<RtRay> rays = box_rays(Aabb{{-1, -1, -1}, {1, 1, 1}}, 2000, 81);
  std::vector<RtHit> hits;
  std::vector<uint8_t> occ;
  runners[k].closest(rays, hits);
  runners[k].occluded(rays, occ);
  size_t not_miss = 0;
  for (size_t i = 0; i < rays.size(); ++i) not_miss += hits[i].instance_id != RT_INVALID || occ[i];
  CHECK_MESSAGE(not_miss == 0, world.scene().path << ", " << Runners::label(k) << ": " << not_miss << " of "
                                                  << rays.size() << " rays are not a miss");
}

TEST_CASE("degenerate geometry: worlds with no instances or only instances of empty meshes trace as misses" * doctest::test_suite("opencl")) {
  {
    std::vector<Mesh> meshes{Mesh{}};
    World world(make_scene(meshes, {}, "no instances"));
    MESSAGE("a world without instances: " << world.buffers().tlas.size() << " TLAS nodes, tlas_root "
                                          << world.buffers().tlas_root() << ", single "
                                          << world.buffers().single);
  }
  std::string table;
  size_t failed = 0;
  for (const char* part : {"none:0", "none:1", "empty:0", "empty:1"}) {
    int status = run_isolated(kNothingToHit, part);
    if (WIFEXITED(status) && WEXITSTATUS(status) == 77) {
      MESSAGE("SKIPPED: no OpenCL device on this machine");
      std::exit(77);
    }
    std::string outcome = WIFSIGNALED(status) ? "crashed with signal " + std::to_string(WTERMSIG(status))
                          : WEXITSTATUS(status) == 0
                              ? "all misses"
                              : "failed (exit status " + std::to_string(WEXITSTATUS(status)) + ")";
    failed += outcome != "all misses";
    std::string where = std::string(part[0] == 'n' ? "no instances" : "only empty meshes") + ", " +
                        Runners::label(part[std::strlen(part) - 1] == '1' ? 1 : 0);
    table += (table.empty() ? "" : "; ") + where + ": " + outcome;
  }
  MESSAGE("worlds with nothing to hit, 2000 rays each: " << table);
  CHECK_MESSAGE(failed == 0, table);
}

TEST_CASE("huge coordinates: triangles of size and distance 1e10 to 1e18 are hit" * doctest::test_suite("opencl")) {
  std::mt19937 rng(91);
  test::Uniform<double> uni(0.1, 0.8);
  std::string table[Runners::count];
  size_t total_misses[Runners::count] = {};
  for (int e = 10; e <= 18; ++e) {
    double s = std::pow(10.0, e);
    Mesh tri;
    tri.name = "huge";
    add_triangle(tri, Vec3(Vec3d{s, 0.5 * s, 0}), Vec3(Vec3d{2 * s, 0.5 * s, 0.3 * s}),
                 Vec3(Vec3d{1.5 * s, 0.7 * s, -0.4 * s}));
    World world(single_scene(tri, "huge"));
    std::array<Vec3d, 3> t = world_triangle(world, 0, 0);
    std::vector<RtRay> rays;
    for (int j = 0; j < 200; ++j) {
      double u = uni(rng), v = uni(rng) * (1 - u);
      Vec3d q = t[0] * (1 - u - v) + t[1] * u + t[2] * v, o = q + random_unit(rng) * (2 * s);
      rays.push_back(make_ray(Vec3(o), Vec3((q - o) / s)));
    }
    Runners runners(world);
    for (size_t k = 0; k < Runners::count; ++k) {
      std::vector<RtHit> hits;
      runners[k].closest(rays, hits);
      size_t misses = 0;
      for (const RtHit& h : hits) misses += h.instance_id == RT_INVALID;
      total_misses[k] += misses;
      table[k] += std::string(table[k].empty() ? "" : ", ") + "1e" + std::to_string(e) + ": " + std::to_string(misses);
    }
  }
  for (size_t k = 0; k < Runners::count; ++k) {
    MESSAGE("huge triangles, " << Runners::label(k) << ": 9 x 200 rays aimed inside them, " << total_misses[k]
                               << " misses; per size: " << table[k]);
    CHECK_MESSAGE(total_misses[k] == 0, Runners::label(k)
                                            << ": " << total_misses[k]
                                            << " rays aimed inside huge triangles miss (" << table << ")");
  }
}

TEST_CASE("limits: the 32-bit index limits, as the builders and World check them") {
  // The relations between the limits and the sentinels are static_asserts in
  // src/bvh/index_limits.h; reaching the guards would take 2^31 triangles. Printed for the record.
  MESSAGE("32-bit limits: " << kMaxBlasTriangles << " triangles per BLAS, scene totals up to " << kMaxSceneNodes
                            << " nodes and " << kMaxSceneTriangles << " triangles, " << kMaxInstances
                            << " instances per scene file");
  CHECK(kMaxInstances < size_t(RT_INVALID));
}
