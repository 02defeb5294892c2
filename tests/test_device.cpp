// The OpenCL kernels on PoCL (or any device) against the host tracer, ray by ray.
#include <doctest/doctest.h>

#include <array>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "cli_util.h"
#include "core/error.h"
#include "device_util.h"
#include "oracle.h"
#include "render/render.h"
#include "trace/cl_tracer.h"
#include "trace/host_tracer.h"
#include "trace/kernel_source.h"
#include "trace/ray_io.h"

using namespace clrt;

// Every case here opens an OpenCL device: ctest label "opencl" (tests/doctest_labels.cmake).
TEST_SUITE_BEGIN("opencl");

namespace {

/// The largest relative difference of t from the host's that a device without correctly rounded
/// division may show on the same triangle. OpenCL C allows a single-precision divide 2.5 ulps off
/// (OpenCL 1.2, 7.4) where -cl-fp32-correctly-rounded-divide-sqrt is not offered; t comes out of
/// one division of the triangle test, so 8 float ulps hold it with room. Measured on rusticl's
/// llvmpipe (Mesa 22.3.6, 2026-12-21): 0 over every suite below, its answers bit-identical in
/// practice (the MESSAGE lines print the figure per suite).
constexpr double kInexactRelT = 8.0 * 1.1920929e-7;

/// Closest and any-hit of the kernels on every OpenCL implementation installed
/// (test::cl_contexts_or_skip) must equal the host tracer's bit for bit: same algorithm, same
/// float arithmetic (contraction off on both sides, correctly rounded division). A device that
/// rounds division otherwise (test::bit_exact says so) must still find the same triangles, at
/// t within kInexactRelT.
void compare_device_host(const World& world, const std::vector<RtRay>& rays, const char* what,
                         bool expect_single, bool occlusion_variant, Layout layout) {
  HostTracer host(Precision::single, 0, layout);
  host.set_scene(world.buffers());
  std::vector<RtHit> dh, hh;
  host.closest(rays, hh);
  std::vector<uint8_t> docc, hocc;
  if (occlusion_variant) host.occluded(rays, hocc);
  for (const std::shared_ptr<ClContext>& ctx : test::cl_contexts_or_skip()) {
    const std::string on = test::describe(*ctx);
    ClTracer device(ctx, occlusion_variant, "trace.cl", {}, layout);
    device.set_scene(world.buffers());
    CHECK(device.variant().single == expect_single);
    CHECK(device.variant().occlusion == occlusion_variant);
    CHECK(device.variant().layout == layout);
    device.closest(rays, dh);
    bool exact = test::bit_exact(*ctx);
    size_t hits = 0, differ = 0, t_differ = 0, t_outside = 0, steps_differ = 0;
    double max_rel_t = 0;
    std::string first;
    for (size_t i = 0; i < rays.size(); ++i) {
      hits += hh[i].instance_id != RT_INVALID;
      bool ids = dh[i].instance_id == hh[i].instance_id && dh[i].prim_id == hh[i].prim_id;
      bool t_same = std::memcmp(&dh[i].t, &hh[i].t, 4) == 0 && std::memcmp(&dh[i].u, &hh[i].u, 8) == 0;
      double rel_t = hh[i].instance_id == RT_INVALID ? 0.0 : std::fabs(double(dh[i].t) - hh[i].t) / std::fabs(double(hh[i].t));
      if (ids) max_rel_t = std::max(max_rel_t, rel_t);
      bool t_ok = exact ? t_same : !(rel_t > kInexactRelT);
      if (!ids) differ++;
      if (ids && !t_same) t_differ++;
      if (ids && !t_ok) t_outside++;
      steps_differ += dh[i].steps != hh[i].steps;
      if ((!ids || !t_ok) && first.empty())
        first = "ray " + std::to_string(i) + ": device t=" + std::to_string(dh[i].t) + " inst " +
                std::to_string(dh[i].instance_id) + " prim " + std::to_string(dh[i].prim_id) + ", host t=" +
                std::to_string(hh[i].t) + " inst " + std::to_string(hh[i].instance_id) + " prim " +
                std::to_string(hh[i].prim_id);
    }
    MESSAGE(std::string(what) << " on " << on << " [" << device.variant().describe() << "]: " << rays.size() << " rays, " << hits
                 << " hits, ids differ " << differ << ", t/u/v bits differ " << t_differ << " (max relative t "
                 << max_rel_t << "), node visits differ " << steps_differ);
    CHECK_MESSAGE(differ == 0, std::string(what) << " on " << on << ": " << first);
    CHECK_MESSAGE(t_outside == 0, std::string(what) << " on " << on << ": " << t_outside << " hits' t "
                                       << std::string(exact ? "not bit-identical" : "beyond the tolerance") << "; " << first);
    if (exact) CHECK_MESSAGE(steps_differ == 0, std::string(what) << " on " << on << ": the walks visited different nodes");
    if (!occlusion_variant) continue;
    device.occluded(rays, docc);
    size_t occ_differ = 0;
    for (size_t i = 0; i < rays.size(); ++i) occ_differ += docc[i] != hocc[i];
    CHECK_MESSAGE(occ_differ == 0, std::string(what) << " on " << on << ": " << occ_differ << " occlusion answers differ");
  }
}

}  // namespace

TEST_CASE("layout probe: device sizes and offsets equal the host's, on every OpenCL implementation") {
  std::vector<cl_uint> expected;
#define CLRT_SIZE(T, size) expected.push_back(cl_uint(sizeof(T)));
#define CLRT_OFFSET(T, f, off) expected.push_back(cl_uint(offsetof(T, f)));
  RT_LAYOUT(CLRT_OFFSET, CLRT_SIZE)
#undef CLRT_SIZE
#undef CLRT_OFFSET
  std::vector<const char*> names;
#define CLRT_SIZE(T, size) names.push_back("sizeof(" #T ")");
#define CLRT_OFFSET(T, f, off) names.push_back(#T "." #f);
  RT_LAYOUT(CLRT_OFFSET, CLRT_SIZE)
#undef CLRT_SIZE
#undef CLRT_OFFSET
  for (const std::shared_ptr<ClContext>& ctx : test::cl_contexts_or_skip()) {
    cl::Program& program = ctx->program("probe.cl", {});
    cl::Kernel k(program, "rt_probe_layout");
    cl::Buffer out = ctx->buffer(CL_MEM_WRITE_ONLY, expected.size() * 4, "probe");
    k.setArg(0, out);
    ctx->queue().enqueueNDRangeKernel(k, cl::NullRange, cl::NDRange(1));
    std::vector<cl_uint> got(expected.size(), 0xDEADBEEFu);
    ctx->queue().enqueueReadBuffer(out, CL_TRUE, 0, got.size() * 4, got.data());
    for (size_t i = 0; i < expected.size(); ++i) {
      INFO(test::describe(*ctx) << ": " << names[i]);
      CHECK(got[i] == expected[i]);
    }
  }
}

TEST_CASE("kernels vs host: real meshes (single variant)") {
  for (const char* f : {"bunny.obj", "dragon_871k.obj"}) {
    World world(load_scene(test::cached_mesh(f)));
    for (Layout l : {Layout::binary, Layout::wide, Layout::compressed}) compare_device_host(world, test::mixed_rays(world, 100000, 99), f, true, true, l);
  }
}

TEST_CASE("kernels vs host: real meshes and an anchor scene built at the fast and high qualities (wide layout)") {
  for (const char* f : {"bunny.obj", "dragon_48k.obj", "armadillos.json"}) {
    std::string path = std::string(f).find(".json") != std::string::npos
                           ? std::string(CLRT_ASSET_DIR) + "/scenes/" + f : test::cached_mesh(f);
    for (BuildQuality q : {BuildQuality::fast, BuildQuality::high}) {
      WorldOptions o;
      o.blas.quality = q;
      World world(load_scene(path), o);
      const std::string what = std::string(f) + " " + quality_name(q);
      compare_device_host(world, test::mixed_rays(world, 50000, 11), what.c_str(), world.buffers().single, true,
                          Layout::wide);
    }
  }
}

TEST_CASE("kernels vs host: anchor scenes (tlas variant)") {
  for (const char* f : {"armadillos.json", "swarm.json", "mixed.json"}) {
    World world(load_scene(std::string(CLRT_ASSET_DIR) + "/scenes/" + f));
    for (Layout l : {Layout::binary, Layout::wide, Layout::compressed}) compare_device_host(world, test::mixed_rays(world, 50000, 5), f, false, true, l);
  }
}

TEST_CASE("kernels vs host: tlas variant without the occlusion kernel") {
  World world(load_scene(std::string(CLRT_ASSET_DIR) + "/scenes/mixed.json"));
  for (Layout l : {Layout::binary, Layout::wide, Layout::compressed}) compare_device_host(world, test::mixed_rays(world, 20000, 6), "mixed.json", false, false, l);
}

TEST_CASE("closest/occluded on small and reused batches: results in the caller's vectors, as the host's") {
  // On a device in host memory (PoCL) the kernels write the caller's vectors in place: one
  // ray gives a 1-byte occlusion buffer, and a vector reused across calls must be rewritten.
  World world(load_scene(std::string(CLRT_ASSET_DIR) + "/scenes/mixed.json"));
  auto ctx = test::cl_context_or_skip();
  ClTracer device(ctx, true, "trace.cl", {}, Layout::wide);
  device.set_scene(world.buffers());
  HostTracer host(Precision::single, 0, Layout::wide);  // the same layout: answers bit for bit
  host.set_scene(world.buffers());
  std::vector<RtRay> all = test::mixed_rays(world, 200, 7);
  std::vector<RtHit> dh(all.size()), hh;
  std::vector<uint8_t> docc(all.size(), 7), hocc;
  for (size_t n : {size_t(1), size_t(3), size_t(17), all.size()}) {
    std::vector<RtRay> rays(all.end() - long(n), all.end());
    for (RtHit& h : dh) h.t = -1, h.prim_id = 12345;  // stale answers the call must replace
    device.closest(rays, dh);
    host.closest(rays, hh);
    device.occluded(rays, docc);
    host.occluded(rays, hocc);
    REQUIRE(dh.size() == n);
    REQUIRE(docc.size() == n);
    for (size_t i = 0; i < n; ++i) {
      CHECK_MESSAGE((dh[i].instance_id == hh[i].instance_id && dh[i].prim_id == hh[i].prim_id &&
                     (dh[i].t == hh[i].t || (std::isinf(dh[i].t) && std::isinf(hh[i].t)))),
                    n << " rays, ray " << i << ": device t=" << dh[i].t << " prim " << dh[i].prim_id << ", host t="
                      << hh[i].t << " prim " << hh[i].prim_id);
      CHECK_MESSAGE(docc[i] == hocc[i], n << " rays, ray " << i << ": occlusion " << int(docc[i]) << " vs "
                                          << int(hocc[i]));
    }
  }
}

TEST_CASE("buffers over CL_DEVICE_MAX_MEM_ALLOC_SIZE fail with a clear message") {
  auto ctx = test::cl_context_or_skip();
  size_t too_big = size_t(ctx->info().max_alloc) + 1;
  try {
    ctx->buffer(CL_MEM_READ_ONLY, too_big, "test buffer");
    FAIL("no error for a buffer over the limit");
  } catch (const Error& e) {
    std::string msg = e.what();
    CHECK(msg.find("CL_DEVICE_MAX_MEM_ALLOC_SIZE") != std::string::npos);
    CHECK(msg.find("test buffer") != std::string::npos);
  }
}

TEST_CASE("a kernel that fails to build reports the build log in one line, naming the file and the header at fault") {
  test::cl_context_or_skip();
  // The built-in sources (their includes expanded with #line) and the folder's (with -I).
  for (const std::string& folder : {std::string(), std::string(CLRT_SOURCE_DIR) + "/kernels"}) {
    ClContext ctx("cl");
    ctx.set_kernel_folder(folder);
    std::string file = folder.empty() ? "kernels/trace.cl (built in): " : folder + "/trace.cl: ";
    try {
      ctx.program("trace.cl", {"RtRay=struct"});
      FAIL("no error for a broken build");
    } catch (const Error& e) {
      std::string msg = e.what();
      INFO(msg);
      CHECK(msg.rfind(file, 0) == 0);
      CHECK(msg.find("clBuildProgram failed") != std::string::npos);
      CHECK(msg.find("build log") != std::string::npos);
      CHECK(msg.find("rt_types.h:") != std::string::npos);  // where RtRay is defined
      CHECK(msg.find('\n') == std::string::npos);
    }
  }
}

TEST_CASE("kernels built from the built-in sources give the hits and images of kernels built from the folder") {
  test::cl_context_or_skip();
  std::shared_ptr<ClContext> contexts[2] = {std::make_shared<ClContext>("cl"), std::make_shared<ClContext>("cl")};
  contexts[0]->set_kernel_folder("");
  contexts[1]->set_kernel_folder(std::string(CLRT_SOURCE_DIR) + "/kernels");
  const std::string scenes = std::string(CLRT_ASSET_DIR) + "/scenes/";
  for (const auto& entry : {std::pair<std::string, Layout>{test::cached_mesh("bunny.obj"), Layout::binary},
                            {test::cached_mesh("bunny.obj"), Layout::wide},
                            {test::cached_mesh("bunny.obj"), Layout::compressed},
                            {scenes + "mixed.json", Layout::wide}}) {
    // Named copies, not a structured binding: clang 14 cannot capture those in doctest's INFO.
    const std::string path = entry.first;
    const Layout layout = entry.second;
    World world(load_scene(path));
    std::vector<RtRay> rays = test::mixed_rays(world, 20000, 13);
    std::vector<RtHit> hits[2];
    std::vector<uint8_t> occluded[2];
    std::string variant;
    for (int k = 0; k < 2; ++k) {
      ClTracer tracer(contexts[k], true, "trace.cl", {}, layout);
      tracer.set_scene(world.buffers());
      tracer.closest(rays, hits[k]);
      tracer.occluded(rays, occluded[k]);
      variant = tracer.variant().describe();
    }
    INFO(path << " [" << variant << "]");
    REQUIRE(hits[0].size() == rays.size());
    REQUIRE(hits[1].size() == rays.size());
    size_t differ = 0, first = 0;
    for (size_t i = 0; i < rays.size(); ++i)
      if (std::memcmp(&hits[0][i], &hits[1][i], sizeof(RtHit)) != 0 && differ++ == 0) first = i;
    CHECK_MESSAGE(differ == 0, differ << " hits differ, the first of ray " << first << ": built-in t=" << hits[0][first].t
                                      << " prim " << hits[0][first].prim_id << ", folder t=" << hits[1][first].t
                                      << " prim " << hits[1][first].prim_id);
    CHECK(occluded[0] == occluded[1]);
  }
  // render.cl: trace.cl and the shading headers, rt_types.h included again by rt_camera.h.
  World world(load_scene(scenes + "mixed.json"));
  RenderOptions o;
  o.width = 96;
  o.height = 54;
  o.spp = 2;
  Image images[2];
  for (int k = 0; k < 2; ++k) {
    ClTracer tracer(contexts[k], true);
    RenderStats st;
    images[k] = render(world, tracer, o, st);
  }
  REQUIRE(images[0].rgb.size() == images[1].rgb.size());
  size_t differ = 0;
  for (size_t i = 0; i < images[0].rgb.size(); ++i)
    differ += std::memcmp(&images[0].rgb[i], &images[1].rgb[i], sizeof(float)) != 0;
  CHECK_MESSAGE(differ == 0, differ << " of " << images[0].rgb.size() << " channel values differ");
}

TEST_CASE("the context counts the bytes of its live buffers and refuses past CL_DEVICE_GLOBAL_MEM_SIZE") {
  auto ctx = test::cl_context_or_skip();
  size_t before = ctx->live_bytes();
  {
    cl::Buffer a = ctx->buffer(CL_MEM_READ_WRITE, 1 << 20, "a");
    cl::Buffer b = ctx->buffer(CL_MEM_READ_WRITE, 3 << 20, "b");
    CHECK(ctx->live_bytes() == before + (4u << 20));
  }
  ctx->queue().finish();
  CHECK_MESSAGE(ctx->live_bytes() == before, "released buffers are not given back: " << ctx->live_bytes() - before);
  // Room for one more buffer of max_alloc is only there while the total stays under the
  // global memory: fill the rest with buffers the driver need not back (never written).
  size_t global = size_t(ctx->info().global_mem), chunk = size_t(ctx->info().max_alloc);
  std::vector<cl::Buffer> held;
  std::string msg;
  try {
    for (size_t i = 0; i <= global / chunk + 1; ++i) held.push_back(ctx->buffer(CL_MEM_READ_WRITE, chunk, "filler " + std::to_string(i)));
  } catch (const Error& e) {
    msg = e.what();
  }
  INFO(held.size() << " buffers of " << (chunk >> 20) << " MiB held, global memory " << (global >> 20) << " MiB");
  CHECK(held.size() == (global - before) / chunk);
  CHECK(msg.find("out of device memory") != std::string::npos);
  CHECK(msg.find("CL_DEVICE_GLOBAL_MEM_SIZE") != std::string::npos);
  CHECK(msg.find("filler " + std::to_string(held.size())) != std::string::npos);
  held.clear();
  ctx->queue().finish();
  CHECK(ctx->live_bytes() == before);
}

namespace {

/// A lit quad facing the camera: quad.obj and s.json in dir; returns the scene's path.
std::string write_quad_scene(const test::TempDir& dir) {
  dir.write("quad.obj", "v -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\nf 1 2 3 4\n");
  return dir.write("s.json", R"({"meshes": [{"name": "q", "file": "quad.obj"}],
    "instances": [{"mesh": "q"}], "camera": {"eye": [0, 0, 3], "target": [0, 0, 0]},
    "lights": [{"type": "point", "position": [0, 1, 2], "intensity": [5, 5, 5]}]})");
}

}  // namespace

TEST_CASE("clrt render on a device too small for the image: one line, exit 1, no PNG") {
  auto ctx = test::cl_context_or_skip();
  test::TempDir dir("clrt_test_device");
  // PoCL's POCL_MEMORY_LIMIT=1 makes its CPU device report 1 GiB of global memory and 256 MiB
  // per buffer; other drivers do not know the variable.
  test::Result devices = test::run(dir, {"devices"}, "POCL_MEMORY_LIMIT=1");
  if (devices.out.find("global memory 1024 MiB, max allocation 256 MiB") == std::string::npos) {
    MESSAGE("SKIPPED: the first OpenCL device does not take POCL_MEMORY_LIMIT: " << devices.out);
    std::exit(77);
  }
  std::string scene = write_quad_scene(dir);
  std::string png = dir.path() + "/out.png";
  auto render = [&](int w, int h) {
    return test::run(dir, {"render", scene, "-o", png, "--width", std::to_string(w), "--height", std::to_string(h),
                           "--device", "cl:0:0"}, "POCL_MEMORY_LIMIT=1");
  };
  // 2800 x 2800 needs 245 MiB for the rays, under the per-buffer limit, and 145 bytes a pixel
  // in all (rays, hits, weights, one shadow ray each, its weight and flag, the image): 1.1 GiB.
  test::check_refused(render(2800, 2800), "cl:0:0", {"out of device memory", "CL_DEVICE_GLOBAL_MEM_SIZE"});
  // 4000 x 4000: 488 MiB of rays in one buffer.
  test::check_refused(render(4000, 4000), "cl:0:0", {"out of device memory", "CL_DEVICE_MAX_MEM_ALLOC_SIZE", "'rays'"});
  CHECK(dir.list() == std::vector<std::string>{"quad.obj", "s.json"});
  // The same device and scene render a smaller image.
  test::Result ok = render(320, 320);
  CHECK_MESSAGE(ok.status == 0, ok.err);
  CHECK(dir.list() == std::vector<std::string>{"out.png", "quad.obj", "s.json"});
}

TEST_CASE("kernels that fail to build or cannot be read: one line naming the file, exit 1, no output") {
  auto ctx = test::cl_context_or_skip();
  test::TempDir dir("clrt_test_device");
  std::string scene = write_quad_scene(dir);
  std::filesystem::create_directory(dir.path() + "/out");
  // A copy of the kernels with trace.cl broken, and an empty kernel directory.
  std::string broken = dir.path() + "/broken", empty = dir.path() + "/empty";
  std::filesystem::create_directory(broken);
  size_t count = 0;
  const EmbeddedKernel* files = embedded_kernels(count);
  for (size_t i = 0; i < count; ++i) std::ofstream(broken + "/" + files[i].name, std::ios::binary) << files[i].text();
  std::filesystem::create_directory(empty);
  std::ofstream(broken + "/trace.cl", std::ios::app) << "\nthis is not OpenCL C;\n";
  std::string rays = dir.write("out/rays.bin", std::string(reinterpret_cast<const char*>(std::array<float, 8>{0, 0, 3, 0, 0, 0, -1, INFINITY}.data()), 32));
  for (const auto& [kernels, expect] : {std::pair<std::string, std::string>{broken, "clBuildProgram failed"},
                                        {empty, "No such file"}}) {
    std::string env = "CLRT_KERNEL_DIR=" + kernels;
    test::check_refused(test::run(dir, {"render", scene, "-o", dir.path() + "/out/x.png", "--width", "16", "--height",
                                        "16", "--device", "cl:0:0"}, env),
                        kernels + "/", {expect});
    test::check_refused(test::run(dir, {"trace", scene, "--rays", rays, "--hits", dir.path() + "/out/h.bin", "--device",
                                        "cl:0:0"}, env),
                        kernels + "/", {expect});
    CHECK(dir.list("/out") == std::vector<std::string>{"rays.bin"});
  }
}


TEST_CASE("a copy of the clrt binary alone traces on the device with the built-in kernels, as the host does") {
  auto ctx = test::cl_context_or_skip();
  test::TempDir dir("clrt_test_device");
  std::string clrt = dir.path() + "/clrt";
  // The copy stripped of debug information (which names the source files, kernels/*.h among
  // them, in the sanitizer build): then nothing in it names the source tree's kernel folder,
  // so it cannot read from there.
  const std::string strip = "objcopy --strip-debug '" + std::string(CLRT_BINARY) + "' '" + clrt + "'";
  REQUIRE_MESSAGE(std::system(strip.c_str()) == 0, strip);
  std::string bytes = test::slurp(clrt), kernels = std::string(CLRT_SOURCE_DIR) + "/kernels";
#if defined(__has_feature)
#if __has_feature(address_sanitizer)
#define CLRT_TEST_SANITIZED 1
#endif
#endif
#ifndef CLRT_TEST_SANITIZED
  CHECK_MESSAGE(bytes.find(kernels) == std::string::npos, "the binary holds the path " << kernels);
#else
  // The sanitizers' diagnostics keep the source file names of the shared headers in the code
  // itself; the trace below still runs with no kernel folder named anywhere.
  MESSAGE("sanitizer build: the binary names its source files for diagnostics; path check left to the plain build");
#endif
  std::string scene = test::cached_mesh("bunny.obj");
  World world(load_scene(scene));
  std::string rays = dir.path() + "/rays.bin";
  const size_t ray_count = test::mixed_rays(world, 5000, 21).size();  // and the camera's at 320x180
  write_rays(rays, test::mixed_rays(world, 5000, 21));
  for (bool occlusion : {false, true}) {
    std::string answers[2];
    for (int k = 0; k < 2; ++k) {
      std::string out = dir.path() + "/out_" + std::to_string(k) + ".bin";
      std::vector<std::string> args = {"trace", scene, "--rays", rays, "--hits", out, "--device", k ? "host" : "cl"};
      if (occlusion) args.push_back("--occlusion");
      test::Result r = test::run(dir, args, "-u CLRT_KERNEL_DIR", clrt);
      INFO(r.command);
      REQUIRE_MESSAGE(r.status == 0, "exit status " << r.status << ", stderr: " << r.err);
      answers[k] = test::slurp(out);
    }
    CHECK(answers[0].size() == (occlusion ? ray_count : ray_count * kHitRecordBytes));
    CHECK_MESSAGE(answers[0] == answers[1], std::string(occlusion ? "occlusion" : "closest hits")
                                                << ": the device's output differs from the host's");
  }
}

TEST_CASE("trace and render on every OpenCL implementation: a kernel time is the device's or, said once, the host clock's, never 0") {
  test::TempDir dir("clrt_test_clock");
  const std::string scene = std::string(CLRT_ASSET_DIR) + "/scenes/armadillos.json";
  const std::string rays = dir.path() + "/rays.bin";
  test::Result made = test::run(dir, {"rays", scene, "-o", rays, "--width", "320", "--height", "180"});
  REQUIRE_MESSAGE(made.status == 0, made.command << ": " << made.err);
  const std::string note = "note: kernel time from the host clock: ";
  auto count = [](const std::string& text, const std::string& what) {
    size_t n = 0;
    for (size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) n++;
    return n;
  };
  for (const std::shared_ptr<ClContext>& ctx : test::cl_contexts_or_skip()) {
    const std::string spec = ctx->info().spec(), on = test::describe(*ctx);
    test::Result r = test::run(dir, {"trace", scene, "--rays", rays, "--hits", dir.path() + "/h.bin", "--device", spec,
                                     "--reps", "2"});
    REQUIRE_MESSAGE(r.status == 0, r.command << ": " << r.err);
    // "57600 rays, first pass: trace 12.34 ms (transfers ...), N Mrays/s"
    size_t at = r.out.find("first pass: trace ");
    REQUIRE_MESSAGE(at != std::string::npos, on << ": " << r.out);
    double first_ms = std::atof(r.out.c_str() + at + std::strlen("first pass: trace "));
    at = r.out.find("trace median ");
    REQUIRE_MESSAGE(at != std::string::npos, on << ": " << r.out);
    double median_ms = std::atof(r.out.c_str() + at + std::strlen("trace median "));
    MESSAGE(on << ": first pass " << first_ms << " ms, median " << median_ms << " ms, "
               << std::string(count(r.out, note) ? "host clock" : "device clock"));
    // 57,600 camera rays through 257 instances take milliseconds on any CPU implementation: a
    // time printed as 0.00 is a broken clock, not a fast device.
    CHECK_MESSAGE(first_ms > 0.0, on << ": " << r.out);
    CHECK_MESSAGE(median_ms > 0.0, on << ": " << r.out);
    CHECK_MESSAGE(count(r.out, note) <= 1, on << ": the note is said once: " << r.out);
    if (ctx->info().platform_name == "rusticl")  // Mesa 22.3's llvmpipe stamps its events 0, 1, 2, 3
      CHECK_MESSAGE(count(r.out, note + "the device's profiling timestamps read 0") == 1, on << ": " << r.out);
    test::Result png = test::run(dir, {"render", scene, "-o", dir.path() + "/a.png", "--width", "160", "--height", "90",
                                       "--device", spec});
    REQUIRE_MESSAGE(png.status == 0, png.command << ": " << png.err);
    at = png.out.find(" ms, trace ");
    REQUIRE_MESSAGE(at != std::string::npos, on << ": " << png.out);
    CHECK_MESSAGE(std::atof(png.out.c_str() + at + std::strlen(" ms, trace ")) > 0.0, on << ": " << png.out);
    CHECK_MESSAGE(count(png.out, note) == count(r.out, note), on << ": trace and render time the kernels alike: " << png.out);
  }
}

TEST_SUITE_END();
