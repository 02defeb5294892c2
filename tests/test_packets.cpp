// The packet walk (kernels/rt_trace_packet.h) against the single-ray wide walk, ray by ray and
// bit for bit: every field of every hit record (t, u, v, ids, triangle and instance slots, step
// counts) and every occlusion answer, on the real meshes, the anchor scenes, mirrored and
// sheared instances and hostile rays; and which batches the automatic mode walks as packets.
#include <doctest/doctest.h>

#include <cmath>
#include <cstring>
#include <random>

#include "bench/bench_rays.h"
#include "device_util.h"
#include "trace/cl_tracer.h"
#include "mesh_gen.h"
#include "oracle.h"
#include "render/render.h"
#include "trace/host_tracer.h"
#include "trace/walk.h"

using namespace clrt;

namespace {

/// Rays that test the packet walk's edges: consecutive rays in different octants, directions
/// with -0 and +0 components (same octant, different near planes), axis-aligned rays, invalid
/// rays (NaN, infinite, zero direction, tmin > tmax) among valid ones, and an odd count.
std::vector<RtRay> edge_rays(const SceneDesc& scene, uint32_t seed) {
  Aabb b = scene.world_bounds();
  Vec3 c = (b.min + b.max) * 0.5f, e = b.max - b.min;
  std::mt19937 rng(seed);
  test::Uniform<float> u(-1.0f, 1.0f);
  std::vector<RtRay> rays;
  auto add = [&](Vec3 o, Vec3 d, float tmin = 0.0f, float tmax = INFINITY) {
    rays.push_back(RtRay{o.x, o.y, o.z, tmin, d.x, d.y, d.z, tmax});
  };
  const int count = int(test::scaled_ray_count(20000));
  for (int k = 0; k < count; ++k) {
    Vec3 o{c.x - 1.5f * e.x, c.y + 0.4f * u(rng) * e.y, c.z + 0.4f * u(rng) * e.z};
    Vec3 target{c.x + 0.4f * u(rng) * e.x, c.y + 0.4f * u(rng) * e.y, c.z + 0.4f * u(rng) * e.z};
    Vec3 d = target - o;
    switch (k % 8) {
      case 0: d = Vec3{d.x, 0.0f, 0.0f}; break;    // along +x
      case 1: d = Vec3{d.x, -0.0f, 0.0f}; break;   // -0: the octant of +0, the other near plane
      case 2: d = Vec3{d.x, d.y, -0.0f}; break;
      case 3: d = Vec3{-d.x, -d.y, -d.z}; o = target + d * -1.0f; break;  // another octant
      case 4: if (k % 16 == 4) d = Vec3{NAN, d.y, d.z}; break;
      case 5: if (k % 24 == 5) add(o, d, 2.0f, 1.0f); break;               // tmin > tmax
      case 6: if (k % 32 == 6) d = Vec3{0.0f, 0.0f, 0.0f}; break;
      default: break;
    }
    add(o, d, 0.0f, k % 5 == 0 ? 0.5f * e.x : INFINITY);  // some short rays
  }
  add(Vec3{INFINITY, 0, 0}, Vec3{1, 0, 0});
  return rays;  // 20000 (5000 in the sanitizer pass) + a few: not a multiple of 8
}

/// Camera rays of the scene at w x h and the bench's shadow and diffuse rays from their hits.
std::vector<std::vector<RtRay>> bench_sets(const World& world, int w = 320, int h = 180) {
  RaySet cam;
  cam.kind = "camera";
  cam.rays = camera_rays(world.scene(), w, h);
  HostTracer ref(Precision::dual);
  ref.set_scene(world.buffers());
  ref.closest_exact(cam.rays, cam.ref);
  Secondary sec = secondary_rays(world, cam, false);
  return {cam.rays, sec.shadow.rays, sec.diffuse.rays};
}

/// Answers against the single-ray walk's, bit for bit.
void compare(Tracer& t, const std::vector<RtRay>& rays, const std::vector<RtHit>& want,
             const std::vector<uint8_t>& want_occ, const std::string& what) {
  std::vector<RtHit> got;
  std::vector<uint8_t> occ;
  t.closest(rays, got);
  const std::string walk = t.walk();
  t.occluded(rays, occ);
  REQUIRE(got.size() == want.size());
  size_t differ = 0, first = rays.size();
  for (size_t i = 0; i < rays.size(); ++i)
    if (std::memcmp(&got[i], &want[i], sizeof(RtHit)) != 0) differ++, first = std::min(first, i);
  size_t occ_differ = 0;
  for (size_t i = 0; i < rays.size(); ++i) occ_differ += occ[i] != want_occ[i];
  INFO(what << ", " << t.name() << " (" << walk << "): " << rays.size() << " rays");
  CHECK_MESSAGE(differ == 0, differ << " hit records differ from the single-ray walk's, the first at ray " << first
                                    << " (t " << (first < rays.size() ? got[first].t : 0) << " against "
                                    << (first < rays.size() ? want[first].t : 0) << ")");
  CHECK_MESSAGE(occ_differ == 0, occ_differ << " occlusion answers differ from the single-ray walk's");
}

/// Every mode's answers against the single-ray walk's (and the OpenCL packet kernels' when
/// `cl` is given); returns the number of rays compared.
size_t compare_modes(const World& world, const std::vector<RtRay>& rays, const std::string& what,
                     ClTracer* cl = nullptr) {
  HostTracer single(Precision::single, 0, Layout::wide, Packets::off);
  single.set_scene(world.buffers());
  std::vector<RtHit> want;
  std::vector<uint8_t> want_occ;
  single.closest(rays, want);
  single.occluded(rays, want_occ);
  size_t hits = 0;
  for (const RtHit& h : want) hits += h.instance_id != RT_INVALID;
  for (Packets mode : {Packets::on, Packets::automatic}) {
    HostTracer t(Precision::single, 0, Layout::wide, mode);
    t.set_scene(world.buffers());
    compare(t, rays, want, want_occ, what + " (" + std::to_string(hits) + " hits)");
  }
  if (cl) {
    cl->set_scene(world.buffers());
    compare(*cl, rays, want, want_occ, what + " (" + std::to_string(hits) + " hits)");
  }
  return rays.size();
}

void check_world(const World& world, const std::string& what, ClTracer* cl = nullptr) {
  size_t n = compare_modes(world, test::mixed_rays(world, 30000, 11), what + ", mixed rays", cl);
  n += compare_modes(world, edge_rays(world.scene(), 12), what + ", edge rays", cl);
  const char* kinds[] = {"camera", "shadow", "diffuse"};
  // 320x180 camera rays, a quarter of them (160x90) in the sanitizer pass
  const bool scaled = test::scaled_ray_count(320 * 180) < 320 * 180;
  std::vector<std::vector<RtRay>> sets = scaled ? bench_sets(world, 160, 90) : bench_sets(world);
  for (size_t k = 0; k < sets.size(); ++k) n += compare_modes(world, sets[k], what + ", " + kinds[k] + " rays", cl);
  MESSAGE(what << ": " << n << " rays, every packet mode bit for bit the single-ray walk");
}

}  // namespace

TEST_CASE("packets: the single-ray walk's hits bit for bit on the real meshes (one BLAS)") {
  for (const char* f : {"bunny.obj", "armadillo.obj", "dragon_871k.obj"}) {
    World world(load_scene(test::cached_mesh(f)));
    REQUIRE(world.buffers().single);
    check_world(world, f);
  }
}

TEST_CASE("packets: the single-ray walk's hits bit for bit on the anchor scenes (two levels)") {
  for (const char* f : {"armadillos.json", "swarm.json", "mixed.json", "default.json"}) {
    World world(load_scene(std::string(CLRT_ASSET_DIR) + "/scenes/" + f));
    REQUIRE(!world.buffers().single);
    check_world(world, f);
  }
}

TEST_CASE("packets: mirrored, sheared, rotated and tiny instances, whose object-space rays change octant") {
  SceneDesc s;
  s.meshes.push_back(test::torus(1.0, 0.3, 48, 24));
  s.meshes.push_back(test::uv_sphere({0, 0, 0}, 1.0, 32, 16));
  s.path = "transformed instances";
  s.frame_patterns.assign(s.meshes.size(), "");
  std::mt19937 rng(5);
  test::Uniform<double> u(-1.0, 1.0);
  Mat4 shear;
  shear(0, 1) = 0.8, shear(1, 0) = -0.5, shear(2, 1) = 0.3;
  for (int i = 0; i < 64; ++i) {
    Instance in;
    in.mesh = uint32_t(i % 2);
    Mat4 m = Mat4::translate({4.0 * (i % 8), 4.0 * (i / 8), 2 * u(rng)});
    m = m * Mat4::rotate({u(rng), u(rng), u(rng) + 0.1}, 180 * u(rng));
    if (i % 3 == 0) m = m * Mat4::scale({-1, 1, 1});        // mirrored
    if (i % 5 == 0) m = m * shear;                          // sheared
    if (i % 7 == 0) m = m * Mat4::scale({1e-3, 1e-3, 1e-3});  // tiny
    in.world_from_object = m;
    s.instances.push_back(in);
  }
  s.camera.eye = {14, 14, 40};
  s.camera.target = {14, 14, 0};
  Light light;
  light.position = {14, 14, 30};
  s.lights.push_back(light);
  World world(s);
  REQUIRE(!world.buffers().single);
  check_world(world, "64 transformed instances");
}

TEST_CASE("packets: the OpenCL packet kernels give the single-ray walk's hits bit for bit" * doctest::test_suite("opencl")) {
  ClTracer cl(test::cl_context_or_skip(), true, "trace.cl", {}, Layout::wide, Packets::on);
  for (const char* f : {"bunny.obj", "armadillo.obj"}) {  // the 871k dragon: on the host above
    World world(load_scene(test::cached_mesh(f)));
    check_world(world, f, &cl);
    CHECK(cl.variant().packets);
    CHECK(cl.walk() == "packets of " + std::to_string(RT_PKW_CL) + " (packets on)");
  }
  for (const char* f : {"armadillos.json", "swarm.json", "mixed.json"}) {
    World world(load_scene(std::string(CLRT_ASSET_DIR) + "/scenes/" + f));
    check_world(world, f, &cl);
  }
  ClTracer automatic(test::cl_context_or_skip(), false, "trace.cl", {}, Layout::wide, Packets::automatic);
  World world(load_scene(std::string(CLRT_ASSET_DIR) + "/scenes/mixed.json"));
  automatic.set_scene(world.buffers());
  std::vector<RtHit> hits;
  automatic.closest(camera_rays(world.scene(), 320, 180), hits);
  const bool cpu = automatic.context().info().type == "CPU";
  CHECK_MESSAGE(automatic.walk().rfind(cpu ? "packets of " + std::to_string(RT_PKW_CL) + " (coherent: " : "single rays (a GPU", 0) == 0, automatic.walk());
}

TEST_CASE("GPU walk (RT_GPU, rt_trace_gpu.h) on the OpenCL CPU devices: the single-ray walk's hits bit for bit" * doctest::test_suite("opencl")) {
  // every OpenCL implementation at hand (PoCL, and Mesa's rusticl where test_main enables it)
  for (const std::shared_ptr<ClContext>& context : test::cl_contexts_or_skip()) {
    ClTracer gpu(context, true, "trace.cl", {"RT_GPU"}, Layout::wide, Packets::off);
    for (const char* f : {"bunny.obj", "armadillo.obj"}) {
      World world(load_scene(test::cached_mesh(f)));
      check_world(world, f, &gpu);
      CHECK(gpu.variant().gpu);
      CHECK(gpu.variant().describe().find("GPU walk") != std::string::npos);
    }
    for (const char* f : {"armadillos.json", "mixed.json"}) {  // the swarm: PoCL's packet kernels above
      World world(load_scene(std::string(CLRT_ASSET_DIR) + "/scenes/" + f));
      check_world(world, f, &gpu);
    }
  }
}

TEST_CASE("GPU walks of the binary and compressed layouts on the OpenCL CPU devices: the host walk of the same layout bit for bit" * doctest::test_suite("opencl")) {
  // Each layout's GPU walk enters the nodes its CPU walk enters, in the same order, so every
  // field of every hit record (step counts too) and every occlusion answer is the host's.
  std::vector<std::pair<std::string, std::unique_ptr<World>>> worlds;
  for (const char* f : {"bunny.obj", "armadillo.obj"})
    worlds.emplace_back(f, std::make_unique<World>(load_scene(test::cached_mesh(f))));
  for (const char* f : {"armadillos.json", "mixed.json"})
    worlds.emplace_back(f, std::make_unique<World>(load_scene(std::string(CLRT_ASSET_DIR) + "/scenes/" + f)));
  std::vector<std::vector<std::vector<RtRay>>> sets;  // per world: camera, shadow, diffuse, mixed, edge rays
  for (const auto& w : worlds) {
    sets.push_back(bench_sets(*w.second, 160, 90));
    sets.back().push_back(test::mixed_rays(*w.second, 20000, 11));
    sets.back().push_back(edge_rays(w.second->scene(), 12));
  }
  for (const std::shared_ptr<ClContext>& context : test::cl_contexts_or_skip()) {
    for (Layout layout : {Layout::binary, Layout::compressed}) {
      ClTracer gpu(context, true, "trace.cl", {"RT_GPU"}, layout, Packets::off);
      HostTracer host(Precision::single, 0, layout, Packets::off);
      for (size_t k = 0; k < worlds.size(); ++k) {
        const std::string what = worlds[k].first + ", " + std::string(layout_name(layout));
        host.set_scene(worlds[k].second->buffers());
        gpu.set_scene(worlds[k].second->buffers());
        size_t n = 0;
        for (const std::vector<RtRay>& rays : sets[k]) {
          std::vector<RtHit> want;
          std::vector<uint8_t> want_occ;
          host.closest(rays, want);
          host.occluded(rays, want_occ);
          compare(gpu, rays, want, want_occ, what);
          n += rays.size();
        }
        CHECK(gpu.variant().gpu);
        CHECK(gpu.variant().describe().find("GPU walk") != std::string::npos);
        MESSAGE(what << " GPU walk on " << gpu.name() << ": " << n << " rays");
      }
    }
  }
}

TEST_CASE("packets: automatic mode walks camera and shadow rays as packets, diffuse and random rays one by one") {
  World world(load_scene(std::string(CLRT_ASSET_DIR) + "/scenes/default.json"));
  std::vector<std::vector<RtRay>> sets = bench_sets(world);
  HostTracer t(Precision::single, 0, Layout::wide, Packets::automatic);
  t.set_scene(world.buffers());
  const std::string lanes = "packets of " + std::to_string(RT_PKW);
  std::vector<RtHit> hits;
  std::vector<uint8_t> occ;
  t.closest(sets[0], hits);
  CHECK_MESSAGE(t.walk().rfind(lanes + " (coherent: ", 0) == 0, "camera rays: " << t.walk());
  CHECK_MESSAGE(t.walk().find("pixel blocks of rows of 320 rays") != std::string::npos, "camera rays: " << t.walk());
  t.occluded(sets[1], occ);
  CHECK_MESSAGE(t.walk().rfind(lanes + " (coherent: ", 0) == 0, "shadow rays: " << t.walk());
  t.closest(sets[2], hits);
  CHECK_MESSAGE(t.walk().rfind("single rays (coherent: ", 0) == 0, "diffuse rays: " << t.walk());
  t.closest(test::test_rays(world.scene().meshes[0], world.scene().world_bounds(), 10000, 3), hits);
  CHECK_MESSAGE(t.walk().rfind("single rays (coherent: ", 0) == 0, "random rays: " << t.walk());
  MESSAGE("diffuse rays: " << t.walk());
  HostTracer binary(Precision::single, 0, Layout::binary, Packets::automatic);
  binary.set_scene(world.buffers());
  binary.closest(sets[0], hits);
  CHECK(binary.walk() == "single rays (packets walk the wide layout in float)");
}

TEST_CASE("packets: image_row_width finds camera rays' rows, and no rows in other batches") {
  World world(load_scene(std::string(CLRT_ASSET_DIR) + "/scenes/default.json"));
  for (std::pair<int, int> size : {std::pair<int, int>{320, 180}, {322, 181}, {17, 40}, {400, 100}, {1280, 720}}) {
    const int w = size.first, h = size.second;  // no structured binding: clang 14's INFO cannot capture one
    INFO(w << "x" << h);
    std::vector<RtRay> rays = camera_rays(world.scene(), w, h);
    CHECK(image_row_width(rays) == size_t(w));
    rays[size_t(w) + 3].d_x = NAN;  // invalid rays say nothing
    rays.push_back(rays[5]);        // nor does a tail past the last row
    CHECK(image_row_width(rays) == size_t(w));
  }
  CHECK(image_row_width(camera_rays(world.scene(), 8, 200)) == 0);     // rows under 16 rays
  CHECK(image_row_width(camera_rays(world.scene(), 1280, 1)) == 0);  // one row
  // 8x8 tiles one after another (the renderer's order): rows of 8, so no rows here
  const std::vector<RtRay> image = camera_rays(world.scene(), 64, 64);
  std::vector<RtRay> tiles;
  for (int ty = 0; ty < 8; ++ty)
    for (int tx = 0; tx < 8; ++tx)
      for (int y = 0; y < 8; ++y)
        for (int x = 0; x < 8; ++x) tiles.push_back(image[size_t(ty * 8 + y) * 64 + size_t(tx * 8 + x)]);
  CHECK(image_row_width(tiles) == 0);
  // columns one after another (the transposed image): a row's end is not where it looks
  std::vector<RtRay> columns;
  for (int x = 0; x < 64; ++x)
    for (int y = 0; y < 64; ++y) columns.push_back(image[size_t(y) * 64 + size_t(x)]);
  CHECK(image_row_width(columns) == 64);  // rows of the transposed image are as coherent
  CHECK(image_row_width(test::test_rays(world.scene().meshes[0], world.scene().world_bounds(), 10000, 3)) == 0);
  CHECK(image_row_width(bench_sets(world)[2]) == 0);  // diffuse rays
}

TEST_CASE("packets: pixel-block packets over rows whose width and count are not multiples of the block's, and a tail") {
  World world(load_scene(std::string(CLRT_ASSET_DIR) + "/scenes/mixed.json"));
  std::vector<RtRay> rays = camera_rays(world.scene(), 322, 181);
  for (int i = 0; i < 7; ++i) rays.push_back(rays[size_t(i) * 1000]);
  HostTracer t(Precision::single, 0, Layout::wide, Packets::on);
  t.set_scene(world.buffers());
  std::vector<RtHit> hits;
  t.closest(rays, hits);
  CHECK_MESSAGE(t.walk().find("pixel blocks of rows of 322 rays") != std::string::npos, t.walk());
  compare_modes(world, rays, "mixed.json, 322x181 camera rays and 7 more");
}

TEST_CASE("packets: coherent_groups counts groups by octant and a cone of lanes / 4 degrees, ignoring invalid rays") {
  size_t sampled = 0;
  std::vector<RtRay> rays;
  for (int i = 0; i < 64; ++i) {
    const float a = float(i) * 0.001f;  // 0.06 degrees apart
    rays.push_back(RtRay{0, 0, 0, 0, std::cos(a), std::sin(a), 0.1f, INFINITY});
  }
  CHECK(coherent_groups(rays, 256, sampled, 8) == 1.0);
  CHECK(sampled == 8);
  rays[9].d_x = NAN;  // an invalid ray does not break its group
  rays[17] = RtRay{0, 0, 0, 0, 0, 0, 0, INFINITY};
  CHECK(coherent_groups(rays, 256, sampled, 8) == 1.0);
  rays[26].d_z = -0.1f;  // another octant
  rays[35].d_y = 0.1f;    // 5.7 degrees off
  CHECK(coherent_groups(rays, 256, sampled, 8) == 0.75);
  CHECK(coherent_groups(std::vector<RtRay>(rays.begin(), rays.begin() + 7), 256, sampled, 8) == 0.0);
  CHECK(sampled == 0);
}
