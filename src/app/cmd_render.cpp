#include <algorithm>
#include <cstdio>
#include <utility>

#include "app.h"

namespace clrt {

namespace {

/// A whole number 0..max written with digits only, or -1.
long long parse_count(const std::string& s, long long max) {
  if (s.empty() || s.size() > 12 || s.find_first_not_of("0123456789") != std::string::npos) return -1;
  long long v = std::stoll(s);
  return v <= max ? v : -1;
}

/// --frames N (frames 0..N-1) or A:B (frames A..B-1): {first, end}.
std::pair<int, int> parse_frames(const std::string& text) {
  const long long kMax = 100000;
  size_t colon = text.find(':');
  long long a = 0, b = parse_count(text, kMax);
  if (colon != std::string::npos)
    a = parse_count(text.substr(0, colon), kMax), b = parse_count(text.substr(colon + 1), kMax);
  if (a < 0 || b < 0 || b <= a)
    throw UsageError("--frames " + text, "expected N (frames 0..N-1) or A:B (frames A..B-1) with A < B <= 100000");
  return {int(a), int(b)};
}

/// --tile X,Y,W,H: a rectangle inside the width x height image.
PixelRect parse_tile(const std::string& text, int width, int height) {
  long long v[4];
  size_t start = 0;
  for (int i = 0; i < 4; ++i) {
    size_t end = i < 3 ? text.find(',', start) : text.size();
    v[i] = end == std::string::npos ? -1 : parse_count(text.substr(start, end - start), 16384);
    if (v[i] < 0) throw UsageError("--tile " + text, "expected X,Y,W,H: four whole numbers up to 16384");
    start = end + 1;
  }
  PixelRect r{int(v[0]), int(v[1]), int(v[2]), int(v[3])};
  std::string problem = tile_problem(r, width, height);
  if (!problem.empty()) throw UsageError("--tile " + text, problem);
  return r;
}

}  // namespace

void add_render(CLI::App& app) {
  auto* cmd = app.add_subcommand("render", "render a scene to an image (or a numbered sequence)");
  auto args = std::make_shared<SceneArgs>();
  auto dev = std::make_shared<DeviceArgs>();
  auto opt = std::make_shared<RenderOptions>();
  auto out = std::make_shared<std::string>();
  auto write_options = std::make_shared<ImageWriteOptions>();
  auto frames_text = std::make_shared<std::string>("1");
  auto tile_text = std::make_shared<std::string>();
  args->add(cmd);
  dev->add(cmd);
  cmd->add_option("-o,--output", *out,
                  "output image, its format by extension: .png, .jpg/.jpeg, .bmp, .tga (8-bit sRGB) or .hdr "
                  "(linear, unclamped); with --frames a printf pattern like out/frame_%03d.png")
      ->required();
  cmd->add_option("--jpeg-quality", write_options->jpeg_quality, "quality of a .jpg/.jpeg output, 1-100")
      ->capture_default_str()
      ->check(CLI::Range(1, 100));
  cmd->add_option("--width", opt->width, "image width")->capture_default_str()->check(CLI::Range(1, 16384));
  cmd->add_option("--height", opt->height, "image height")->capture_default_str()->check(CLI::Range(1, 16384));
  cmd->add_option("--spp", opt->spp, "samples per pixel")->capture_default_str()->check(CLI::Range(1, 4096));
  cmd->add_option("--seed", opt->seed, "jitter seed")->capture_default_str();
  cmd->add_option("--depth", opt->max_depth, "mirror bounces")->capture_default_str()->check(CLI::Range(0, 16));
  cmd->add_option("--frames", *frames_text, "frames to render: N (0..N-1) or A:B (A..B-1; the pattern numbers frames from 0)");
  auto* tile_option = cmd->add_option("--tile", *tile_text,
                  "render only the rectangle X,Y,W,H of the --width x --height image, to a PNG of W x H and "
                  "OUT.tile.json for clrt stitch");
  cmd->callback([=] {
    auto [first, end] = parse_frames(*frames_text);
    const bool tiled = tile_option->count() > 0;
    if (tiled) opt->tile = parse_tile(*tile_text, opt->width, opt->height);
    // Output paths and formats are checked before the work (write_image checks again).
    bool sequence = end - first > 1 || out->find('%') != std::string::npos;
    if (sequence) check_frame_pattern(*out, "-o " + *out);
    auto path_of = [&](int f) { return sequence ? frame_path(*out, f) : *out; };
    for (int f = first; f < end; ++f) {
      check_writable(path_of(f));
      if (tiled) check_writable(tile_sidecar_path(path_of(f)));
    }
    const ImageFormat format = image_format(*out);
    if (tiled && format != ImageFormat::png)
      throw Error(*out, std::string("--tile writes PNG tiles, which clrt stitch reads losslessly, not ") +
                            image_format_name(format) +
                            "; name the tile .png and stitch to the format wanted");
    Timer total;
    Scene scene = args->load();
    double build_ms = total.ms();
    TileInfo info;
    if (tiled) {
      total.reset();
      info.scene = args->scene, info.scene_hash = scene.hash();
      info.width = opt->width, info.height = opt->height, info.spp = opt->spp, info.seed = opt->seed;
      info.depth = opt->max_depth, info.tile = opt->tile;
      info.layout = layout_name(dev->resolved_layout());
      info.tlas = tlas_builder_name(parse_tlas_builder(args->tlas));
      if (args->verbose) std::printf("scene hash %s in %.1f ms\n", info.scene_hash.c_str(), total.ms());
    }
    Device device = dev->make();
    info.device = device.name();
    if (args->verbose) std::printf("render shading: %s\n", scene.info().shading.c_str());
    // A range that starts late first replays the earlier frames of meshes with per-frame
    // files (load and refit, no render): whether a frame's BLAS is refit or rebuilt depends on
    // the frames before it, and the tree decides which of two triangles an edge ray hits.
    if (scene.info().deforming_meshes > 0 && first > 1) {
      total.reset();
      for (int f = 1; f < first; ++f) scene.set_time(f / scene.fps()), scene.update();
      if (args->verbose) std::printf("replayed mesh frames 1..%d in %.1f ms\n", first - 1, total.ms());
    }
    for (int f = first; f < end; ++f) {
      std::string path = path_of(f);
      FrameTimings ft;
      if (f > 0) scene.set_time(f / scene.fps()), ft = scene.update();
      RenderStats st;
      Timer t;
      RenderOptions o = *opt;
      o.progress = [&t, f, first = first, count = end - first](int done, int all) {
        if (t.ms() > 1000 && done < all) {
          std::printf("\rframe %d/%d: sample %d/%d, %.1f s", f - first + 1, count, done, all, t.ms() / 1000);
          std::fflush(stdout);
        }
      };
      Image img;
      img.width = o.region().width, img.height = o.region().height;
      st = device.render(scene, o, img.rgb);  // no buffer before the render's memory check
      if (t.ms() > 1000) std::printf("\r%60s\r", ""), std::fflush(stdout);
      double render_ms = t.ms();
      t.reset();
      write_image(img, path, *write_options);
      if (tiled) {
        info.frame = f;
        write_file_atomic(tile_sidecar_path(path), tile_info_json(info));
      }
      double write_ms = t.ms();
      size_t rays = st.primary_rays + st.shadow_rays + st.secondary_rays;
      print_clock_note(st.clock_note);
      if (sequence)
        std::printf("frame %d: TLAS %.3f ms, refit %zu (%.2f ms), rebuild %zu (%.2f ms), upload %.1f ms, trace %.1f ms, "
                    "render %.1f ms, %s\n", f, ft.tlas_ms, ft.refits, ft.refit_ms, ft.rebuilds, ft.rebuild_ms, st.upload_ms,
                    st.trace_ms, render_ms, path.c_str());
      std::string size = std::to_string(opt->width) + "x" + std::to_string(opt->height);
      if (tiled)
        size = "tile " + std::to_string(opt->tile.width) + "x" + std::to_string(opt->tile.height) + " at (" +
               std::to_string(opt->tile.x) + ", " + std::to_string(opt->tile.y) + ") of " + size;
      if (!sequence || f + 1 == end)
        std::printf("%s\nvariant: %s\n%s, %d spp: %zu primary + %zu shadow + %zu mirror rays; build %.1f ms, kernel compile %.1f ms, upload %.1f ms, "
                    "trace %.1f ms, shade %.1f ms, write %.1f ms; %s Mrays/s (trace time)\nwrote %s\n",
                    device.name().c_str(), st.variant.c_str(), size.c_str(), opt->spp, st.primary_rays,
                    st.shadow_rays, st.secondary_rays, build_ms, st.compile_ms, st.upload_ms, st.trace_ms, st.shade_ms, write_ms,
                    format_significant(st.trace_ms > 0 ? rays / (st.trace_ms * 1e3) : 0.0).c_str(), path.c_str());
    }
  });
}

}  // namespace clrt
