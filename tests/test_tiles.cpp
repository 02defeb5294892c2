// Renders split into tiles and frame ranges: tiles and frames rendered by separate processes
// (scripts/render_local.sh, the local form of the scheduler recipes) assemble into the pixels
// of one process's render; clrt stitch refuses tiles that do not belong together or do not
// cover the image once; bad --tile and --frames values are refused before any work.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "world/clrt_file.h"
#include "cli_util.h"
#include "core/file_util.h"
#include "device_util.h"
#include "mesh_gen.h"
#include "render/render.h"
#include "render/tiles.h"
#include "scene/scene.h"
#include "trace/cl_tracer.h"
#include "trace/host_tracer.h"

using namespace clrt;

namespace {

const int kWidth = 67, kHeight = 41;  // odd sizes: the 2x2 tiles are 33 or 34 by 20 or 21

/// An animated scene of every shading feature in `dir`: a height field whose per-frame OBJ
/// files twist it (so frames refit and rebuild its BLAS), a bouncing mirror ball and a
/// spinning textured box, one point light. Returns the scene file.
std::string write_scene(const test::TempDir& dir, const std::string& box_color = "[0.8, 0.6, 0.3]") {
  for (int f = 0; f < 4; ++f) {
    Mesh m = test::height_grid(16, [&](double x, double z) { return 0.15 * std::sin(6 * x + f) * std::cos(5 * z); });
    // A twist about the grid's centre that grows with the frame: leaves of the first frame's
    // tree spread out, so the refit tree's cost passes the rebuild threshold.
    for (Vec3& p : m.positions) {
      double dx = p.x - 0.5, dz = p.z - 0.5, a = 2.5 * f * std::hypot(dx, dz);
      p.x = float(0.5 + dx * std::cos(a) - dz * std::sin(a)), p.z = float(0.5 + dx * std::sin(a) + dz * std::cos(a));
    }
    char name[32];
    std::snprintf(name, sizeof name, "/wave_%03d.obj", f);
    save_obj(m, dir.path() + name);
  }
  save_obj(test::uv_sphere({0, 0, 0}, 0.7, 24, 12), dir.path() + "/ball.obj");
  return dir.write("scene.json", R"({"meshes": [{"name": "wave", "file": "wave_000.obj", "frames": "wave_%03d.obj"},
      {"name": "ball", "file": "ball.obj"}, {"name": "box", "file": ")" + std::string(CLRT_ASSET_DIR) +
                                         R"(/textured_box.obj"}],
    "instances": [{"mesh": "wave", "translate": [-2.5, 0, -2.5], "scale": 5},
                  {"mesh": "ball", "translate": [-0.6, 0.9, 0], "mirror": 0.6, "motion": {"bounce": [0, 0.8, 0], "period": 2}},
                  {"mesh": "box", "translate": [1.2, 0.5, 0.4], "color": )" + box_color + R"(,
                   "motion": {"spin": [0, 1, 0, 50]}}],
    "camera": {"eye": [0, 2.5, 5], "target": [0, 0.5, 0], "fov_y": 50}, "fps": 2,
    "lights": [{"type": "point", "position": [3, 6, 4], "intensity": [40, 40, 40]}]})");
}

/// clrt render arguments of the scene at the test's settings (spp 4: jittered samples).
std::vector<std::string> render_args(const std::string& scene, const std::string& out) {
  return {"render", scene, "-o", out, "--width", std::to_string(kWidth), "--height", std::to_string(kHeight),
          "--spp", "4", "--seed", "7", "--depth", "2", "--device", "host"};
}

/// Runs scripts/render_local.sh with `jobs` processes over the split settings `split_env`.
void render_local(const test::TempDir& dir, const std::string& scene, const std::string& out_dir,
                  const std::string& split_env, int jobs) {
  std::string cmd = "env SCENE=" + test::quote(scene) + " OUT_DIR=" + test::quote(out_dir) + " WIDTH=" +
                    std::to_string(kWidth) + " HEIGHT=" + std::to_string(kHeight) +
                    " SPP=4 SEED=7 DEPTH=2 CLRT=" + test::quote(CLRT_BINARY) + " CLRT_ARGS='--device host' " +
                    split_env + " " + test::quote(std::string(CLRT_SOURCE_DIR) + "/scripts/render_local.sh") + " " +
                    std::to_string(jobs) + " >" + test::quote(dir.path() + "/local.log") + " 2>&1";
  int status = std::system(cmd.c_str());
  REQUIRE_MESSAGE(status == 0, cmd << " failed: " << test::slurp(dir.path() + "/local.log"));
}

size_t entries(const std::string& dir) {
  size_t n = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir)) n += e.is_regular_file();
  return n;
}

std::string frame_png(const std::string& dir, int f) {
  char name[32];
  std::snprintf(name, sizeof name, "/frame_%04d.png", f);
  return dir + name;
}

/// Checks two PNGs hold the same pixels, naming the first pixel that differs.
void check_same_pixels(const std::string& got_path, const std::string& want_path) {
  Image8 got = read_png(got_path), want = read_png(want_path);
  INFO(got_path << " against " << want_path);
  REQUIRE(got.width == want.width);
  REQUIRE(got.height == want.height);
  size_t differ = 0, first = 0;
  for (size_t i = 0; i < got.rgb.size(); ++i)
    if (got.rgb[i] != want.rgb[i] && differ++ == 0) first = i / 3;
  CHECK_MESSAGE(differ == 0, differ << " bytes differ, the first at pixel (" << first % size_t(got.width) << ", "
                                    << first / size_t(got.width) << ")");
}

/// The one-process oracle: frames 0..3 at the test's settings.
std::string render_reference(const test::TempDir& dir, const std::string& scene) {
  std::string ref = dir.path() + "/ref";
  std::filesystem::create_directories(ref);
  std::vector<std::string> args = render_args(scene, ref + "/frame_%04d.png");
  args.insert(args.end(), {"--frames", "4"});
  test::Result r = test::run(dir, args);
  REQUIRE_MESSAGE(r.status == 0, r.err);
  // The deforming mesh's BLAS is rebuilt at some frame, so a range starting later must
  // replay the frames before it to trace the same tree.
  CHECK_MESSAGE(r.out.find("rebuild 1") != std::string::npos, "no frame rebuilt the BLAS:\n" << r.out);
  // Frames differ (motion and mesh frames), so a frame mixed up would be seen.
  CHECK(read_png(frame_png(ref, 1)).rgb != read_png(frame_png(ref, 2)).rgb);
  return ref;
}

}  // namespace

TEST_CASE("tiles: 4 tiles rendered by 4 processes (scripts/render_local.sh) stitch into one process's image") {
  test::TempDir dir("clrt_test_tiles");
  std::string scene = write_scene(dir), ref = render_reference(dir, scene), split = dir.path() + "/split";
  render_local(dir, scene, split, "FRAMES=2:3 TILES=2x2", 4);
  CHECK(entries(split + "/logs") == 4);
  CHECK(entries(split + "/tiles") == 8);  // 4 PNGs, 4 sidecars
  check_same_pixels(frame_png(split, 2), frame_png(ref, 2));
  TileInfo t = read_tile_info(split + "/tiles/frame_0002_tile_003.png.tile.json");
  CHECK(t.frame == 2);
  CHECK(t.tile.x == 33);
  CHECK(t.tile.y == 20);
  CHECK(t.tile.width == 34);
  CHECK(t.tile.height == 21);
  CHECK(t.spp == 4);
  CHECK(t.seed == 7);
}

TEST_CASE("tiles: a frame range split over 4 processes gives one process's frames") {
  test::TempDir dir("clrt_test_tiles");
  std::string scene = write_scene(dir), ref = render_reference(dir, scene), split = dir.path() + "/split";
  render_local(dir, scene, split, "FRAMES=0:4 TILES=1x1", 4);
  for (int f = 0; f < 4; ++f) check_same_pixels(frame_png(split, f), frame_png(ref, f));
  // A range inside the animation, in one process, gives its frames too.
  std::vector<std::string> args = render_args(scene, dir.path() + "/mid_%04d.png");
  args.insert(args.end(), {"--frames", "2:4"});
  test::Result r = test::run(dir, args);
  REQUIRE_MESSAGE(r.status == 0, r.err);
  CHECK(!std::filesystem::exists(dir.path() + "/mid_0001.png"));
  check_same_pixels(dir.path() + "/mid_0003.png", frame_png(ref, 3));
}

TEST_CASE("tiles: the renderer's tiles hold the whole image's values, whatever the thread count (host, device)" * doctest::test_suite("opencl")) {
  test::TempDir dir("clrt_test_tiles");
  World world(load_scene(write_scene(dir)));
  world.set_time(0.5);
  std::vector<std::unique_ptr<Tracer>> tracers;
  tracers.push_back(std::make_unique<HostTracer>(Precision::single, 2, Layout::wide));
  tracers.push_back(std::make_unique<HostTracer>(Precision::single, 1, Layout::wide));
  if (!list_cl_devices().empty() || std::getenv("CLRT_REQUIRE_OPENCL"))
    tracers.push_back(std::make_unique<ClTracer>(test::cl_context_or_skip(), true));
  RenderOptions o;
  o.width = kWidth, o.height = kHeight, o.spp = 5, o.seed = 3;
  RenderStats st;
  Image whole = render(world, *tracers[0], o, st);  // 2 threads
  const PixelRect rects[] = {{0, 0, 1, 1}, {66, 40, 1, 1}, {5, 7, 31, 13}, {40, 0, 27, 41}, {0, 20, 67, 1}};
  for (auto& tracer : tracers) {
    // The device against its own whole image (the host's on PoCL, but not on every device).
    o.tile = {};
    Image own = dynamic_cast<ClTracer*>(tracer.get()) ? render(world, *tracer, o, st) : whole;
    for (const PixelRect& r : rects) {
      o.tile = r;
      Image tile = render(world, *tracer, o, st);
      INFO(tracer->name() << ", tile " << r.width << "x" << r.height << " at (" << r.x << ", " << r.y << ")");
      REQUIRE(tile.width == r.width);
      REQUIRE(tile.height == r.height);
      size_t differ = 0;
      for (int y = 0; y < r.height; ++y)
        for (int x = 0; x < r.width; ++x)
          for (int c = 0; c < 3; ++c)
            differ += tile.rgb[3 * (size_t(y) * r.width + x) + c] !=
                      own.rgb[3 * ((size_t(r.y) + y) * kWidth + r.x + x) + c];
      CHECK_MESSAGE(differ == 0, differ << " values differ from the whole image's");
    }
  }
}

TEST_CASE("tiles: the scene hash follows what renders, not where the files lie") {
  test::TempDir dir("clrt_test_tiles"), copy("clrt_test_tiles"), other("clrt_test_tiles");
  std::string scene = write_scene(dir), moved = write_scene(copy), changed = write_scene(other, "[0.8, 0.6, 0.31]");
  World world(load_scene(scene));
  save_world(world, dir.path() + "/scene.clrt");
  std::string h = scene_hash(world.scene());
  CHECK(h.size() == 16);
  CHECK(scene_hash(load_scene(scene)) == h);
  CHECK(scene_hash(load_scene(moved)) == h);
  CHECK(scene_hash(load_world(dir.path() + "/scene.clrt")->scene()) == h);
  CHECK(scene_hash(load_scene(changed)) != h);
}

TEST_CASE("tiles: clrt stitch refuses gaps, overlaps, other settings, frames or scenes: one line, nothing written") {
  test::TempDir dir("clrt_test_tiles");
  std::string scene = write_scene(dir);
  test::TempDir other_dir("clrt_test_tiles");
  std::string other_scene = write_scene(other_dir, "[0.2, 0.6, 0.3]");
  auto tile = [&](const std::string& name, const std::string& rect, std::vector<std::string> more = {},
                  const std::string& from = "") {
    std::string png = dir.path() + "/" + name + ".png";
    std::vector<std::string> args = render_args(from.empty() ? scene : from, png);
    args.insert(args.end(), {"--tile", rect});
    for (size_t i = 0; i + 1 < more.size(); i += 2) {  // flag, value: replaces the flag's value
      auto at = std::find(args.begin(), args.end(), more[i]);
      if (at == args.end()) at = args.insert(args.end(), {more[i], ""});
      at[1] = more[i + 1];
    }
    test::Result r = test::run(dir, args);
    REQUIRE_MESSAGE(r.status == 0, r.err);
    return png;
  };
  std::string a = tile("a", "0,0,33,20"), b = tile("b", "33,0,34,20"), c = tile("c", "0,20,33,21"),
              d = tile("d", "33,20,34,21");
  std::string out = dir.path() + "/out.png";
  auto refused = [&](std::vector<std::string> tiles, const std::string& names, const std::vector<std::string>& also) {
    tiles.insert(tiles.begin(), {"stitch", "-o", out});
    test::check_refused(test::run(dir, tiles), names, also);
    CHECK(!std::filesystem::exists(out));
  };
  SUBCASE("the four tiles stitch, sidecars named or PNGs, in any order") {
    test::Result r = test::run(dir, {"stitch", "-o", out, d, b + ".tile.json", a, c});
    REQUIRE_MESSAGE(r.status == 0, r.err);
    Image8 whole = read_png(out);
    CHECK(whole.width == kWidth);
    CHECK(whole.height == kHeight);
  }
  SUBCASE("a gap") { refused({a, b, d}, out, {"693 pixels", "in no tile", "(0, 20)"}); }
  SUBCASE("an overlap") {
    refused({a, b, c, tile("e", "30,18,10,10"), d}, dir.path() + "/e.png", {"overlaps", "a.png"});
  }
  SUBCASE("the same tile twice") { refused({a, b, c, d, a}, a, {"overlaps"}); }
  SUBCASE("other settings") {
    refused({a, b, c, tile("e", "33,20,34,21", {"--spp", "2"})}, dir.path() + "/e.png", {"spp 2", "has 4"});
    refused({a, tile("e", "33,0,34,20", {"--seed", "8"}), c, d}, dir.path() + "/e.png", {"seed 8"});
    refused({a, b, c, tile("e", "33,20,34,21", {"--layout", "binary"})}, dir.path() + "/e.png", {"layout binary"});
    refused({a, b, c, tile("e", "33,20,34,21", {"--width", "68"})}, dir.path() + "/e.png", {"width 68"});
  }
  SUBCASE("another frame") {
    refused({a, b, tile("e", "0,20,33,21", {"--frames", "1:2"}), d}, dir.path() + "/e.png", {"frame 1", "has 0"});
  }
  SUBCASE("another scene") {
    refused({a, b, c, tile("e", "33,20,34,21", {}, other_scene)}, dir.path() + "/e.png", {"scene hash"});
  }
  SUBCASE("a PNG that is not its sidecar's tile") {
    std::filesystem::copy_file(a, d, std::filesystem::copy_options::overwrite_existing);
    refused({a, b, c, d}, d, {"33x20", "34x21"});
  }
  SUBCASE("a tile without its sidecar") {
    std::filesystem::remove(c + ".tile.json");
    refused({a, b, c, d}, c + ".tile.json", {});
  }
  SUBCASE("a sidecar edited to a tile outside the image") {
    std::string text = test::slurp(b + ".tile.json");
    size_t at = text.find("33,");
    REQUIRE(at != std::string::npos);
    dir.write("b.png.tile.json", text.replace(at, 2, "50"));
    refused({a, b, c, d}, b + ".tile.json", {"not inside"});
  }
}

TEST_CASE("tiles: bad --tile and --frames values are usage errors: one line, exit 2, nothing written") {
  test::TempDir dir("clrt_test_tiles");
  std::string scene = write_scene(dir);
  test::TempDir out_dir("clrt_test_tiles_out");
  std::string out = out_dir.path() + "/out.png";
  for (const char* bad : {"0,0,0,10", "0,0,10,0", "60,0,10,10", "0,35,10,10", "67,0,1,1", "0,0,68,41", "1,2,3",
                          "1,2,3,4,5", "-1,0,4,4", "a,0,4,4", "", "0,0,99999999999,1"}) {
    std::vector<std::string> args = render_args(scene, out);
    args.insert(args.end(), {"--tile", bad});
    test::check_usage_error(test::run(dir, args), {std::string("--tile ") + bad});
    CHECK(out_dir.list().empty());
  }
  for (const char* bad : {"0", "3:3", "5:2", ":4", "2:", "a:b", "1:2:3", "-1:2", "100001", "0:100001"}) {
    std::vector<std::string> args = render_args(scene, out);
    args.insert(args.end(), {"--frames", bad});
    test::check_usage_error(test::run(dir, args), {std::string("--frames ") + bad});
    CHECK(out_dir.list().empty());
  }
}
