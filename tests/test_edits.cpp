// Scene edits through the public API: every kind of edit gives the hits and the renders of a
// scene built afresh with the edit, bit for bit, on the host and on the OpenCL device; and each
// costs what it changes, counted: the BLASes refit or rebuilt, the TLAS rebuilds, and the
// buffers a device uploads.
#include <doctest/doctest.h>

#include <clrt/clrt.h>

#include <cstring>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "api/api_impl.h"
#include "device_util.h"
#include "mesh_gen.h"
#include "trace/cl_tracer.h"

using namespace clrt;

namespace {

/// What the test scenes are made of, as a caller would hold it.
struct SceneSpec {
  struct MeshSpec {
    std::vector<float> positions;
    std::vector<uint32_t> indices;
  };
  struct InstanceSpec {
    uint32_t mesh;
    Matrix4 world_from_object;
    Material material;
  };
  std::vector<MeshSpec> meshes;
  std::vector<InstanceSpec> instances;
  Double3 eye{0, 2, 12}, target{0, 0, 0}, up{0, 1, 0};
  double fov_y = 40;
  std::vector<std::pair<Double3, Double3>> lights;  ///< point lights: position, intensity
  Double3 sky_top{0.5, 0.7, 0.9}, sky_bottom{0.9, 0.9, 0.9};
};

SceneSpec::MeshSpec mesh_spec(const Mesh& m) {
  SceneSpec::MeshSpec s;
  for (const Vec3& p : m.positions) s.positions.insert(s.positions.end(), {p.x, p.y, p.z});
  s.indices = m.indices;
  return s;
}

MeshArrays arrays(const SceneSpec::MeshSpec& m) {
  MeshArrays a;
  a.positions = m.positions.data(), a.vertex_count = m.positions.size() / 3;
  a.indices = m.indices.data(), a.triangle_count = m.indices.size() / 3;
  return a;
}

Matrix4 placed(double x, double y, double z, double scale) {
  return (Mat4::translate({x, y, z}) * Mat4::scale({scale, scale, scale})).m;
}

/// Two meshes, four instances (one a half mirror), a camera, two lights and a sky.
SceneSpec base_spec() {
  SceneSpec s;
  s.meshes.push_back(mesh_spec(test::uv_sphere({0, 0, 0}, 1, 24, 16)));
  s.meshes.push_back(mesh_spec(test::box_mesh({-1, -1, -1}, {1, 1, 1}, 4)));
  s.instances.push_back({0, placed(-2.5, 0, 0, 1), Material{{0.8, 0.3, 0.2}, 0}});
  s.instances.push_back({1, placed(2.5, 0, 0, 1.2), Material{{0.2, 0.6, 0.8}, 0.5}});
  s.instances.push_back({0, placed(0, 0, -3, 1.5), Material{{0.7, 0.7, 0.7}, 0}});
  s.instances.push_back({1, placed(0, -6, 0, 5), Material{{0.9, 0.9, 0.9}, 0}});
  s.lights.push_back({{4, 8, 6}, {60, 60, 60}});
  s.lights.push_back({{-6, 5, 2}, {20, 30, 40}});
  return s;
}

/// The scene built afresh from a spec, in one update().
Scene build(const SceneSpec& s) {
  Scene scene;
  for (const SceneSpec::MeshSpec& m : s.meshes) scene.add_mesh(arrays(m));
  for (const SceneSpec::InstanceSpec& i : s.instances) scene.add_instance(i.mesh, i.world_from_object, i.material);
  scene.set_camera(s.eye, s.target, s.up, s.fov_y);
  for (const auto& l : s.lights) scene.add_point_light(l.first, l.second);
  scene.set_sky(s.sky_top, s.sky_bottom);
  scene.update();
  return scene;
}

/// An edit: how it changes the spec, and the same change made on a live scene.
struct Edit {
  const char* name;
  std::function<void(SceneSpec&)> on_spec;
  std::function<void(Scene&, const SceneSpec&)> on_scene;
};

std::vector<Edit> edits() {
  std::vector<Edit> e;
  e.push_back({"camera", [](SceneSpec& s) { s.eye = {3, 4, 10}, s.target = {0.5, -0.5, 0}, s.fov_y = 55; },
               [](Scene& sc, const SceneSpec& s) { sc.set_camera(s.eye, s.target, s.up, s.fov_y); }});
  e.push_back({"light", [](SceneSpec& s) { s.lights.push_back({{0, 6, 8}, {10, 5, 5}}); },
               [](Scene& sc, const SceneSpec& s) { sc.add_point_light(s.lights.back().first, s.lights.back().second); }});
  e.push_back({"sky", [](SceneSpec& s) { s.sky_top = {0.1, 0.1, 0.3}, s.sky_bottom = {0.4, 0.2, 0.1}; },
               [](Scene& sc, const SceneSpec& s) { sc.set_sky(s.sky_top, s.sky_bottom); }});
  e.push_back({"material", [](SceneSpec& s) { s.instances[2].material = Material{{0.1, 0.9, 0.2}, 0.7}; },
               [](Scene& sc, const SceneSpec& s) { sc.set_material(2, s.instances[2].material); }});
  e.push_back({"transform", [](SceneSpec& s) { s.instances[0].world_from_object = placed(-1.5, 1, 1, 0.8); },
               [](Scene& sc, const SceneSpec& s) { sc.set_transform(0, s.instances[0].world_from_object); }});
  e.push_back({"vertices",
               [](SceneSpec& s) {
                 std::vector<float>& p = s.meshes[0].positions;
                 for (size_t v = 0; v < p.size(); v += 3) p[v + 1] *= 1.0f + 0.3f * p[v];  // a bulge along x
               },
               [](Scene& sc, const SceneSpec& s) {
                 sc.set_vertices(0, s.meshes[0].positions.data(), s.meshes[0].positions.size() / 3);
               }});
  e.push_back({"added mesh",
               [](SceneSpec& s) {
                 s.meshes.push_back(mesh_spec(test::uv_sphere({0, 0, 0}, 0.5, 12, 8)));
                 s.instances.push_back({2, placed(1, 2, 2, 1), Material{{1, 1, 0}, 0}});
               },
               [](Scene& sc, const SceneSpec& s) {
                 sc.add_mesh(arrays(s.meshes[2]));
                 sc.add_instance(2, s.instances.back().world_from_object, s.instances.back().material);
               }});
  e.push_back({"added instance",
               [](SceneSpec& s) { s.instances.push_back({1, placed(-1, 2.5, 1, 0.6), Material{{0.5, 0.2, 0.9}, 0}}); },
               [](Scene& sc, const SceneSpec& s) {
                 sc.add_instance(1, s.instances.back().world_from_object, s.instances.back().material);
               }});
  return e;
}

/// Camera rays of the scene plus rays across its box from outside.
std::vector<Ray> probe_rays(const Scene& scene) {
  std::vector<Ray> rays = camera_rays(scene, 64, 36);
  for (int i = 0; i < 400; ++i) {
    float a = 0.0157f * float(i);
    rays.push_back(Ray{{20 * std::cos(a), 1.5f * std::sin(3 * a), 20 * std::sin(a)}, 0,
                       {-std::cos(a), -0.05f, -std::sin(a)}, 1e30f});
  }
  return rays;
}

std::vector<float> render(Device& d, const Scene& scene) {
  RenderOptions o;
  o.width = 96, o.height = 54, o.spp = 2;
  std::vector<float> rgb(3 * size_t(o.width) * size_t(o.height));
  d.render(scene, o, rgb.data());
  return rgb;
}

/// The first index where two arrays' bytes differ, or -1.
template <typename T>
long first_difference(const std::vector<T>& a, const std::vector<T>& b) {
  if (a.size() != b.size()) return 0;
  for (size_t i = 0; i < a.size(); ++i)
    if (std::memcmp(&a[i], &b[i], sizeof(T)) != 0) return long(i);
  return -1;
}

std::vector<std::string> device_specs() {
  test::cl_context_or_skip();
  return {"host", "cl"};
}

/// The device's OpenCL context (the renderer's program shares it).
ClContext& context_of(Device& d) { return dynamic_cast<ClTracer&>(*d.impl().tracer).context(); }

/// What a device uploaded between two readings of its counts.
std::map<std::string, size_t> uploads_since(const std::map<std::string, size_t>& before, ClContext& c) {
  std::map<std::string, size_t> d;
  for (const auto& [what, n] : c.upload_counts()) {
    auto it = before.find(what);
    size_t was = it == before.end() ? 0 : it->second;
    if (n > was) d[what] = n - was;
  }
  return d;
}

std::string list(const std::map<std::string, size_t>& m) {
  std::string s;
  for (const auto& [what, n] : m) s += (s.empty() ? "" : ", ") + what + " x" + std::to_string(n);
  return s.empty() ? "nothing" : s;
}

}  // namespace

TEST_CASE("edits: each kind gives the hits and renders of the edited scene built afresh, bit for bit (host, device)" *
          doctest::test_suite("opencl")) {
  for (const std::string& spec : device_specs())
    for (const Edit& edit : edits()) {
      INFO(spec << ", " << edit.name);
      SceneSpec s = base_spec();
      Scene live = build(s);
      Device device(spec);
      // The device has traced and rendered the scene before the edit: what it keeps must follow.
      std::vector<Ray> before_rays = probe_rays(live);
      device.closest(live, before_rays);
      render(device, live);
      edit.on_spec(s);
      edit.on_scene(live, s);
      live.update();
      Scene fresh = build(s);
      std::vector<Ray> rays = probe_rays(fresh);
      std::vector<Ray> live_rays = probe_rays(live);
      REQUIRE_MESSAGE(first_difference(rays, live_rays) < 0, "the camera rays differ: the cameras differ");
      Device other(spec);
      std::vector<Hit> want = other.closest(fresh, rays), got = device.closest(live, rays);
      long at = first_difference(want, got);
      CHECK_MESSAGE(at < 0, "hit " << at << " differs from the fresh scene's");
      CHECK_MESSAGE(other.any(fresh, rays) == device.any(live, rays), "any-hit answers differ");
      std::vector<float> a = render(other, fresh), b = render(device, live);
      long px = first_difference(a, b);
      CHECK_MESSAGE(px < 0, "render value " << px << " (pixel " << px / 3 << ") differs from the fresh scene's: "
                                            << (px >= 0 ? b[size_t(px)] : 0) << " vs " << (px >= 0 ? a[size_t(px)] : 0));
    }
}

TEST_CASE("edits: a one-mesh world traces its BLAS's own arrays, no copy, through a refit, a rebuild and an added mesh" *
          doctest::test_suite("opencl")) {
  SceneSpec s;
  s.meshes.push_back(mesh_spec(test::uv_sphere({0, 0, 0}, 1, 24, 16)));
  s.instances.push_back({0, placed(-1.5, 0, 0, 1), Material{{0.8, 0.3, 0.2}, 0}});
  s.instances.push_back({0, placed(1.5, 0.5, -1, 1.2), Material{{0.2, 0.6, 0.8}, 0}});
  Scene live = build(s);
  test::cl_context_or_skip();
  Device host("host"), cl("cl");
  // Every device answers as a scene built afresh from the spec (a copy left stale, or a borrow
  // left pointing at a rebuilt BLAS's old arrays, would not).
  auto same_as_fresh = [&](const char* step) {
    INFO(step);
    Scene fresh = build(s);
    std::vector<Ray> rays = probe_rays(fresh);
    std::vector<Hit> want = Device("host").closest(fresh, rays);
    CHECK_MESSAGE(first_difference(want, host.closest(live, rays)) < 0, "host hits differ from the fresh scene's");
    CHECK_MESSAGE(first_difference(want, cl.closest(live, rays)) < 0, "device hits differ from the fresh scene's");
  };
  auto borrowed = [&] {
    const World& w = *live.impl().world;
    const SceneBuffers& b = w.buffers();
    const Blas& blas = w.blases()[0];
    return b.nodes.borrowed() && b.nodes.data() == blas.nodes().data() && b.tris.data() == blas.triangles().data() &&
           b.wide_nodes.data() == blas.wide().nodes.data() && b.packets.data() == blas.wide().packets.data() &&
           b.packets.size() == blas.wide().packets.size();
  };
  CHECK(borrowed());
  same_as_fresh("built");
  std::vector<float>& p = s.meshes[0].positions;
  for (size_t v = 0; v < p.size(); v += 3) p[v + 1] *= 1.0f + 0.3f * p[v];  // a bulge: refit
  live.set_vertices(0, p.data(), p.size() / 3);
  FrameTimings ft = live.update();
  CHECK(ft.refits == 1);
  CHECK(ft.rebuilds == 0);
  CHECK(borrowed());
  same_as_fresh("refit");
  for (size_t v = 0; v < p.size(); ++v) p[v] = float((v * 7919) % 1009) / 300.0f - 1.6f;  // scrambled: rebuilt
  live.set_vertices(0, p.data(), p.size() / 3);
  ft = live.update();
  CHECK(ft.rebuilds == 1);
  CHECK(borrowed());
  same_as_fresh("rebuilt");
  s.meshes.push_back(mesh_spec(test::box_mesh({-1, -1, -1}, {1, 1, 1}, 4)));
  s.instances.push_back({1, placed(0, -3, 0, 2), Material{{0.9, 0.9, 0.9}, 0}});
  live.add_mesh(arrays(s.meshes[1]));
  live.add_instance(1, s.instances.back().world_from_object, s.instances.back().material);
  live.update();
  CHECK_FALSE(live.impl().world->buffers().nodes.borrowed());  // two meshes: one flattened copy
  same_as_fresh("added mesh");
}

TEST_CASE("edits: the camera, lights, sky and materials do no BVH work, a transform or an added instance rebuilds the TLAS alone, vertices refit their BLAS, and an added mesh builds its BLAS alone") {
  SceneSpec s = base_spec();
  Scene scene = build(s);
  const World& w = *scene.impl().world;
  auto versions = [&] { return std::make_pair(w.buffers().blas_version, w.buffers().tlas_version); };
  for (const Edit& edit : edits()) {
    if (std::string(edit.name).rfind("added", 0) == 0) continue;  // structural: a new build, below
    INFO(edit.name);
    auto before = versions();
    edit.on_spec(s);
    edit.on_scene(scene, s);
    bool shading = std::string(edit.name) != "transform" && std::string(edit.name) != "vertices";
    CHECK_MESSAGE(scene.pending() == !shading, "shading edits apply at once; others at update()");
    FrameTimings ft = scene.update();
    CHECK(&w == scene.impl().world.get());  // the same world: nothing was rebuilt from the description
    CHECK(ft.rebuilds == 0);
    CHECK(ft.refits == (std::string(edit.name) == "vertices" ? 1u : 0u));
    auto after = versions();
    CHECK_MESSAGE((after.second != before.second) == !shading, "the TLAS was rebuilt: " << (after.second != before.second));
    CHECK_MESSAGE((after.first != before.first) == (std::string(edit.name) == "vertices"), "BLAS arrays changed");
    if (shading) CHECK(ft.tlas_ms == 0);
  }
  // An added instance: the TLAS alone. An added mesh: its BLAS alone, appended to the others'
  // arrays, which keep their contents; then the TLAS.
  const SceneBuffers& b = w.buffers();
  const BigVector<RtWideNode> wide_before(b.wide_nodes.begin(), b.wide_nodes.end());
  const BigVector<RtTriPacket> packets_before(b.packets.begin(), b.packets.end());
  for (const char* what : {"added instance", "added mesh"}) {
    INFO(what);
    auto before = versions();
    const bool mesh = std::string(what) == "added mesh";
    if (mesh) scene.add_mesh(arrays(mesh_spec(test::uv_sphere({0, 0, 0}, 0.5, 12, 8))));
    scene.add_instance(mesh ? 2 : 0, placed(0, 3, 0, 0.5));
    CHECK(scene.pending());
    FrameTimings ft = scene.update();
    CHECK(&w == scene.impl().world.get());
    CHECK(ft.refits == 0);
    CHECK(ft.rebuilds == (mesh ? 1u : 0u));
    auto after = versions();
    CHECK(after.second != before.second);
    CHECK_MESSAGE((after.first != before.first) == mesh, "BLAS arrays changed");
  }
  REQUIRE(w.blases().size() == 3);
  CHECK(b.wide_nodes.size() == wide_before.size() + w.blases()[2].wide().nodes.size());
  CHECK(std::memcmp(b.wide_nodes.data(), wide_before.data(), wide_before.size() * sizeof(RtWideNode)) == 0);
  CHECK(std::memcmp(b.packets.data(), packets_before.data(), packets_before.size() * sizeof(RtTriPacket)) == 0);
}

TEST_CASE("edits: a device uploads what an edit changed, and nothing for a camera move" * doctest::test_suite("opencl")) {
  test::cl_context_or_skip();
  SceneSpec s = base_spec();
  Scene scene = build(s);
  Device device("cl");
  std::vector<Ray> rays = probe_rays(scene);
  render(device, scene);
  device.closest(scene, rays);
  ClContext& cl = context_of(device);
  // One copy of the BVH arrays for the trace and the render programs.
  for (const char* what : {"wide BLAS nodes", "triangle packets", "triangles", "wide TLAS nodes", "instances"})
    CHECK_MESSAGE(cl.upload_counts().at(what) == 1, what << " uploaded " << cl.upload_counts().at(what) << " times");
  // A render uploads its camera and shading constants (sky, light count, sample weights) every
  // time: 64 and 64 bytes. Everything else only when it changed.
  const std::map<std::string, size_t> per_render = {{"camera", 1}, {"shading constants", 1}};
  auto expect = [&](const char* what, const std::map<std::string, size_t>& want, const std::function<void()>& edit) {
    std::map<std::string, size_t> before = cl.upload_counts();
    edit();
    scene.update();
    render(device, scene);
    device.closest(scene, rays);
    std::map<std::string, size_t> got = uploads_since(before, cl);
    CHECK_MESSAGE(got == want, what << ": uploaded " << list(got) << ", expected " << list(want));
  };
  expect("nothing", per_render, [] {});
  SceneSpec t = s;
  for (const Edit& e : edits()) e.on_spec(t);  // the edited values (only the ones used below)
  expect("camera", per_render, [&] { scene.set_camera(t.eye, t.target, t.up, t.fov_y); });
  expect("sky", per_render, [&] { scene.set_sky(t.sky_top, t.sky_bottom); });
  std::map<std::string, size_t> lights = per_render;
  lights["lights"] = 1;
  expect("light", lights, [&] { scene.add_point_light({0, 6, 8}, {10, 5, 5}); });
  std::map<std::string, size_t> material = per_render;
  material["materials"] = 1;
  expect("material", material, [&] { scene.set_material(2, Material{{0.1, 0.9, 0.2}, 0.7}); });
  // A transform: the TLAS and the instance records (which the trace and the render programs
  // share), and the per-slot transforms and materials (their order follows the TLAS).
  std::map<std::string, size_t> transform = per_render;
  transform["wide TLAS nodes"] = 1, transform["instances"] = 1;
  transform["instance transforms"] = 1, transform["materials"] = 1;
  expect("transform", transform, [&] { scene.set_transform(0, placed(-1.5, 1, 1, 0.8)); });
  // An added instance: what a transform uploads. An added mesh: the BLAS arrays too (they grew),
  // and the shading attributes and lights, which follow the BLAS arrays; no texture (none).
  expect("added instance", transform, [&] { scene.add_instance(1, placed(-1, 2.5, 1, 0.6)); });
  std::map<std::string, size_t> mesh = transform;
  mesh["wide BLAS nodes"] = 1, mesh["triangle packets"] = 1, mesh["triangles"] = 1;
  mesh["attributes"] = 1, mesh["lights"] = 1;
  expect("added mesh", mesh, [&] {
    scene.add_mesh(arrays(mesh_spec(test::uv_sphere({0, 0, 0}, 0.5, 12, 8))));
    scene.add_instance(2, placed(1, 2, 2, 1));
  });
}
