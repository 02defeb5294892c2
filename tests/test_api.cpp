// The public C++ API (include/clrt/clrt.h): scenes from arrays answer like the same meshes
// from files, per-frame updates answer like scenes built afresh and like the double oracle,
// renders into the caller's buffer equal the renderer's image, devices keep no stale scene,
// and bad arguments throw clrt::Error with one line.
#include <doctest/doctest.h>

#include <clrt/clrt.h>

#include <cmath>
#include <cstring>
#include <random>

#include "api/api_impl.h"
#include "device_util.h"
#include "mesh_gen.h"
#include "oracle.h"
#include "scene/scene.h"

using namespace clrt;

namespace {

/// The arrays of an internal mesh, as a caller would hold them (per-vertex attributes dropped).
struct Arrays {
  std::vector<float> positions;
  std::vector<uint32_t> indices;
  MeshArrays view() const {
    MeshArrays a;
    a.positions = positions.data(), a.vertex_count = positions.size() / 3;
    a.indices = indices.data(), a.triangle_count = indices.size() / 3;
    return a;
  }
};

Arrays arrays_of(const Mesh& m) {
  Arrays a;
  for (const Vec3& p : m.positions) a.positions.insert(a.positions.end(), {p.x, p.y, p.z});
  a.indices = m.indices;
  return a;
}

Matrix4 matrix(const Mat4& m) { return m.m; }

/// The device specs to run on: host, and the OpenCL device where there is one.
std::vector<std::string> device_specs() {
  std::vector<std::string> specs = {"host"};
  test::cl_context_or_skip();
  specs.push_back("cl");
  return specs;
}

std::vector<Ray> to_rays(const std::vector<RtRay>& r) {
  std::vector<Ray> out(r.size());
  std::memcpy(out.data(), r.data(), r.size() * sizeof(Ray));
  return out;
}

/// Index of the first hit whose bytes differ, or -1.
long first_difference(const std::vector<Hit>& a, const std::vector<Hit>& b) {
  if (a.size() != b.size()) return 0;
  for (size_t i = 0; i < a.size(); ++i)
    if (std::memcmp(&a[i], &b[i], sizeof(Hit)) != 0) return long(i);
  return -1;
}

std::string describe(const std::vector<Hit>& a, const std::vector<Hit>& b, long i) {
  if (i < 0) return "";
  return "ray " + std::to_string(i) + ": t " + std::to_string(a[size_t(i)].t) + " vs " + std::to_string(b[size_t(i)].t) +
         ", ids (" + std::to_string(a[size_t(i)].instance) + ", " + std::to_string(a[size_t(i)].primitive) + ") vs (" +
         std::to_string(b[size_t(i)].instance) + ", " + std::to_string(b[size_t(i)].primitive) + ")";
}

/// The world-space box of an internal scene (for test rays).
Aabb bounds_of(const Scene& s) { return s.impl().world->scene().world_bounds(); }

/// The scene's hits compared with the double oracle on the same world.
void check_oracle(const Scene& scene, const std::vector<RtRay>& rays, const std::vector<Hit>& hits,
                  const std::string& what) {
  const World& w = *scene.impl().world;
  std::vector<Mat4> wfo;
  for (size_t i = 0; i < w.scene().instances.size(); ++i) wfo.push_back(w.world_from_object(i));
  test::Oracle oracle(w.scene(), wfo);
  std::vector<RtHit> rt(hits.size());
  for (size_t i = 0; i < hits.size(); ++i)
    rt[i] = RtHit{hits[i].t, hits[i].u, hits[i].v, hits[i].instance, hits[i].primitive, 0, 0, 0};
  test::Comparison c = test::compare_with_oracle(oracle, rays, rt);
  CHECK_MESSAGE(c.ok(), what << ": " << c.summary());
}

}  // namespace

TEST_CASE("api: a mesh given as arrays answers like the same mesh loaded from OBJ, bit for bit" * doctest::test_suite("opencl")) {
  const std::string path = test::cached_mesh("bunny.obj");
  Scene file = Scene::load(path);
  Mesh mesh = load_obj(path, "bunny");
  Arrays a = arrays_of(mesh);
  Scene mem;
  mem.add_instance(mem.add_mesh(a.view()));
  mem.update();
  std::vector<Ray> rays = camera_rays(file, 96, 72);
  std::vector<RtRay> mix = test::test_rays(mesh, mesh.bounds(), 3000, 5);
  std::vector<Ray> more = to_rays(mix);
  rays.insert(rays.end(), more.begin(), more.end());
  // The same framing camera and default light as the OBJ: the camera rays are the same too.
  std::vector<Ray> mem_camera = camera_rays(mem, 96, 72);
  CHECK(std::memcmp(mem_camera.data(), rays.data(), mem_camera.size() * sizeof(Ray)) == 0);
  for (const std::string& spec : device_specs()) {
    Device d(spec);
    std::vector<Hit> want = d.closest(file, rays), got = d.closest(mem, rays);
    long at = first_difference(want, got);
    CHECK_MESSAGE(at < 0, spec << ": arrays and OBJ differ at " << describe(want, got, at));
    CHECK_MESSAGE(d.any(file, rays) == d.any(mem, rays), spec << ": any-hit answers differ");
    // The structure-of-arrays output holds the same values.
    std::vector<float> t(rays.size()), u(rays.size()), v(rays.size());
    std::vector<uint32_t> inst(rays.size()), prim(rays.size());
    d.closest(mem, rays.data(), rays.size(), HitArrays{t.data(), u.data(), v.data(), inst.data(), prim.data()});
    std::vector<Hit> soa(rays.size());
    for (size_t i = 0; i < rays.size(); ++i) soa[i] = Hit{t[i], u[i], v[i], inst[i], prim[i]};
    long soa_at = first_difference(want, soa);
    CHECK_MESSAGE(soa_at < 0, spec << ": HitArrays differ from Hit records at " << describe(want, soa, soa_at));
  }
}

TEST_CASE("api: instances, per-frame transforms and vertices: the same hits as a scene built afresh, and the oracle's" * doctest::test_suite("opencl")) {
  Mesh sphere = test::uv_sphere({0, 0, 0}, 1, 24, 16);
  Mesh box = test::box_mesh({-1, -1, -1}, {1, 1, 1}, 4);
  Arrays sa = arrays_of(sphere), ba = arrays_of(box);
  std::mt19937 rng(11);
  test::Uniform<double> u(-6, 6);
  auto placement = [&](int i) {
    return Mat4::translate({u(rng), u(rng), u(rng)}) * Mat4::rotate({1, 2, 3}, 37.0 * i) *
           Mat4::scale({0.5 + 0.1 * i, 1, i % 3 == 0 ? -0.7 : 0.7});  // mirrored ones too
  };
  std::vector<Mat4> start, moved;
  for (int i = 0; i < 12; ++i) start.push_back(placement(i));
  for (int i = 0; i < 12; ++i) moved.push_back(i % 2 ? placement(i + 20) : start[size_t(i)]);
  // The sphere squashed and shifted: a deformation the refit follows.
  Arrays squashed = sa;
  for (size_t v = 0; v < squashed.positions.size(); v += 3) squashed.positions[v + 1] *= 0.4f, squashed.positions[v] += 0.3f;

  auto build = [&](const std::vector<Mat4>& m, const Arrays& s) {
    Scene scene;
    uint32_t a = scene.add_mesh(s.view()), b = scene.add_mesh(ba.view());
    for (size_t i = 0; i < m.size(); ++i) scene.add_instance(i % 2 ? a : b, matrix(m[i]), Material{{0.5, 0.5, 0.5}, 0});
    scene.update();
    return scene;
  };
  Scene scene = build(start, sa);
  Aabb bounds = bounds_of(scene);
  std::vector<RtRay> rt = test::test_rays(box, bounds, 4000, 3);
  std::vector<Ray> rays = to_rays(rt);
  for (const std::string& spec : device_specs()) {
    Device d(spec);
    check_oracle(scene, rt, d.closest(scene, rays), spec + " first frame");
  }
  for (size_t i = 1; i < moved.size(); i += 2) scene.set_transform(uint32_t(i), matrix(moved[i]));
  scene.set_vertices(0, squashed.positions.data(), squashed.positions.size() / 3);
  CHECK(scene.pending());
  Device host("host");
  CHECK_THROWS_WITH_AS(host.closest(scene, rays), doctest::Contains("call update() first"), Error);
  FrameTimings ft = scene.update();
  CHECK(ft.refits == 1);
  CHECK(!scene.pending());
  Scene fresh = build(moved, squashed);
  for (const std::string& spec : device_specs()) {
    Device d(spec);
    std::vector<Hit> got = d.closest(scene, rays);
    check_oracle(scene, rt, got, spec + " after the update");
    // The refit tree differs from a fresh build, so compare hit/miss and t only where both are
    // unambiguous: the oracle check above holds each to the exact answer.
    std::vector<Hit> want = d.closest(fresh, rays);
    size_t differ = 0;
    for (size_t i = 0; i < got.size(); ++i)
      differ += (got[i].instance == kInvalidId) != (want[i].instance == kInvalidId);
    CHECK_MESSAGE(differ <= got.size() / 1000, spec << ": " << differ << " rays hit in one and miss in the other");
  }
}

TEST_CASE("api: one device over several scenes and rebuilds traces each scene's current state" * doctest::test_suite("opencl")) {
  Mesh sphere = test::uv_sphere({0, 0, 0}, 1, 16, 12);
  Arrays sa = arrays_of(sphere);
  Scene a, b;
  a.add_instance(a.add_mesh(sa.view()));
  b.add_instance(b.add_mesh(sa.view()), matrix(Mat4::translate({0.5, 0, 0})));
  a.update(), b.update();
  std::vector<RtRay> rt = test::test_rays(sphere, bounds_of(b), 2000, 8);
  std::vector<Ray> rays = to_rays(rt);
  for (const std::string& spec : device_specs()) {
    Device shared(spec);
    std::vector<Hit> a1 = shared.closest(a, rays), b1 = shared.closest(b, rays), a2 = shared.closest(a, rays);
    CHECK_MESSAGE(first_difference(a1, Device(spec).closest(a, rays)) < 0, spec << ": scene a through a shared device");
    CHECK_MESSAGE(first_difference(b1, Device(spec).closest(b, rays)) < 0, spec << ": scene b after scene a");
    CHECK_MESSAGE(first_difference(a1, a2) < 0, spec << ": scene a again after scene b");
    // A structural change rebuilds the world (possibly at the same address): not the old buffers.
    a.add_instance(0, matrix(Mat4::translate({0, 3, 0})));
    a.update();
    std::vector<Hit> a3 = shared.closest(a, rays);
    CHECK_MESSAGE(first_difference(a3, Device(spec).closest(a, rays)) < 0, spec << ": scene a after a rebuild");
    check_oracle(a, rt, a3, spec + " rebuilt scene");
  }
}

TEST_CASE("api: renders into the caller's buffer equal the renderer's image, and the sRGB ones its encoding" * doctest::test_suite("opencl")) {
  Scene scene = Scene::load(std::string(CLRT_SOURCE_DIR) + "/assets/scenes/default.json");
  RenderOptions o;
  o.width = 48, o.height = 32, o.spp = 2;
  for (const std::string& spec : device_specs()) {
    Device d(spec);
    std::vector<float> rgb(size_t(o.width) * o.height * 3);
    RenderStats st = d.render(scene, o, rgb.data());
    CHECK(st.primary_rays == size_t(o.width) * o.height * 2);
    RenderStats ref_st;
    Image ref = render(*scene.impl().world, *d.impl().tracer, o, ref_st);
    CHECK_MESSAGE(std::memcmp(ref.rgb.data(), rgb.data(), rgb.size() * sizeof(float)) == 0, spec);
    std::vector<uint8_t> srgb(rgb.size());
    d.render_srgb8(scene, o, srgb.data());
    CHECK_MESSAGE(to_srgb8(ref).rgb == srgb, spec);
    // A tile fills a buffer of the tile's size with the whole image's pixels.
    RenderOptions t = o;
    t.tile = PixelRect{8, 4, 16, 8};
    std::vector<float> tile(size_t(16) * 8 * 3);
    d.render(scene, t, tile.data());
    bool same = true;
    for (int y = 0; y < 8; ++y)
      same = same && std::memcmp(&tile[size_t(y) * 16 * 3], &rgb[(size_t(y + 4) * o.width + 8) * 3], 16 * 3 * sizeof(float)) == 0;
    CHECK_MESSAGE(same, spec << ": the tile is not the whole image's pixels");
    // into a vector (clrt render's path): the renderer's image, sized to the region
    std::vector<float> moved(7, 1.0f);
    d.render(scene, t, moved);
    CHECK_MESSAGE(moved == tile, spec << ": the vector overload differs from the buffer's");
  }
}

TEST_CASE("api: bad arguments throw clrt::Error with one line naming what is wrong") {
  const float tri[] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
  const uint32_t ok[] = {0, 1, 2}, out_of_range[] = {0, 1, 3};
  const float nan_tri[] = {0, 0, 0, NAN, 0, 0, 0, 1, 0};
  auto one_line = [](const std::function<void()>& f, const std::string& part) {
    try {
      f();
      FAIL_CHECK("no error; expected one naming '" << part << "'");
    } catch (const Error& e) {
      std::string m = e.what();
      CHECK_MESSAGE(m.find('\n') == std::string::npos, m);
      CHECK_MESSAGE(m.find(part) != std::string::npos, "'" << m << "' does not name '" << part << "'");
    }
  };
  Scene s;
  one_line([&] { s.add_mesh(MeshArrays{tri, 3, out_of_range, 1}); }, "vertex index 3");
  one_line([&] { s.add_mesh(MeshArrays{nan_tri, 3, ok, 1}); }, "not finite");
  one_line([&] { s.add_mesh(MeshArrays{tri, 3, ok, 0}); }, "no triangles");
  one_line([&] { s.add_mesh(MeshArrays{nullptr, 0, ok, 1}); }, "no vertices");
  uint32_t m = s.add_mesh(MeshArrays{tri, 3, ok, 1});
  Matrix4 singular = identity_matrix();
  singular[5] = 0;
  Matrix4 nan_m = identity_matrix();
  nan_m[3] = NAN;
  one_line([&] { s.add_instance(m, singular); }, "instances[0]");
  one_line([&] { s.add_instance(m, nan_m); }, "instances[0]");
  one_line([&] { s.add_instance(5); }, "mesh 5 does not exist");
  one_line([&] { s.add_instance(m, identity_matrix(), Material{{0.5, -1, 0}, 0}); }, "color");
  one_line([&] { s.add_instance(m, identity_matrix(), Material{{0.5, 0.5, 0.5}, 2}); }, "mirror");
  s.add_instance(m);
  Device host("host");
  one_line([&] { host.closest(s, std::vector<Ray>(1)); }, "update() first");
  s.update();
  one_line([&] { s.set_vertices(m, tri, 2); }, "2 vertices given, the mesh has 3");
  one_line([&] { s.set_transform(4, identity_matrix()); }, "no such instance");
  one_line([&] { s.set_camera({0, 0, 0}, {0, 0, 0}, {0, 1, 0}, 45); }, "camera");
  // Refused additions to a built scene leave it built (no update needed to trace it again).
  one_line([&] { s.add_instance(5); }, "mesh 5 does not exist");
  one_line([&] { s.add_mesh(MeshArrays{tri, 3, out_of_range, 1}); }, "vertex index 3");
  one_line([&] { s.add_point_light({0, 0, NAN}, {1, 1, 1}); }, "light");
  CHECK(!s.pending());
  one_line([&] { Device("gpu9"); }, "gpu9");
  one_line([&] { Scene::load("/nonexistent/scene.json"); }, "/nonexistent/scene.json");
  one_line([&] { read_ray_file("/nonexistent/rays.bin"); }, "/nonexistent/rays.bin");
  // A failed call leaves the scene as it was: it still traces.
  std::vector<Hit> h = host.closest(s, std::vector<Ray>{Ray{{0.2f, 0.2f, 1}, 0, {0, 0, -1}, INFINITY}});
  CHECK(h[0].instance == 0);
  CHECK(std::fabs(h[0].t - 1.0f) < 1e-6f);
}
