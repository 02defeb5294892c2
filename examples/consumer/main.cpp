// A consumer of the installed clrt package: builds a scene from its own arrays, traces rays
// whose answers it knows, moves an instance and deforms the mesh, renders into its own buffer,
// and loads a mesh file if given one. Exits 1 with a message when an answer is wrong.
#include <clrt/bench.h>
#include <clrt/clrt.h>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

namespace {

int failures = 0;

void expect(bool ok, const std::string& what) {
  if (!ok) {
    std::fprintf(stderr, "consumer: FAILED: %s\n", what.c_str());
    ++failures;
  }
}

clrt::Matrix4 translate(double x, double y, double z) {
  clrt::Matrix4 m = clrt::identity_matrix();
  m[3] = x, m[7] = y, m[11] = z;
  return m;
}

clrt::Ray ray_down_z(float x, float y) { return clrt::Ray{{x, y, 10}, 0, {0, 0, -1}, INFINITY}; }

}  // namespace

int main(int argc, char** argv) {
  try {
    // A unit square (two triangles) in the z = 0 plane, placed twice.
    const float positions[] = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0};
    const uint32_t indices[] = {0, 1, 2, 0, 2, 3};
    clrt::Scene scene;
    clrt::MeshArrays square;
    square.positions = positions, square.vertex_count = 4;
    square.indices = indices, square.triangle_count = 2;
    square.name = "square";
    uint32_t mesh = scene.add_mesh(square);
    uint32_t near = scene.add_instance(mesh, translate(0, 0, 2));
    uint32_t far = scene.add_instance(mesh, translate(5, 0, -3), clrt::Material{{0.2, 0.6, 0.9}, 0});
    scene.update();

    std::vector<std::string> specs = {"host"};
    for (const clrt::DeviceInfo& d : clrt::list_devices()) specs.push_back(d.spec);
    std::vector<clrt::Hit> first;
    for (const std::string& spec : specs) {
      clrt::Device device(spec);
      std::vector<clrt::Ray> rays = {ray_down_z(0.25f, 0.5f), ray_down_z(5.75f, 0.5f), ray_down_z(3, 3)};
      std::vector<clrt::Hit> hits = device.closest(scene, rays);
      expect(hits[0].instance == near && hits[0].primitive == 1 && hits[0].t == 8.0f, spec + ": near square at t = 8");
      expect(hits[1].instance == far && hits[1].t == 13.0f, spec + ": far square at t = 13");
      expect(hits[2].instance == clrt::kInvalidId && std::isinf(hits[2].t), spec + ": a miss");
      std::vector<uint8_t> occluded = device.any(scene, rays);
      expect(occluded[0] == 1 && occluded[1] == 1 && occluded[2] == 0, spec + ": any hit");
      std::printf("%s: t = %g, %g; ids (%u, %u), (%u, %u)\n", device.name().c_str(), hits[0].t, hits[1].t,
                  hits[0].instance, hits[0].primitive, hits[1].instance, hits[1].primitive);
    }

    // Per frame: move the near square and lift one corner of the mesh; one update.
    clrt::Device device("host");
    scene.set_transform(near, translate(0, 0, 4));
    const float lifted[] = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 1};
    scene.set_vertices(mesh, lifted, 4);
    clrt::FrameTimings ft = scene.update();
    // (0.1, 0.8) lies in triangle 1, whose lifted corner puts it at z = 0.7 above the plane z = 4.
    std::vector<clrt::Hit> moved = device.closest(scene, std::vector<clrt::Ray>{ray_down_z(0.1f, 0.8f)});
    expect(moved[0].instance == near && moved[0].primitive == 1 && std::fabs(moved[0].t - 5.3f) < 1e-5f,
           "moved square with a lifted corner at t = 5.3");
    std::printf("update: %zu refit, %zu rebuilt, TLAS %.3f ms; lifted corner at t = %g\n", ft.refits, ft.rebuilds,
                ft.tlas_ms, moved[0].t);

    // Render into our own buffer.
    clrt::RenderOptions options;
    options.width = 64, options.height = 48;
    std::vector<uint8_t> srgb(size_t(options.width) * options.height * 3);
    clrt::RenderStats stats = device.render_srgb8(scene, options, srgb.data());
    expect(stats.primary_rays == srgb.size() / 3, "one primary ray per pixel");
    std::printf("rendered %dx%d: %zu primary, %zu shadow rays\n", options.width, options.height, stats.primary_rays,
                stats.shadow_rays);

    // Errors are clrt::Error with one line.
    try {
      scene.add_instance(7);
      expect(false, "an instance of a mesh that does not exist is refused");
    } catch (const clrt::Error& e) {
      std::printf("refused as expected: %s\n", e.what());
    }

    if (argc > 1) {
      clrt::Scene file = clrt::Scene::load(argv[1]);
      std::vector<clrt::Ray> rays = clrt::camera_rays(file, 160, 120);
      size_t hit = 0;
      for (const clrt::Hit& h : device.closest(file, rays)) hit += h.instance != clrt::kInvalidId;
      expect(hit > 0 && hit < rays.size(), "the mesh file is hit by some camera rays and missed by others");
      std::printf("%s: %zu of %zu camera rays hit\n", argv[1], hit, rays.size());
      // The benchmark's secondary rays: a shadow ray from each hit to the light.
      clrt::SecondaryRays secondary = clrt::secondary_rays(file, rays);
      size_t lit = 0;
      for (uint8_t o : device.any(file, secondary.shadow)) lit += o == 0;
      expect(!secondary.shadow.empty() && secondary.shadow.size() <= hit, "at most one shadow ray per hit (one light)");
      std::printf("%zu shadow rays, %zu reach the light\n", secondary.shadow.size(), lit);
    }
  } catch (const clrt::Error& e) {
    std::fprintf(stderr, "consumer: %s\n", e.what());
    return 1;
  }
  return failures ? 1 : 0;
}
