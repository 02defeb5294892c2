#include <cstdio>

#include "app.h"
#include "core/error.h"
#include "core/file_util.h"
#include "core/format.h"
#include "core/timer.h"
#include "render/render.h"
#include "render/shade_buffers.h"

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
    // Output paths are checked before the work (write_png checks again when writing).
    bool sequence = *frames > 1 || out->find('%') != std::string::npos;
    if (sequence) check_frame_pattern(*out, "-o " + *out);
    for (int f = 0; f < *frames; ++f) check_writable(sequence ? frame_path(*out, f) : *out);
    Timer total;
    auto world = args->load();
    double build_ms = total.ms();
    auto tracer = dev->make(!world->scene().lights.empty());
    if (args->verbose) std::printf("render shading: %s\n", make_shade_buffers(*world).describe().c_str());
    Renderer renderer(*tracer);
    for (int f = 0; f < *frames; ++f) {
      std::string path = sequence ? frame_path(*out, f) : *out;
      FrameTimings ft;
      if (f > 0) ft = world->set_time(f / world->scene().fps);
      RenderStats st;
      Timer t;
      RenderOptions o = *opt;
      o.progress = [&t, f, frames = *frames](int done, int all) {
        if (t.ms() > 1000 && done < all) {
          std::printf("\rframe %d/%d: sample %d/%d, %.1f s", f + 1, frames, done, all, t.ms() / 1000);
          std::fflush(stdout);
        }
      };
      Image img = renderer.render(*world, o, st);
      if (t.ms() > 1000) std::printf("\r%60s\r", ""), std::fflush(stdout);
      double render_ms = t.ms();
      t.reset();
      write_png(img, path);
      double write_ms = t.ms();
      size_t rays = st.primary_rays + st.shadow_rays + st.secondary_rays;
      if (sequence)
        std::printf("frame %d: TLAS %.3f ms, refit %zu (%.2f ms), rebuild %zu (%.2f ms), upload %.1f ms, trace %.1f ms, "
                    "render %.1f ms, %s\n", f, ft.tlas_ms, ft.refits, ft.refit_ms, ft.rebuilds, ft.rebuild_ms, st.upload_ms,
                    st.trace_ms, render_ms, path.c_str());
      if (!sequence || f + 1 == *frames)
        std::printf("%s\nvariant: %s\n%dx%d, %d spp: %zu primary + %zu shadow + %zu mirror rays; build %.1f ms, kernel compile %.1f ms, upload %.1f ms, "
                    "trace %.1f ms, shade %.1f ms, write %.1f ms; %s Mrays/s (trace time)\nwrote %s\n",
                    tracer->name().c_str(), st.variant.c_str(), opt->width, opt->height, opt->spp, st.primary_rays,
                    st.shadow_rays, st.secondary_rays, build_ms, st.compile_ms, st.upload_ms, st.trace_ms, st.shade_ms, write_ms,
                    format_significant(st.trace_ms > 0 ? rays / (st.trace_ms * 1e3) : 0.0).c_str(), path.c_str());
    }
  });
}

}  // namespace clrt
