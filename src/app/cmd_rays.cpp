#include <cstdio>

#include "app.h"
#include "core/file_util.h"
#include "render/render.h"
#include "trace/ray_io.h"

namespace clrt {

void add_rays(CLI::App& app) {
  auto* cmd = app.add_subcommand("rays", "write the camera rays of a scene as a ray file");
  auto args = std::make_shared<SceneArgs>();
  auto out = std::make_shared<std::string>();
  auto width = std::make_shared<int>(1280), height = std::make_shared<int>(720);
  args->add(cmd);
  cmd->add_option("-o,--output", *out, "output ray file (32-byte records)")->required();
  cmd->add_option("--width", *width, "image width")->capture_default_str()->check(CLI::Range(1, 16384));
  cmd->add_option("--height", *height, "image height")->capture_default_str()->check(CLI::Range(1, 16384));
  cmd->callback([=] {
    check_writable(*out);  // before the work; write_file_atomic checks again
    Scene scene = load_scene(args->scene);
    std::vector<RtRay> rays = camera_rays(scene, *width, *height);
    write_rays(*out, rays);
    std::printf("wrote %zu camera rays (%dx%d, pixel centres) to %s\n", rays.size(), *width, *height, out->c_str());
  });
}

}  // namespace clrt
