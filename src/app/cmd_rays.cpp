#include <clrt/bench.h>

#include <cstdio>

#include "app.h"

namespace clrt {

void add_rays(CLI::App& app) {
  auto* cmd = app.add_subcommand("rays", "write the camera rays of a scene, or the bench's shadow or diffuse rays, as a ray file");
  auto args = std::make_shared<SceneArgs>();
  auto out = std::make_shared<std::string>();
  auto width = std::make_shared<int>(1280), height = std::make_shared<int>(720);
  auto kind = std::make_shared<std::string>("camera");
  args->add(cmd);
  cmd->add_option("--kind", *kind,
                  "camera (pixel centres), shadow (to every light from the camera rays' hits; trace them with "
                  "--occlusion) or diffuse (one cosine-weighted bounce from each hit): the rays clrt bench times")
      ->capture_default_str()
      ->check(CLI::IsMember({"camera", "shadow", "diffuse"}));
  cmd->add_option("-o,--output", *out, "output ray file (32-byte records)")->required();
  cmd->add_option("--width", *width, "image width")->capture_default_str()->check(CLI::Range(1, 16384));
  cmd->add_option("--height", *height, "image height")->capture_default_str()->check(CLI::Range(1, 16384));
  cmd->callback([=] {
    check_writable(*out);  // before the work; write_file_atomic checks again
    if (*kind == "camera") {
      std::vector<Ray> rays = camera_rays(args->scene, *width, *height, args->options());
      write_ray_file(*out, rays.data(), rays.size());
      std::printf("wrote %zu camera rays (%dx%d, pixel centres) to %s\n", rays.size(), *width, *height, out->c_str());
      return;
    }
    Scene scene = args->load();
    SecondaryRays sec = secondary_rays(scene, camera_rays(scene, *width, *height));
    const std::vector<Ray>& rays = *kind == "shadow" ? sec.shadow : sec.diffuse;
    write_ray_file(*out, rays.data(), rays.size());
    std::printf("wrote %zu %s rays (from the hits of %dx%d camera rays) to %s\n", rays.size(), kind->c_str(), *width,
                *height, out->c_str());
  });
}

}  // namespace clrt
