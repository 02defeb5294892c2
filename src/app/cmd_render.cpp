#include <cstdio>

#include "app.h"
#include "core/error.h"
#include "core/timer.h"
#include "render/render.h"

namespace clrt {

void add_render(CLI::App& app) {
  auto* cmd = app.add_subcommand("render", "render a scene to PNG (or a numbered sequence)");
  auto args = std::make_shared<SceneArgs>();
  auto dev = std::make_shared<DeviceArgs>();
  auto opt = std::make_shared<RenderOptions>();
  auto out = std::make_shared<std::string>();
  auto frames = std::make_shared<int>(1);
  args->add(cmd);
  dev->add(cmd);
  cmd->add_option("-o,--output", *out, "output PNG; with --frames a printf pattern like out/frame_%03d.png")->required();
  cmd->add_option("--width", opt->width, "image width")->capture_default_str()->check(CLI::Range(1, 16384));
  cmd->add_option("--height", opt->height, "image height")->capture_default_str()->check(CLI::Range(1, 16384));
  cmd->add_option("--spp", opt->spp, "samples per pixel")->capture_default_str()->check(CLI::Range(1, 4096));
  cmd->add_option("--seed", opt->seed, "jitter seed")->capture_default_str();
  cmd->add_option("--depth", opt->max_depth, "mirror bounces")->capture_default_str()->check(CLI::Range(0, 16));
  cmd->add_option("--frames", *frames, "frames to render (animated scenes)")->check(CLI::Range(1, 100000));
  cmd->callback([=] {
    Timer total;
    auto world = args->load();
    double build_ms = total.ms();
    auto tracer = dev->make(!world->scene().lights.empty());
    for (int f = 0; f < *frames; ++f) {
      std::string path = *out;
      if (*frames > 1 || out->find('%') != std::string::npos) path = frame_path(*out, f);
      FrameTimings ft;
      if (f > 0) ft = world->set_time(f / world->scene().fps);
      RenderStats st;
      Timer t;
      Image img = render(*world, *tracer, *opt, st);
      double render_ms = t.ms();
      t.reset();
      write_png(img, path);
      double write_ms = t.ms();
      size_t rays = st.primary_rays + st.shadow_rays + st.secondary_rays;
      if (*frames > 1)
        std::printf("frame %d: TLAS %.3f ms, refit %zu (%.2f ms), rebuild %zu (%.2f ms), trace %.1f ms, %s\n", f,
                    ft.tlas_ms, ft.refits, ft.refit_ms, ft.rebuilds, ft.rebuild_ms, st.trace_ms, path.c_str());
      else
        std::printf("%dx%d, %d spp: %zu primary, %zu shadow, %zu mirror rays; build %.1f ms, trace %.1f ms, "
                    "shade %.1f ms, write %.1f ms; %.2f Mrays/s\nwrote %s\n",
                    opt->width, opt->height, opt->spp, st.primary_rays, st.shadow_rays, st.secondary_rays,
                    build_ms, st.trace_ms, st.shade_ms, write_ms, rays / (st.trace_ms * 1e3), path.c_str());
      (void)render_ms;
    }
  });
}

}  // namespace clrt
