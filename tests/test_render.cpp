// The renderer: host and device images agree, golden images, no shadow acne far from the
// origin, correct normals under non-uniform scale.
#include <doctest/doctest.h>
#include <sys/resource.h>

#include <stb/stb_image.h>

#include <cmath>
#include <cstdlib>

#include "cli_util.h"
#include "core/error.h"
#include "core/file_util.h"
#include "device_util.h"
#include "mesh_gen.h"
#include "oracle.h"
#include "render/render.h"
#include "rt_shade.h"
#include "trace/cl_tracer.h"
#include "trace/host_tracer.h"

using namespace clrt;

namespace {

std::string scene_path(const char* f) { return std::string(CLRT_ASSET_DIR) + "/scenes/" + f; }

Image render_with(Tracer& t, const World& w, int width, int height, int spp) {
  RenderOptions o;
  o.width = width;
  o.height = height;
  o.spp = spp;
  RenderStats st;
  return render(w, t, o, st);
}

/// 8-bit sRGB values of an image, as written to PNG.
std::vector<int> srgb8(const Image& img) {
  std::vector<int> v(img.rgb.size());
  for (size_t i = 0; i < v.size(); ++i) {
    float c = std::min(1.0f, std::max(0.0f, img.rgb[i]));
    c = c <= 0.0031308f ? 12.92f * c : 1.055f * std::pow(c, 1.0f / 2.4f) - 0.055f;
    v[i] = int(std::lround(255.0f * c));
  }
  return v;
}

}  // namespace

TEST_CASE("host and device render the same image, on every OpenCL implementation" * doctest::test_suite("opencl")) {
  for (const std::shared_ptr<ClContext>& ctx : test::cl_contexts_or_skip())
    for (const char* f : {"default.json", "mixed.json"}) {
      World world(load_scene(scene_path(f)));
      HostTracer host;
      ClTracer device(ctx, true);
      Image a = render_with(host, world, 240, 135, 2), b = render_with(device, world, 240, 135, 2);
      std::vector<int> x = srgb8(a), y = srgb8(b);
      int max_diff = 0;
      size_t differ = 0;
      for (size_t i = 0; i < x.size(); ++i) {
        max_diff = std::max(max_diff, std::abs(x[i] - y[i]));
        differ += x[i] != y[i];
      }
      double p = psnr(a, b);
      MESSAGE(std::string(f) << " on " << test::describe(*ctx) << ": PSNR " << p << " dB, " << differ << " of " << x.size()
                << " channel values differ, max " << max_diff);
      // Same shading code, same traversal, same float arithmetic (correctly rounded division):
      // identical images are expected; a device with other rounding may flip silhouette pixels,
      // so the bound is 50 dB (an RMS error of 0.8 of one 8-bit step).
      CHECK_MESSAGE(p >= 50.0, std::string(f) << " on " << test::describe(*ctx));
      if (test::bit_exact(*ctx)) CHECK_MESSAGE(differ == 0, std::string(f) << " on " << test::describe(*ctx));
    }
}

TEST_CASE("the walks GPUs get render the host's image in every layout, on every OpenCL implementation" * doctest::test_suite("opencl")) {
  // CLRT_TEST_GPU_WALK=1 gives any device the GPU walks (RT_GPU), render.cl's programs too.
  struct GpuWalk {
    GpuWalk() { setenv("CLRT_TEST_GPU_WALK", "1", 1); }
    ~GpuWalk() { unsetenv("CLRT_TEST_GPU_WALK"); }
  } forced;
  World world(load_scene(scene_path("default.json")));
  for (const std::shared_ptr<ClContext>& ctx : test::cl_contexts_or_skip())
    for (Layout layout : {Layout::binary, Layout::wide, Layout::compressed}) {
      HostTracer host(Precision::single, 0, layout);
      ClTracer device(ctx, true, "trace.cl", {}, layout);
      RenderOptions o;
      o.width = 160, o.height = 90, o.spp = 2;
      RenderStats st;
      Image a = render_with(host, world, 160, 90, 2), b = render(world, device, o, st);
      const std::string what = std::string(layout_name(layout)) + " on " + test::describe(*ctx);
      INFO(what);
      CHECK_MESSAGE(st.variant.find("GPU walk") != std::string::npos, st.variant);
      double p = psnr(a, b);
      MESSAGE(what << ": PSNR " << p << " dB");
      CHECK(p >= 50.0);  // as the case above: bit for bit where the device rounds as the host
      if (test::bit_exact(*ctx)) CHECK(srgb8(a) == srgb8(b));
    }
}

TEST_CASE("golden images: instanced, mirrored instance, textured, shadowed") {
  // Small host renders of committed scenes against committed PNGs. Regenerate with
  // CLRT_UPDATE_GOLDEN=1 after an intended change (and look at them).
  bool update = std::getenv("CLRT_UPDATE_GOLDEN") != nullptr;
  for (const char* f : {"default.json", "mixed.json", "armadillos.json"}) {
    World world(load_scene(scene_path(f)));
    HostTracer host;
    Image img = render_with(host, world, 160, 90, 1);
    std::string golden = std::string(CLRT_SOURCE_DIR) + "/tests/golden/" + std::string(f).substr(0, std::string(f).size() - 5) + ".png";
    if (update) write_png(img, golden);
    int w, h, n;
    unsigned char* ref = stbi_load(golden.c_str(), &w, &h, &n, 3);
    REQUIRE_MESSAGE(ref, "cannot read golden image " << golden);
    REQUIRE(w == img.width);
    REQUIRE(h == img.height);
    std::vector<int> got = srgb8(img);
    size_t off = 0;
    double sum = 0;
    for (size_t i = 0; i < got.size(); ++i) {
      int d = std::abs(got[i] - int(ref[i]));
      sum += d;
      off += d > 8;
    }
    stbi_image_free(ref);
    // Tolerance: other compilers or libm may round differently and flip a few silhouette or
    // shadow-edge pixels; a change in shading, camera or geometry moves far more.
    MESSAGE(std::string(f) << ": mean |diff| " << sum / got.size() << ", " << off << " values off by more than 8");
    CHECK(off <= got.size() / 200);
    CHECK(sum / got.size() < 0.5);
  }
}

TEST_CASE("no shadow acne: a lit plane 1e5 units from the origin never shadows itself") {
  for (double offset : {0.0, 1e3, 1e5, 1e6}) {
    SceneDesc s;
    s.path = "far plane";
    Mesh plane = test::height_grid(8, [](double, double) { return 0.0; }, "plane");
    s.meshes.push_back(plane);
    s.frame_patterns.push_back("");
    Instance inst;
    inst.world_from_object = Mat4::translate({offset, offset * 0.01, -offset}) * Mat4::rotate({1, 0, 1}, 17) * Mat4::scale({50, 1, 50});
    s.instances.push_back(inst);
    Light l;
    l.position = inst.world_from_object.point({0.5, 30, 0.5});
    s.lights.push_back(l);
    s.camera.eye = inst.world_from_object.point({0.5, 20, -0.3});
    s.camera.target = inst.world_from_object.point({0.5, 0, 0.5});
    s.camera.up = {0, 1, 0};
    World world(s);
    std::vector<RtRay> cam = camera_rays(world.scene(), 200, 120);
    HostTracer host;
    host.set_scene(world.buffers());
    std::vector<RtHit> hits;
    host.closest(cam, hits);
    std::vector<RtRay> shadow;
    for (size_t i = 0; i < cam.size(); ++i) {
      if (hits[i].instance_id == RT_INVALID) continue;
      RtRay r;
      double ndl, d2;
      if (shadow_ray(surface_point(world, cam[i], hits[i]), world.scene().lights[0], r, ndl, d2)) shadow.push_back(r);
    }
    std::vector<uint8_t> occ;
    host.occluded(shadow, occ);
    size_t acne = 0;
    for (uint8_t o : occ) acne += o;
    MESSAGE("plane at offset " << offset << ": " << shadow.size() << " lit points, " << acne << " self-shadowed (host)");
    CHECK(shadow.size() > 10000);
    CHECK(acne == 0);
  }
}

TEST_CASE("no shadow acne on the device either: its far-plane images equal the host's" * doctest::test_suite("opencl")) {
  // The device shades with rt_shade.h in float (surface point, offset, shadow ray); the host
  // path runs the same code. With the host's lit points acne-free (case above), equal images
  // mean the device's are too.
  auto ctx = test::cl_context_or_skip();
  for (double offset : {1e5, 1e6}) {
    SceneDesc s;
    s.path = "far plane";
    s.meshes.push_back(test::height_grid(8, [](double, double) { return 0.0; }, "plane"));
    s.frame_patterns.push_back("");
    Instance inst;
    inst.world_from_object = Mat4::translate({offset, offset * 0.01, -offset}) * Mat4::scale({50, 1, 50});
    s.instances.push_back(inst);
    Light l;
    l.position = inst.world_from_object.point({0.5, 30, 0.5});
    l.intensity = {3000, 3000, 3000};  // lit pixels saturate; a self-shadowed one keeps only the ambient (~72)
    s.lights.push_back(l);
    s.camera.eye = inst.world_from_object.point({0.5, 20, -0.3});
    s.camera.target = inst.world_from_object.point({0.5, 0, 0.5});
    World world(s);
    HostTracer host;
    ClTracer device(ctx, true);
    std::vector<int> a = srgb8(render_with(host, world, 160, 90, 1)), b = srgb8(render_with(device, world, 160, 90, 1));
    size_t differ = 0, dark = 0;
    for (size_t i = 0; i < a.size(); ++i) differ += a[i] != b[i], dark += b[i] < 150;
    MESSAGE("plane at offset " << offset << ": " << differ << " channel values differ host/device, " << dark << " dark");
    CHECK(differ == 0);
    CHECK(dark == 0);
  }
}

TEST_CASE("normals of a non-uniformly scaled, sheared and mirrored instance") {
  // rt_normal_to_world (the shading code of host and device) against the double-precision
  // normal of the triangle transformed to world space.
  Mesh sphere = test::uv_sphere({0, 0, 0}, 1, 16, 8);
  Mat4 shear;
  shear(0, 1) = 0.7;
  for (const Mat4& m : {Mat4::scale({1, 5, 0.2}), Mat4::rotate({1, 2, 3}, 40) * shear * Mat4::scale({3, 1, 1}),
                        Mat4::scale({-2, 1, 1})}) {
    Mat4 inv = m.inverse();
    RtInstance in{};
    float* rows[3] = {&in.ofw0_x, &in.ofw1_x, &in.ofw2_x};
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) rows[r][c] = float(inv(r, c));
    double worst = 0;
    for (size_t t = 0; t < sphere.triangle_count(); ++t) {
      Vec3d a{sphere.vertex(t, 0)}, b{sphere.vertex(t, 1)}, c{sphere.vertex(t, 2)};
      Vec3d n_obj = cross(b - a, c - a);
      if (!(length(n_obj) > 0)) continue;
      Vec3d n_ref = normalize(cross(m.point(b) - m.point(a), m.point(c) - m.point(a)));
      if (m.det3() < 0) n_ref = -n_ref;  // the transformed winding flips; the covector does not
      RtV3 n = rt_normal_to_world(&in, rt_v3(float(n_obj.x), float(n_obj.y), float(n_obj.z)));
      worst = std::max(worst, length(Vec3d{n.x, n.y, n.z} - n_ref));
    }
    MESSAGE("max |n - n_ref| = " << worst);
    CHECK(worst < 1e-5);
  }
}

TEST_CASE("a Renderer kept across frames renders each frame as a fresh render does (host and device)" * doctest::test_suite("opencl")) {
  // Frames change the TLAS order (motion), the BLAS (mesh frames: refit, attribute arrays
  // rebuilt) and the image size (per-pixel buffers remade); nothing cached may go stale.
  test::TempDir dir("clrt_test_render");
  for (int f = 0; f < 3; ++f) {
    Mesh m = test::height_grid(24, [&](double x, double z) { return 0.2 * std::sin(5 * x + f) * std::cos(4 * z - f); });
    char name[64];
    std::snprintf(name, sizeof name, "/wave_%03d.obj", f);
    save_obj(m, dir.path() + name);
  }
  // With mesh frames every frame has a new BLAS version; without, only the instances move.
  for (const char* frames : {"", R"(, "frames": "wave_%03d.obj")"})
    write_file_atomic(dir.path() + (*frames ? "/frames.json" : "/motion.json"),
                      R"({"meshes": [{"name": "wave", "file": "wave_000.obj")" + std::string(frames) + R"(}],
    "instances": [{"mesh": "wave", "scale": 4, "motion": {"spin": [0, 1, 0, 40]}},
                  {"mesh": "wave", "translate": [5, 0, 0], "scale": [4, 2, 4], "mirror": 0.5, "motion": {"bounce": [0, 1, 0]}}],
    "camera": {"eye": [2, 6, 9], "target": [2, 0, 0]}, "fps": 1,
    "lights": [{"type": "point", "position": [0, 8, 4], "intensity": [60, 60, 60]}]})");
  std::vector<std::unique_ptr<Tracer>> tracers;
  tracers.push_back(std::make_unique<HostTracer>());
  if (!list_cl_devices().empty() || std::getenv("CLRT_REQUIRE_OPENCL"))
    tracers.push_back(std::make_unique<ClTracer>(test::cl_context_or_skip(), true));
  for (const char* scene : {"/motion.json", "/frames.json"}) {
    for (auto& tracer : tracers) {
      World world(load_scene(dir.path() + scene));
      Renderer kept(*tracer);
      const int sizes[3][2] = {{64, 40}, {64, 40}, {48, 30}};
      std::vector<float> previous;
      for (int f = 0; f < 3; ++f) {
        if (f > 0) world.set_time(f);
        RenderOptions o;
        o.width = sizes[f][0], o.height = sizes[f][1], o.spp = 2;
        RenderStats a, b;
        tracer->set_scene(world.buffers());  // what Device::bind does before each render
        Image x = kept.render(world, o, a);
        Image y = render(world, *tracer, o, b);
        size_t differ = 0;
        for (size_t i = 0; i < x.rgb.size(); ++i) differ += x.rgb[i] != y.rgb[i];
        INFO(scene << ", " << tracer->name() << ", frame " << f);
        CHECK(x.rgb.size() == y.rgb.size());
        CHECK_MESSAGE(differ == 0, differ << " of " << x.rgb.size() << " values differ");
        CHECK(a.primary_rays == b.primary_rays);
        CHECK(a.shadow_rays == b.shadow_rays);
        CHECK(a.secondary_rays == b.secondary_rays);
        CHECK(a.shadow_rays > 0);
        // The frames really differ (else the test would not see stale buffers).
        if (f == 1) CHECK(x.rgb != previous);
        previous = x.rgb;
      }
    }
  }
}

TEST_CASE("a render larger than the host memory is refused up front: one line, exit 1, no PNG") {
  size_t need = render_host_bytes(size_t(16384) * 16384, 1, false), have = available_host_memory();
  MESSAGE("16384x16384 with one light on the host needs " << (need >> 20) << " MiB; MemAvailable " << (have >> 20)
                                                         << " MiB");
  if (have == 0 || need <= have) {
    MESSAGE("SKIPPED: this machine has the memory for the largest image (or no /proc/meminfo)");
    std::exit(77);
  }
  test::TempDir dir("clrt_test_render");
  std::string png = dir.path() + "/big.png";
  test::Result r = test::run(dir, {"render", std::string(CLRT_ASSET_DIR) + "/ground.obj", "-o", png, "--width",
                                   "16384", "--height", "16384", "--device", "host"});
  test::check_refused(r, "render 16384x16384", {"GiB of host memory", "MemAvailable"});
  CHECK(dir.list().empty());
  // up front: before any of the image's memory is touched (the 3 floats a pixel alone are 3 GiB;
  // clrt render once zero-filled them before the check)
  struct rusage children;
  REQUIRE(getrusage(RUSAGE_CHILDREN, &children) == 0);
  const double peak_mib = double(children.ru_maxrss) / 1024.0;
  MESSAGE("peak resident memory of the refused render: " << peak_mib << " MiB");
  CHECK(peak_mib < 1024);
}
