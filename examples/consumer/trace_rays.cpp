// trace_rays SCENE RAYS [REPS] [DEVICE]: traces a ray file through the installed C++ API and
// prints the median time of REPS passes after a warm-up, the figure docs/library.md compares
// with `clrt trace --reps` and the Python module.
#include <clrt/clrt.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <string>
#include <vector>

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: trace_rays SCENE RAYS [REPS] [DEVICE]\n");
    return 2;
  }
  try {
    const int reps = argc > 3 ? std::max(1, std::stoi(argv[3])) : 5;
    clrt::Scene scene = clrt::Scene::load(argv[1]);
    std::vector<clrt::Ray> rays = clrt::read_ray_file(argv[2]);
    clrt::Device device(argc > 4 ? argv[4] : "host");
    std::vector<clrt::Hit> hits(rays.size());
    std::vector<double> wall, trace;
    for (int pass = 0; pass <= reps; ++pass) {
      auto start = std::chrono::steady_clock::now();
      device.closest(scene, rays.data(), rays.size(), hits.data());
      double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
      if (pass == 0) continue;  // warm-up
      wall.push_back(ms);
      trace.push_back(device.timings().kernel_ms);
    }
    std::sort(wall.begin(), wall.end());
    std::sort(trace.begin(), trace.end());
    size_t hit = 0;
    for (const clrt::Hit& h : hits) hit += h.instance != clrt::kInvalidId;
    std::printf("%s: %zu rays (%zu hit), Device::closest median %.2f ms (tracing %.2f ms) over %d passes\n",
                device.name().c_str(), rays.size(), hit, wall[wall.size() / 2], trace[trace.size() / 2], reps);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "trace_rays: %s\n", e.what());
    return 1;
  }
}
