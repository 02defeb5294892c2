// The queries beyond the closest and any hit: every hit along a ray and hit counts, against the
// double-precision brute-force oracle (every hit found, none invented, in order) and across
// layouts, builds and devices bit for bit; instance and ray masks; inside tests against
// analytic shapes and the winding number of the scanned meshes; rays in double precision.
#include <doctest/doctest.h>

#include <clrt/clrt.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <random>
#include <sstream>

#include "api/api_impl.h"
#include "device_util.h"
#include "mesh_gen.h"
#include "oracle.h"
#include "trace/cl_tracer.h"
#include "trace/contains.h"
#include "trace/host_tracer.h"

using namespace clrt;

namespace {

/// What an all-hits answer got wrong against the oracle; ties are hits within the tolerance of
/// a triangle's edge that one side counts and the other does not.
struct ListCheck {
  size_t rays = 0, hits = 0, missing = 0, extra = 0, ties = 0, t_outside = 0, unordered = 0, count_differs = 0;
  std::string first;
  bool ok() const { return missing == 0 && extra == 0 && t_outside == 0 && unordered == 0 && count_differs == 0; }
  std::string summary() const {
    std::ostringstream s;
    s << rays << " rays, " << hits << " oracle hits: missing " << missing << ", extra " << extra << ", ties " << ties
      << ", t outside tolerance " << t_outside << ", out of order " << unordered << ", count differs "
      << count_differs;
    if (!first.empty()) s << "; first: " << first;
    return s.str();
  }
};

bool before(const RtHit& a, const RtHit& b) {
  return a.t != b.t ? a.t < b.t : a.instance_id != b.instance_id ? a.instance_id < b.instance_id : a.prim_id < b.prim_id;
}

/// Whether the ray meets triangle (instance, prim) only within the tolerance of its edge.
bool near_edge(const test::Oracle& o, const RtRay& r, double t, uint32_t instance, uint32_t prim) {
  double tol = o.position_tolerance(r, t, instance, prim);
  return !std::isnan(o.hit_with_slack(r, instance, prim, tol)) && std::isnan(o.hit_with_slack(r, instance, prim, -tol));
}

ListCheck check_lists(const test::Oracle& o, const std::vector<RtRay>& rays, const HitLists& got,
                      const std::vector<uint32_t>& instance_masks = {}, const std::vector<uint32_t>& ray_masks = {}) {
  ListCheck c;
  c.rays = rays.size();
  REQUIRE(got.first.size() == rays.size() + 1);
  REQUIRE(got.counts.size() == rays.size());
  auto note = [&](size_t i, const std::string& what) {
    if (!c.first.empty()) return;
    const RtRay& r = rays[i];
    std::ostringstream s;
    s.precision(9);
    s << "ray " << i << " o=(" << r.o_x << "," << r.o_y << "," << r.o_z << ") d=(" << r.d_x << "," << r.d_y << ","
      << r.d_z << "): " << what;
    c.first = s.str();
  };
  for (size_t i = 0; i < rays.size(); ++i) {
    const RtRay& r = rays[i];
    std::vector<test::OracleHit> want = o.all(r, instance_masks, ray_masks.empty() ? ~0u : ray_masks[i]);
    c.hits += want.size();
    const RtHit* h = got.hits.data() + got.first[i];
    const size_t n = size_t(got.first[i + 1] - got.first[i]);
    if (got.counts[i] != n) c.count_differs++, note(i, "count " + std::to_string(got.counts[i]) + " for a list of " + std::to_string(n));
    for (size_t k = 1; k < n; ++k)
      if (!before(h[k - 1], h[k])) c.unordered++, note(i, "hits out of order or repeated");
    const double dl = length(Vec3d{r.d_x, r.d_y, r.d_z});
    for (const test::OracleHit& w : want) {
      const RtHit* m = std::find_if(h, h + n, [&](const RtHit& x) { return x.instance_id == w.instance && x.prim_id == w.prim; });
      if (m == h + n) {
        if (near_edge(o, r, w.t, w.instance, w.prim))
          c.ties++;
        else
          c.missing++, note(i, "misses instance " + std::to_string(w.instance) + " triangle " + std::to_string(w.prim) + " at t=" + std::to_string(w.t));
        continue;
      }
      if (std::fabs(double(m->t) - w.t) > o.position_tolerance(r, w.t, w.instance, w.prim) / dl)
        c.t_outside++, note(i, "t " + std::to_string(m->t) + " against " + std::to_string(w.t));
    }
    for (size_t k = 0; k < n; ++k) {
      const bool known = std::any_of(want.begin(), want.end(), [&](const test::OracleHit& w) {
        return w.instance == h[k].instance_id && w.prim == h[k].prim_id;
      });
      if (known) continue;
      if (near_edge(o, r, h[k].t, h[k].instance_id, h[k].prim_id))
        c.ties++;
      else
        c.extra++, note(i, "invents instance " + std::to_string(h[k].instance_id) + " triangle " + std::to_string(h[k].prim_id));
    }
  }
  return c;
}

/// Lists equal bit for bit (the same arithmetic on the same triangles: any walk, any device).
void require_same(const HitLists& a, const HitLists& b, const std::string& what) {
  REQUIRE(a.counts.size() == b.counts.size());
  size_t differ = 0, first = a.counts.size();
  for (size_t i = 0; i < a.counts.size(); ++i) {
    bool same = a.counts[i] == b.counts[i] && a.first[i + 1] - a.first[i] == b.first[i + 1] - b.first[i];
    for (uint64_t k = 0; same && k < a.first[i + 1] - a.first[i]; ++k) {
      const RtHit &x = a.hits[a.first[i] + k], &y = b.hits[b.first[i] + k];
      same = x.t == y.t && x.u == y.u && x.v == y.v && x.instance_id == y.instance_id && x.prim_id == y.prim_id &&
             x.instance_slot == y.instance_slot;
    }
    if (!same) differ++, first = std::min(first, i);
  }
  INFO(what << ": " << differ << " rays differ, the first " << first);
  CHECK(differ == 0);
}

/// Transformed instances of a torus and a sphere, some mirrored, sheared or tiny, some
/// overlapping; every fourth instance gets a mask of its own.
SceneDesc instances_scene(bool masks) {
  SceneDesc s;
  s.meshes.push_back(test::torus(1.0, 0.3, 48, 24));
  s.meshes.push_back(test::uv_sphere({0, 0, 0}, 1.0, 32, 16));
  s.path = "transformed instances";
  s.frame_patterns.assign(s.meshes.size(), "");
  std::mt19937 rng(11);
  test::Uniform<double> u(-1.0, 1.0);
  Mat4 shear;
  shear(0, 1) = 0.8, shear(1, 0) = -0.5, shear(2, 1) = 0.3;
  for (int i = 0; i < 48; ++i) {
    Instance in;
    in.mesh = uint32_t(i % 2);
    Mat4 m = Mat4::translate({1.5 * (i % 8), 1.5 * (i / 8), u(rng)});  // neighbours overlap
    m = m * Mat4::rotate({u(rng), u(rng), u(rng) + 0.1}, 180 * u(rng));
    if (i % 3 == 0) m = m * Mat4::scale({-1, 1, 1});
    if (i % 5 == 0) m = m * shear;
    if (i % 7 == 0) m = m * Mat4::scale({1e-2, 1e-2, 1e-2});
    in.world_from_object = m;
    if (masks) in.mask = i % 4 == 0 ? 1u << (i % 3) : ~0u;
    s.instances.push_back(in);
  }
  s.camera.eye = {5, 4, 20};
  s.camera.target = {5, 4, 0};
  return s;
}

std::vector<uint32_t> masks_by_instance(const SceneDesc& s) {
  std::vector<uint32_t> m;
  for (const Instance& i : s.instances) m.push_back(i.mask);
  return m;
}

/// The oracle's rays for a world: the foundation mix, plus rays straight through the scene's
/// box so that most of them cross several surfaces.
std::vector<RtRay> through_rays(const World& w, size_t count, uint32_t seed) {
  std::vector<RtRay> rays = test::test_rays(w.scene().meshes[0], w.scene().world_bounds(), count, seed);
  Aabb b = w.scene().world_bounds();
  std::mt19937 rng(seed + 1);
  test::Uniform<float> u(0.0f, 1.0f);
  for (size_t k = 0; k < count; ++k) {
    Vec3 p{b.min.x + u(rng) * (b.max.x - b.min.x), b.min.y + u(rng) * (b.max.y - b.min.y),
           b.min.z + u(rng) * (b.max.z - b.min.z)};
    Vec3 d{u(rng) - 0.5f, u(rng) - 0.5f, u(rng) - 0.5f};
    Vec3 o = p - d * 100.0f;
    rays.push_back(RtRay{o.x, o.y, o.z, 0.0f, d.x, d.y, d.z, k % 7 == 0 ? 100.0f : INFINITY});
  }
  return rays;
}

HitLists all_of(Tracer& t, const std::vector<RtRay>& rays, size_t max_hits = SIZE_MAX, const RayMasks& m = {}) {
  HitLists l;
  t.all(rays, max_hits, true, m, l);
  return l;
}

}  // namespace

TEST_CASE("queries: all hits match the double oracle on the bunny, the armadillo and transformed instances, in every layout") {
  struct Case {
    std::string name;
    World world;
  };
  std::vector<Case> cases;
  cases.push_back({"bunny", World(load_scene(test::cached_mesh("bunny.obj")))});
  cases.push_back({"armadillo", World(load_scene(test::cached_mesh("armadillo.obj")))});
  cases.push_back({"instances", World(instances_scene(false))});
  for (Case& c : cases) {
    test::Oracle oracle(c.world);
    std::vector<RtRay> rays = through_rays(c.world, 3000, 7);
    HostTracer wide(Precision::single, 0, Layout::wide);
    wide.set_scene(c.world.buffers());
    HitLists w = all_of(wide, rays);
    ListCheck check = check_lists(oracle, rays, w);
    INFO(c.name << " wide: " << check.summary());
    CHECK(check.ok());
    CHECK(check.hits > rays.size());  // most rays cross several surfaces
    for (Layout layout : {Layout::binary, Layout::compressed}) {
      HostTracer t(Precision::single, 0, layout);
      t.set_scene(c.world.buffers());
      require_same(all_of(t, rays), w, c.name + " " + layout_name(layout) + " against wide");
    }
    // count-only agrees with the lists, and max_hits keeps each list's nearest hits
    HitLists counts;
    wide.all(rays, 0, false, {}, counts);
    CHECK(counts.counts == w.counts);
    HitLists two = all_of(wide, rays, 2);
    CHECK(two.counts == w.counts);
    size_t cut_wrong = 0;
    for (size_t i = 0; i < rays.size(); ++i) {
      const uint64_t n = two.first[i + 1] - two.first[i];
      if (n != std::min<uint64_t>(2, w.counts[i]) ||
          std::memcmp(&two.hits[two.first[i]], &w.hits[w.first[i]], n * sizeof(RtHit)) != 0)
        cut_wrong++;
    }
    CHECK(cut_wrong == 0);
    // the closest hit is in the list with its t, and the list's first hit is at most a tie
    // before it (the closest walk stops at a box whose entry rounds past a hit on its face)
    std::vector<RtHit> closest;
    wide.closest(rays, closest);
    size_t first_differs = 0;
    for (size_t i = 0; i < rays.size(); ++i) {
      const RtHit& c0 = closest[i];
      const RtHit* h = w.hits.data() + w.first[i];
      const RtHit* end = w.hits.data() + w.first[i + 1];
      const RtHit* same = std::find_if(h, end, [&](const RtHit& x) { return x.instance_id == c0.instance_id && x.prim_id == c0.prim_id; });
      bool ok = (c0.instance_id == RT_INVALID) == (h == end);
      if (ok && h != end) {
        const RtRay& r = rays[i];
        const double tol = oracle.position_tolerance(r, c0.t, c0.instance_id, c0.prim_id) / length(Vec3d{r.d_x, r.d_y, r.d_z});
        ok = same != end && same->t == c0.t && h->t <= c0.t && double(c0.t) - double(h->t) <= tol;
      }
      if (!ok && first_differs++ == 0)
        MESSAGE(c.name << " ray " << i << ": closest t " << c0.t << " prim " << c0.prim_id << ", all-hits first t "
                       << (h != end ? h->t : INFINITY) << " prim " << (h != end ? h->prim_id : RT_INVALID));
    }
    CHECK(first_differs == 0);
  }
}

TEST_CASE("queries: a spatial-split tree reports a triangle it references twice once") {
  SceneDesc s = load_scene(test::cached_mesh("armadillo.obj"));
  WorldOptions high;
  high.blas.quality = BuildQuality::high;
  World split(s, high), plain(s);
  REQUIRE(split.buffers().shared_refs);
  REQUIRE(!plain.buffers().shared_refs);
  std::vector<RtRay> rays = through_rays(plain, 4000, 3);
  HostTracer a(Precision::single, 0, Layout::wide), b(Precision::single, 0, Layout::wide);
  a.set_scene(split.buffers());
  b.set_scene(plain.buffers());
  require_same(all_of(a, rays), all_of(b, rays), "high-quality against medium-quality tree");
  HitLists counts;
  a.all(rays, 0, false, {}, counts);
  CHECK(counts.counts == all_of(b, rays).counts);
}

TEST_CASE("queries: hostile rays: NaN, infinite, zero direction, empty interval, through vertices and edges") {
  World world(load_scene(test::cached_mesh("bunny.obj")));
  test::Oracle oracle(world);
  std::vector<RtRay> rays = {
      {NAN, 0, 0, 0, 0, 0, 1, INFINITY}, {0, 0, 0, 0, NAN, 0, 1, INFINITY}, {INFINITY, 0, 0, 0, 1, 0, 0, INFINITY},
      {0, 0, 0, 0, 0, 0, 0, INFINITY},   {0, 0, 5, 2, 0, 0, -1, 1},          {0, 0, 5, 0, 0, 0, -1, NAN}};
  const size_t hostile = rays.size();
  // rays aimed at the bunny's vertices and at its edges' midpoints from outside
  const Mesh& m = world.scene().meshes[0];
  Aabb b = world.scene().world_bounds();
  Vec3 c = (b.min + b.max) * 0.5f;
  for (size_t t = 0; t < m.triangle_count(); t += 97) {
    Vec3 v0 = m.vertex(t, 0), v1 = m.vertex(t, 1);
    for (Vec3 target : {v0, (v0 + v1) * 0.5f}) {
      Vec3 d = target - c;
      Vec3 o = target + d * 3.0f;
      d = d * -1.0f;
      rays.push_back(RtRay{o.x, o.y, o.z, 0.0f, d.x, d.y, d.z, INFINITY});
    }
  }
  HostTracer host(Precision::single, 0, Layout::wide);
  host.set_scene(world.buffers());
  HitLists l = all_of(host, rays);
  for (size_t i = 0; i < hostile; ++i) CHECK(l.counts[i] == 0);
  ListCheck check = check_lists(oracle, rays, l);
  INFO(check.summary());
  CHECK(check.ok());
}

TEST_SUITE("opencl") {
TEST_CASE("queries: the kernels' all hits and counts are the host's, bit for bit, in every layout, with room made where it is short") {
  World bunny(load_scene(test::cached_mesh("bunny.obj")));
  World instances(instances_scene(false));
  SceneDesc sd = load_scene(test::cached_mesh("armadillo.obj"));
  WorldOptions high;
  high.blas.quality = BuildQuality::high;
  World split(sd, high);
  for (auto ctx : test::cl_contexts_or_skip()) {
    if (!test::bit_exact(*ctx)) continue;
    for (const World* w : {&bunny, &instances, &split}) {
      std::vector<RtRay> rays = through_rays(*w, 2000, 5);
      HostTracer host(Precision::single, 0, Layout::wide);
      host.set_scene(w->buffers());
      HitLists want = all_of(host, rays);
      for (Layout layout : {Layout::wide, Layout::binary, Layout::compressed}) {
        ClTracer dev(ctx, false, "trace.cl", {}, layout);
        dev.set_scene(w->buffers());
        const std::string what = test::describe(*ctx) + " " + layout_name(layout) + " " + w->scene().path;
        require_same(all_of(dev, rays), want, what);
        CHECK(dev.variant().all);
        CHECK(!dev.variant().masks);
        HitLists counts;
        dev.all(rays, 0, false, {}, counts);
        INFO(what);
        CHECK(counts.counts == want.counts);
      }
      for (Layout layout : {Layout::wide, Layout::binary, Layout::compressed}) {  // the walks GPUs get
        ClTracer gpu(ctx, false, "trace.cl", {"RT_GPU"}, layout);
        gpu.set_scene(w->buffers());
        require_same(all_of(gpu, rays), want, test::describe(*ctx) + " " + layout_name(layout) + " GPU walk " + w->scene().path);
        CHECK(gpu.variant().gpu);
      }
    }
  }
}
}

TEST_CASE("queries: masks hide instances from closest, any and all hits, against the oracle with masks") {
  SceneDesc s = instances_scene(true);
  World world(s);
  REQUIRE(world.buffers().has_masks);
  test::Oracle oracle(world);
  const std::vector<uint32_t> im = masks_by_instance(s);
  std::vector<RtRay> rays = through_rays(world, 3000, 9);
  std::vector<uint32_t> rm(rays.size());
  for (size_t i = 0; i < rays.size(); ++i) rm[i] = i % 5 == 0 ? 0u : i % 5 == 1 ? ~0u : (1u << (i % 3)) | (i % 2 ? 8u : 0u);
  RayMasks masks{rm.data()};
  for (Layout layout : {Layout::wide, Layout::binary}) {
    for (Packets p : {Packets::off, Packets::on}) {
      HostTracer t(Precision::single, 0, layout, p);
      t.set_scene(world.buffers());
      HitLists l = all_of(t, rays, SIZE_MAX, masks);
      ListCheck check = check_lists(oracle, rays, l, im, rm);
      INFO(layout_name(layout) << " packets " << packets_name(p) << ": " << check.summary());
      CHECK(check.ok());
      std::vector<RtHit> hits;
      std::vector<uint8_t> occ;
      t.closest(rays, hits, masks);
      t.occluded(rays, occ, masks);
      size_t differ = 0;
      for (size_t i = 0; i < rays.size(); ++i) {
        const bool any = l.counts[i] > 0;
        if (any != bool(occ[i]) || any != (hits[i].instance_id != RT_INVALID) ||
            (any && (hits[i].t != l.hits[l.first[i]].t || hits[i].instance_id != l.hits[l.first[i]].instance_id)))
          differ++;
        if (rm[i] == 0 && any) differ++;
      }
      CHECK(differ == 0);
      // one mask for the whole batch: packets may walk it
      std::vector<RtHit> one;
      t.closest(rays, one, RayMasks{nullptr, 2u});
      HitLists lone = all_of(t, rays, SIZE_MAX, RayMasks{nullptr, 2u});
      ListCheck c1 = check_lists(oracle, rays, lone, im, std::vector<uint32_t>(rays.size(), 2u));
      CHECK(c1.ok());
    }
  }
}

TEST_SUITE("opencl") {
TEST_CASE("queries: masks on the kernels: the host's answers bit for bit, and no mask code for a scene without masks") {
  World masked(instances_scene(true)), plain(instances_scene(false));
  std::vector<RtRay> rays = through_rays(masked, 2000, 13);
  std::vector<uint32_t> rm(rays.size());
  for (size_t i = 0; i < rays.size(); ++i) rm[i] = uint32_t(i * 2654435761u) & 7u;
  for (auto ctx : test::cl_contexts_or_skip()) {
    if (!test::bit_exact(*ctx)) continue;
    for (Layout layout : {Layout::wide, Layout::binary}) {
      HostTracer host(Precision::single, 0, layout);
      host.set_scene(masked.buffers());
      ClTracer dev(ctx, false, "trace.cl", {}, layout, Packets::automatic);
      dev.set_scene(masked.buffers());
      CHECK(dev.variant().masks);
      for (RayMasks m : {RayMasks{rm.data()}, RayMasks{nullptr, 1u}, RayMasks{}}) {
        std::vector<RtHit> a, b;
        std::vector<uint8_t> oa, ob;
        host.closest(rays, a, m);
        dev.closest(rays, b, m);
        host.occluded(rays, oa, m);
        dev.occluded(rays, ob, m);
        size_t differ = 0;
        for (size_t i = 0; i < rays.size(); ++i)
          if (a[i].t != b[i].t || a[i].instance_id != b[i].instance_id || a[i].prim_id != b[i].prim_id || oa[i] != ob[i])
            differ++;
        INFO(test::describe(*ctx) << " " << layout_name(layout) << (m.per_ray ? " per-ray masks" : " one mask"));
        CHECK(differ == 0);
        require_same(all_of(dev, rays, SIZE_MAX, m), all_of(host, rays, SIZE_MAX, m), "masked all hits");
      }
      ClTracer none(ctx, false, "trace.cl", {}, layout);
      none.set_scene(plain.buffers());
      std::vector<RtHit> h;
      none.closest(rays, h);
      CHECK(!none.variant().masks);
      CHECK(none.variant().describe().find("masks") == std::string::npos);
      // rays with masks on a scene without them: a ray of mask 0 sees nothing
      none.closest(rays, h, RayMasks{rm.data()});
      CHECK(none.variant().masks);
      size_t seen = 0;
      for (size_t i = 0; i < rays.size(); ++i) seen += rm[i] == 0 && h[i].instance_id != RT_INVALID;
      CHECK(seen == 0);
    }
  }
}
}

namespace {

/// Random points in a box around the world, with whether the oracle is sure of each:
/// `truth` where it is, and points within `margin` of the answer's boundary left out.
void sure_points(const test::Oracle& o, size_t count, uint32_t seed, std::vector<float>& pts, std::vector<uint8_t>& truth) {
  Aabb b = o.bounds();
  Vec3d lo{b.min.x, b.min.y, b.min.z}, hi{b.max.x, b.max.y, b.max.z};
  Vec3d pad = (hi - lo) * 0.1;
  std::mt19937 rng(seed);
  test::Uniform<double> u(0.0, 1.0);
  while (truth.size() < count) {
    Vec3d p{lo.x - pad.x + u(rng) * (hi.x - lo.x + 2 * pad.x), lo.y - pad.y + u(rng) * (hi.y - lo.y + 2 * pad.y),
            lo.z - pad.z + u(rng) * (hi.z - lo.z + 2 * pad.z)};
    bool sure = true, in = false;
    for (double w : o.winding_numbers(p)) {
      sure = sure && std::fabs(w - std::round(w)) < 0.1;  // else near a surface: either answer
      in = in || std::fabs(std::round(w)) >= 1;
    }
    if (!sure) continue;
    pts.insert(pts.end(), {float(p.x), float(p.y), float(p.z)});
    truth.push_back(in ? 1 : 0);
  }
}

}  // namespace

TEST_CASE("queries: contains agrees with the winding number on the bunny, the armadillo and overlapping closed shapes") {
  SceneDesc shapes;
  shapes.path = "closed shapes";
  shapes.meshes.push_back(test::uv_sphere({0, 0, 0}, 1.0, 48, 24));
  shapes.meshes.push_back(test::torus(1.0, 0.35, 64, 32));
  shapes.meshes.push_back(test::box_mesh({-1, -1, -1}, {1, 1, 1}, 4));
  shapes.frame_patterns.assign(3, "");
  for (int i = 0; i < 9; ++i) {
    Instance in;
    in.mesh = uint32_t(i % 3);
    in.world_from_object = Mat4::translate({1.2 * (i % 3), 1.2 * (i / 3), 0.3 * i}) *
                           Mat4::rotate({0.3, 1, 0.2}, 40.0 * i) * (i == 4 ? Mat4::scale({-1, 1, 1}) : Mat4());
    shapes.instances.push_back(in);
  }
  std::vector<std::pair<std::string, SceneDesc>> cases = {{"bunny", load_scene(test::cached_mesh("bunny.obj"))},
                                                          {"armadillo", load_scene(test::cached_mesh("armadillo.obj"))},
                                                          {"shapes", shapes}};
  for (auto& named : cases) {
    const std::string name = named.first;
    World world(named.second);
    test::Oracle oracle(world);
    std::vector<float> pts;
    std::vector<uint8_t> truth;
    sure_points(oracle, 400, 21, pts, truth);
    HostTracer host(Precision::single, 0, Layout::wide);
    host.set_scene(world.buffers());
    std::vector<uint8_t> inside(truth.size());
    contains_points(host, pts.data(), truth.size(), inside.data(), {});
    size_t wrong = 0, in = 0;
    for (size_t i = 0; i < truth.size(); ++i) wrong += inside[i] != truth[i], in += truth[i];
    INFO(name << ": " << wrong << " of " << truth.size() << " points wrong (" << in << " inside)");
    CHECK(wrong == 0);
    CHECK(in > truth.size() / 20);
  }
}

TEST_CASE("queries: rays in double precision far from the origin keep their digits on host:double") {
  Scene scene = Scene::load(test::cached_mesh("bunny.obj"));
  Device dbl("host:double");
  test::Oracle oracle(scene.impl().built("test"));
  // rays that reach the bunny 1e7 units from their origin: a float origin there is off by
  // about 0.5, a double one by about 1e-9
  std::mt19937 rng(2);
  test::Uniform<double> u(0.0, 1.0);
  const SceneInfo info = scene.info();
  std::vector<RayD> rays;
  for (int i = 0; i < 300; ++i) {
    double px = info.bounds_min[0] + u(rng) * (info.bounds_max[0] - info.bounds_min[0]);
    double py = info.bounds_min[1] + u(rng) * (info.bounds_max[1] - info.bounds_min[1]);
    double pz = info.bounds_max[2] + 0.01;
    double d[3] = {0.02 * (u(rng) - 0.5), 0.02 * (u(rng) - 0.5), -1.0};
    rays.push_back(RayD{{px - 1e7 * d[0], py - 1e7 * d[1], pz - 1e7 * d[2]}, 0.0, {d[0], d[1], d[2]}, INFINITY});
  }
  std::vector<HitD> hd(rays.size());
  dbl.closest(scene, rays.data(), rays.size(), hd.data());
  CHECK(dbl.name().find("double") != std::string::npos);
  size_t hits = 0, off = 0;
  double worst = 0;
  for (size_t i = 0; i < rays.size(); ++i) {
    // the oracle in double along the same double ray, shifted to start near the bunny (exact
    // in double: the origin moves by a multiple of the direction)
    const RayD& r = rays[i];
    const double s = 1e7 - 1.0;
    RtRay near{float(r.origin[0] + s * r.direction[0]), float(r.origin[1] + s * r.direction[1]),
               float(r.origin[2] + s * r.direction[2]), 0, float(r.direction[0]), float(r.direction[1]),
               float(r.direction[2]), INFINITY};
    test::OracleHit ref = oracle.closest(near);
    if (!ref.hit || hd[i].instance == kInvalidId) {
      off += ref.hit != (hd[i].instance != kInvalidId);
      continue;
    }
    hits++;
    worst = std::max(worst, std::fabs((hd[i].t - s) - ref.t));
  }
  INFO(hits << " hits, largest t error " << worst << " (the near ray's float rounding is about 1e-7)");
  CHECK(hits > 50);
  CHECK(off <= 2);  // rays within the float rounding of the near ray's origin of a silhouette
  CHECK(worst < 1e-5);
}

TEST_CASE("queries: host:double moves its rays with the instances' double matrices, far from the origin") {
  // A bunny placed 6.4e6 units out (a planet's radius in metres) at an offset a float cannot
  // hold (its nearest float is 0.2 away); float rays whose coordinates the float and double
  // walks read alike, so the difference is the instance matrix alone.
  Scene scene;
  SceneDesc bunny = load_scene(test::cached_mesh("bunny.obj"));
  const Mesh& m = bunny.meshes[0];
  std::vector<float> pos;
  for (const Vec3& p : m.positions) pos.insert(pos.end(), {p.x, p.y, p.z});
  const uint32_t mesh = scene.add_mesh(MeshArrays(pos.data(), m.positions.size(), m.indices.data(), m.triangle_count()));
  Matrix4 far = identity_matrix();
  far[3] = 6400000.3;
  scene.add_instance(mesh, far);
  scene.add_instance(mesh, identity_matrix());  // a second instance: the two-level walk
  scene.update();
  test::Oracle oracle(scene.impl().built("test"));
  std::mt19937 rng(3);
  test::Uniform<double> u(0.0, 1.0);
  std::vector<RtRay> rays;
  std::vector<RayD> exact;
  for (int i = 0; i < 400; ++i) {
    const float x = float(6400000.3 - 0.09 + 0.15 * u(rng)), y = float(0.03 + 0.15 * u(rng));
    rays.push_back(RtRay{x, y, 1.0f, 0.0f, 0.0f, 0.0f, -1.0f, INFINITY});
    exact.push_back(RayD{{x, y, 1.0}, 0.0, {0.0, 0.0, -1.0}, INFINITY});
  }
  std::vector<HitD> hd(rays.size());
  Device("host:double").closest(scene, exact.data(), exact.size(), hd.data());
  std::vector<Hit> hf = Device("host").closest(scene, std::vector<Ray>(reinterpret_cast<const Ray*>(rays.data()),
                                                                       reinterpret_cast<const Ray*>(rays.data()) + rays.size()));
  size_t hits = 0, differ = 0;
  double worst_double = 0, worst_float = 0;
  for (size_t i = 0; i < rays.size(); ++i) {
    test::OracleHit ref = oracle.closest(rays[i]);
    if (ref.hit != (hd[i].instance != kInvalidId)) {
      differ++;
      continue;
    }
    if (!ref.hit) continue;
    hits++;
    worst_double = std::max(worst_double, std::fabs(hd[i].t - ref.t));
    if (hf[i].instance != kInvalidId) worst_float = std::max(worst_float, std::fabs(double(hf[i].t) - ref.t));
  }
  INFO(hits << " hits; largest t error: host:double " << worst_double << ", host float " << worst_float);
  CHECK(hits > 100);
  CHECK(differ <= 2);  // rays within rounding of the silhouette
  CHECK(worst_double < 1e-6);
  MESSAGE("far instance: largest t error host:double " << worst_double << ", host float " << worst_float);
}
