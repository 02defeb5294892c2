// .clrt files: save -> load -> trace round trips on host and device, and rejection of
// truncated, corrupt and other-version files.
#include <doctest/doctest.h>

#include <cstdio>
#include <cstring>
#include <unistd.h>

#include "bvh/serialize.h"
#include "core/error.h"
#include "core/file_util.h"
#include "device_util.h"
#include "oracle.h"
#include "render/render.h"
#include "trace/cl_tracer.h"
#include "trace/host_tracer.h"

using namespace clrt;

namespace {

std::string temp_path(const char* name) { return "/tmp/clrt_test_" + std::to_string(getpid()) + "_" + name; }

std::vector<RtHit> trace(Tracer& t, const World& w, const std::vector<RtRay>& rays) {
  t.set_scene(w.buffers());
  std::vector<RtHit> hits;
  t.closest(rays, hits);
  return hits;
}

bool same_hits(const std::vector<RtHit>& a, const std::vector<RtHit>& b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i)
    if (std::memcmp(&a[i], &b[i], 20) != 0) return false;
  return true;
}

}  // namespace

TEST_CASE("serialise -> load -> trace gives the same hits (host and device)") {
  World built(load_scene(std::string(CLRT_ASSET_DIR) + "/scenes/mixed.json"));
  std::string path = temp_path("mixed.clrt");
  save_world(built, path);
  auto loaded = load_world(path);
  std::remove(path.c_str());
  REQUIRE(loaded->scene().instances.size() == built.scene().instances.size());
  CHECK(loaded->buffers().nodes.size() == built.buffers().nodes.size());
  CHECK(loaded->buffers().tris.size() == built.buffers().tris.size());
  std::vector<RtRay> rays = camera_rays(built.scene(), 320, 180);
  HostTracer host;
  std::vector<RtHit> a = trace(host, built, rays), b = trace(host, *loaded, rays);
  CHECK_MESSAGE(same_hits(a, b), "host hits differ after a round trip");
  ClTracer device(test::cl_context_or_skip(), false);
  std::vector<RtHit> c = trace(device, *loaded, rays);
  CHECK_MESSAGE(same_hits(a, c), "device hits on the loaded file differ from host hits on the built scene");
}

TEST_CASE("truncated, corrupt and other-version .clrt files are rejected with a message") {
  World built(load_scene(test::cached_mesh("bunny.obj")));
  std::string path = temp_path("bunny.clrt");
  save_world(built, path);
  std::string good = read_file(path);
  auto expect_error = [&](const std::string& bytes, const char* needle, const char* what) {
    write_file_atomic(path, bytes);
    INFO(what);
    try {
      load_world(path);
      FAIL("accepted " << what);
    } catch (const Error& e) {
      std::string msg = e.what();
      CHECK_MESSAGE(msg.find(path) != std::string::npos, msg);
      CHECK_MESSAGE(msg.find(needle) != std::string::npos, msg);
    }
  };
  expect_error(good.substr(0, 20), "too short", "a cut header");
  expect_error(good.substr(0, good.size() / 2), "truncated", "half a file");
  std::string flipped = good;
  flipped[good.size() / 2] ^= 0x40;
  expect_error(flipped, "checksum", "a flipped payload byte");
  std::string magic = good;
  magic[0] = 'X';
  expect_error(magic, "bad magic", "a wrong magic");
  std::string version = good;
  version[8] = 99;  // format version
  expect_error(version, "format version", "a future format version");
  std::string layout = good;
  layout[12] = 99;  // layout version
  expect_error(layout, "layout version", "another layout version");
  std::string endian = good;
  std::swap(endian[16], endian[19]);
  expect_error(endian, "byte order", "the other byte order");
  expect_error("", "too short", "an empty file");
  std::remove(path.c_str());
}
