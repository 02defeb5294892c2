// .clrt files: save -> load -> trace round trips on host and device, and rejection of
// truncated, corrupt and other-version files.
#include <doctest/doctest.h>

#include <nlohmann/json.hpp>

#include <cstdio>
#include <filesystem>
#include <functional>
#include <cstring>
#include <signal.h>
#include <sys/resource.h>
#include <unistd.h>

#include "world/clrt_file.h"
#include "core/error.h"
#include "core/file_util.h"
#include "device_util.h"
#include "mesh_gen.h"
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

/// .clrt bytes with the scene JSON section's text (the first section, right after the 56-byte
/// header) replaced by edit(text), then resealed (payload size and checksum recomputed).
std::string forge_text(const std::string& good, const std::function<void(std::string&)>& edit) {
  const size_t header = 56, head = 16;
  REQUIRE(good.size() >= header + head);
  uint64_t n;
  std::memcpy(&n, good.data() + header + 8, 8);
  REQUIRE(header + head + n <= good.size());
  std::string text = good.substr(header + head, size_t(n));
  edit(text);
  uint64_t m = text.size();
  std::string out = good.substr(0, header + 8);
  out.append(reinterpret_cast<const char*>(&m), 8);
  out += text;
  out += good.substr(header + head + size_t(n));
  reseal_clrt(out);
  return out;
}

/// The same with the section edited as JSON.
std::string forge(const std::string& good, const std::function<void(nlohmann::json&)>& edit) {
  return forge_text(good, [&](std::string& text) {
    nlohmann::json j = nlohmann::json::parse(text);
    edit(j);
    text = j.dump();
  });
}

/// An instance record of the instances section (format 4, docs/formats.md): 240 bytes.
struct Record {
  double matrix[16], color[3], mirror, spin_axis[3], spin, bounce[3], period, phase;
  uint32_t mesh, mask;
};
static_assert(sizeof(Record) == 240, "the documented record");

/// .clrt bytes with the first instance record (the instances section follows the scene
/// section) edited as JSON of the scene section's old instance form, then resealed.
std::string forge_instance(const std::string& good, const std::function<void(nlohmann::json&)>& edit) {
  const size_t header = 56, head = 16;
  uint64_t n, m;
  std::memcpy(&n, good.data() + header + 8, 8);
  const size_t at = header + head + size_t(n);
  std::memcpy(&m, good.data() + at + 8, 8);
  REQUIRE(m >= sizeof(Record));
  Record r;
  std::memcpy(&r, good.data() + at + head, sizeof r);
  using json = nlohmann::json;
  auto vec = [](const double* v) { return json::array({v[0], v[1], v[2]}); };
  json j = {{"matrix", std::vector<double>(r.matrix, r.matrix + 16)}, {"color", vec(r.color)}, {"mirror", r.mirror},
            {"mesh", r.mesh},
            {"motion", {{"spin_axis", vec(r.spin_axis)}, {"spin", r.spin}, {"bounce", vec(r.bounce)},
                        {"period", r.period}, {"phase", r.phase}}}};
  edit(j);
  auto put = [](const json& v, double* out, size_t count) {
    for (size_t k = 0; k < count; ++k) out[k] = v.at(k).get<double>();
  };
  put(j["matrix"], r.matrix, 16), put(j["color"], r.color, 3), put(j["motion"]["spin_axis"], r.spin_axis, 3);
  put(j["motion"]["bounce"], r.bounce, 3);
  r.mirror = j["mirror"], r.spin = j["motion"]["spin"], r.period = j["motion"]["period"], r.phase = j["motion"]["phase"];
  r.mesh = j["mesh"];
  std::string out = good;
  std::memcpy(&out[at + head], &r, sizeof r);
  reseal_clrt(out);
  return out;
}

}  // namespace

TEST_CASE("serialise -> load -> trace gives the same hits (host and device)" * doctest::test_suite("opencl")) {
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

TEST_CASE("a .clrt of several meshes is read once, into the flattened arrays: held BLASes, the built world's arrays byte for byte, and edits after the load as on the built world") {
  const std::string scene = std::string(CLRT_ASSET_DIR) + "/scenes/mixed.json";
  World built(load_scene(scene));
  REQUIRE(built.scene().meshes.size() == 3);
  const std::string path = temp_path("held.clrt");
  save_world(built, path);
  auto same_bytes = [](const auto& a, const auto& b) {
    return a.size() == b.size() && (a.size() == 0 || std::memcmp(a.data(), b.data(), a.size() * sizeof(a[0])) == 0);
  };
  auto same_world = [&](const World& x, const World& y, const std::string& what) {
    INFO(what);
    CHECK(same_bytes(x.buffers().nodes, y.buffers().nodes));
    CHECK(same_bytes(x.buffers().tris, y.buffers().tris));
    CHECK(same_bytes(x.buffers().wide_nodes, y.buffers().wide_nodes));
    CHECK(same_bytes(x.buffers().packets, y.buffers().packets));
    CHECK(same_bytes(x.buffers().instances, y.buffers().instances));
    CHECK(same_bytes(x.buffers().wide_tlas, y.buffers().wide_tlas));
    std::vector<RtRay> rays = camera_rays(y.scene(), 160, 90);
    HostTracer host(Precision::single, 0, Layout::wide);
    CHECK(same_hits(trace(host, x, rays), trace(host, y, rays)));
  };
  {
    auto loaded = load_world(path);
    for (size_t m = 0; m < 3; ++m) {
      INFO("mesh " << m);
      const Blas &h = loaded->blas(m), &b = built.blas(m);
      CHECK(h.is_held());
      CHECK(h.sizes().nodes == b.sizes().nodes);
      CHECK(h.sizes().tris == b.sizes().tris);
      CHECK(h.sizes().wide_nodes == b.sizes().wide_nodes);
      CHECK(h.sizes().packets == b.sizes().packets);
      CHECK(h.stats().sah_cost == b.stats().sah_cost);
      CHECK(h.stats().depth == b.stats().depth);
      CHECK(same_bytes(std::vector<Aabb>{h.bounds()}, std::vector<Aabb>{b.bounds()}));
      CHECK_THROWS_WITH_AS(h.nodes(), doctest::Contains("internal"), Error);
    }
    same_world(*loaded, built, "loaded against built");
    // Given back, each BLAS's arrays are the built BLAS's (indices relative again).
    const std::vector<Blas>& given = loaded->blases();
    for (size_t m = 0; m < 3; ++m) {
      INFO("mesh " << m);
      CHECK(!given[m].is_held());
      CHECK(same_bytes(given[m].nodes(), built.blas(m).nodes()));
      CHECK(same_bytes(given[m].triangles(), built.blas(m).triangles()));
      CHECK(same_bytes(given[m].wide().nodes, built.blas(m).wide().nodes));
      CHECK(same_bytes(given[m].wide().packets, built.blas(m).wide().packets));
    }
    same_world(*loaded, built, "loaded, its BLASes given back");
  }
  // Edits on a fresh load, held BLASes and all, as on a world built from the scene file: mesh 1
  // refit (the others stay held), a mesh and an instance added, then the TLAS.
  auto loaded = load_world(path);
  World edited(load_scene(scene));
  for (World* w : {loaded.get(), &edited}) {
    std::vector<Vec3> p = w->scene().meshes[1].positions;
    for (Vec3& v : p) v = v * 1.02f + Vec3{0.01f, 0.0f, 0.0f};
    w->set_positions(1, p);
    w->update();
  }
  CHECK(loaded->blas(0).is_held());
  CHECK(!loaded->blas(1).is_held());
  same_world(*loaded, edited, "mesh 1 refit after the load");
  for (World* w : {loaded.get(), &edited}) {
    const size_t m = w->add_mesh(test::uv_sphere({0, 3, 0}, 0.5, 24, 12), "");
    Instance in;
    in.mesh = uint32_t(m);
    w->add_instance(in);
    w->update();
  }
  same_world(*loaded, edited, "a mesh and an instance added after the load");
  // Saved again, the edited load is the edited build's file.
  const std::string again = temp_path("held_again.clrt"), edited_path = temp_path("edited.clrt");
  save_world(*loaded, again);
  save_world(edited, edited_path);
  // Every section after the scene's JSON (which names the file each world came from) the same.
  auto after_scene = [](const std::string& f) {
    const size_t header = 56, head = 16;
    uint64_t n = 0;
    if (f.size() >= header + head) std::memcpy(&n, f.data() + header + 8, 8);
    return f.substr(std::min(f.size(), header + head + size_t(n)));
  };
  const std::string x = after_scene(read_file(again)), y = after_scene(read_file(edited_path));
  CHECK(x.size() > 30000000);
  CHECK(x == y);
  std::remove(path.c_str()), std::remove(again.c_str()), std::remove(edited_path.c_str());
}

TEST_CASE("a .clrt write that fails part way (the file size limit) throws one line and leaves neither the file nor a temporary") {
  // The sections stream to the file from their arrays (write_file_atomic_pieces); a write that
  // fails after the first megabyte must still leave nothing behind.
  World built(load_scene(std::string(CLRT_ASSET_DIR) + "/scenes/mixed.json"));
  char dir_template[] = "/tmp/clrt_test_serialize_XXXXXX";
  REQUIRE(mkdtemp(dir_template) != nullptr);
  const std::string dir = dir_template, path = dir + "/mixed.clrt";
  struct rlimit old_limit;
  REQUIRE(getrlimit(RLIMIT_FSIZE, &old_limit) == 0);
  struct sigaction ignore {}, old_action;
  ignore.sa_handler = SIG_IGN;
  REQUIRE(sigaction(SIGXFSZ, &ignore, &old_action) == 0);  // write() then fails with EFBIG
  struct rlimit limit = old_limit;
  limit.rlim_cur = rlim_t(1) << 20;  // the file is about 32 MB
  REQUIRE(setrlimit(RLIMIT_FSIZE, &limit) == 0);
  std::string message;
  try {
    save_world(built, path);
  } catch (const Error& e) {
    message = e.what();
  }
  setrlimit(RLIMIT_FSIZE, &old_limit);
  sigaction(SIGXFSZ, &old_action, nullptr);
  CHECK_MESSAGE(message.find(path + ": cannot write: ") != std::string::npos, message);
  CHECK(message.find('\n') == std::string::npos);
  size_t left = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    left++;
    MESSAGE("left behind: " << entry.path().string());
  }
  CHECK(left == 0);
  // and the same scene written without the limit loads
  save_world(built, path);
  CHECK(load_world(path)->scene().instances.size() == built.scene().instances.size());
  std::filesystem::remove_all(dir);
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
  std::string old = good;
  old[8] = 1;  // the format before the wide layout's sections: refused, saying to rebuild
  expect_error(old, "rebuild it with clrt build", "a format version 1 file");
  std::string v2 = good;
  v2[8] = 2;  // the format whose checksum was FNV-1a: refused, saying to rebuild
  expect_error(v2, "format version 2, this clrt reads 4; rebuild it with clrt build", "a format version 2 file");
  std::string v3 = good;
  v3[8] = 3;  // the format whose instances were JSON: refused, saying to rebuild
  expect_error(v3, "format version 3, this clrt reads 4; rebuild it with clrt build", "a format version 3 file");
  std::string last = good;
  last[good.size() - 1] ^= 0x01;  // the last byte of the last section
  expect_error(last, "checksum", "a flipped last byte");
  std::string header_sum = good;
  header_sum[48] ^= 0x01;  // the checksum field itself
  expect_error(header_sum, "checksum", "a flipped checksum");
  expect_error(good + std::string(8, '\0'), "padded", "bytes past the payload");
  std::string layout = good;
  layout[12] = 99;  // layout version
  expect_error(layout, "layout version", "another layout version");
  std::string endian = good;
  std::swap(endian[16], endian[19]);
  expect_error(endian, "byte order", "the other byte order");
  expect_error("", "too short", "an empty file");
  std::remove(path.c_str());
}

TEST_CASE("reseal_clrt: an edited payload loads again once resealed") {
  World built(load_scene(std::string(CLRT_ASSET_DIR) + "/ground.obj"));
  std::string path = temp_path("reseal.clrt");
  save_world(built, path);
  std::string good = read_file(path);
  std::string edited = forge(good, [](nlohmann::json& j) { j["fps"] = 30; });
  std::string unsealed = edited;
  // Undo the reseal by putting the original header back: the checksum no longer matches.
  unsealed.replace(0, 56, good.substr(0, 56));
  write_file_atomic(path, unsealed);
  CHECK_THROWS_AS(load_world(path), Error);
  write_file_atomic(path, edited);
  auto loaded = load_world(path);
  CHECK(loaded->scene().fps == 30);
  CHECK(loaded->scene().instances.size() == built.scene().instances.size());
  // The section goes through the scene files' JSON reader: a duplicate key is refused.
  write_file_atomic(path, forge_text(good, [](std::string& text) { text.insert(1, "\"fps\": 1, \"fps\": 2, "); }));
  try {
    load_world(path);
    FAIL("a duplicate key in the scene section was accepted");
  } catch (const Error& e) {
    CHECK(std::string(e.what()).find(path) != std::string::npos);
    CHECK(std::string(e.what()).find("duplicate key") != std::string::npos);
  }
  std::string shorter = "CLRT";
  reseal_clrt(shorter);
  CHECK(shorter == "CLRT");
  std::remove(path.c_str());
}

TEST_CASE(".clrt scene sections are checked as scene files are, and errors name the .clrt file") {
  // Built from a bare .obj, so the recorded scene path is ground.obj: no error may name it.
  std::string obj = std::string(CLRT_ASSET_DIR) + "/ground.obj";
  World built(load_scene(obj));
  std::string path = temp_path("forged.clrt");
  save_world(built, path);
  std::string good = read_file(path);
  using json = nlohmann::json;
  struct Case {
    const char* what;
    std::function<void(json&)> edit;
    std::vector<std::string> expect;
  };
  // an edit of instance(j) goes to the first instance record, the others to the scene section
  auto instance = [](json& j) -> json& { return j; };
  const std::vector<Case> cases = {
      {"eye at target", [](json& j) { j["camera"]["eye"] = j["camera"]["target"]; }, {"camera", "eye != target"}},
      {"up along the view",
       [](json& j) {
         j["camera"]["eye"] = {0, 5, 0};
         j["camera"]["target"] = {0, 0, 0};
         j["camera"]["up"] = {0, 1, 0};
       },
       {"camera", "up"}},
      {"fov_y 0", [](json& j) { j["camera"]["fov_y"] = 0; }, {"camera", "fov_y"}},
      {"fov_y 180", [](json& j) { j["camera"]["fov_y"] = 180; }, {"camera", "fov_y"}},
      {"mirror 1e30", [&](json& j) { instance(j)["mirror"] = 1e30; }, {"instances[0].mirror", "0..1"}},
      {"mirror -0.5", [&](json& j) { instance(j)["mirror"] = -0.5; }, {"instances[0].mirror", "0..1"}},
      {"negative colour", [&](json& j) { instance(j)["color"] = {1, -0.1, 1}; }, {"instances[0].color", "negative"}},
      {"singular matrix",
       [&](json& j) { instance(j)["matrix"] = {1, 0, 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 0, 0, 0, 1}; },
       {"instances[0].matrix", "singular"}},
      {"ill-conditioned matrix",
       [&](json& j) { instance(j)["matrix"] = {1, 0, 0, 0, 0, 1e-9, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1}; },
       {"instances[0].matrix", "condition number"}},
      {"strong shear",
       [&](json& j) { instance(j)["matrix"] = {1, 1e5, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1}; },
       {"instances[0].matrix", "transform"}},
      {"matrix last row",
       [&](json& j) { instance(j)["matrix"] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 1, 1}; },
       {"instances[0].matrix", "last row"}},
      {"zero period", [&](json& j) { instance(j)["motion"]["period"] = 0; }, {"instances[0].motion", "period"}},
      {"spin about 0",
       [&](json& j) {
         instance(j)["motion"]["spin_axis"] = {0, 0, 0};
         instance(j)["motion"]["spin"] = 10;
       },
       {"instances[0].motion", "spin axis"}},
      {"bounce past float at t=0",
       [&](json& j) {
         instance(j)["motion"]["bounce"] = {1e300, 0, 0};
         instance(j)["motion"]["phase"] = 0.5;
       },
       {"instances[0]", "single precision"}},
      {"instance of mesh 7", [&](json& j) { instance(j)["mesh"] = 7; }, {"instances[0]", "unknown mesh"}},
      {"directional light towards 0",
       [](json& j) { j["lights"] = {{{"directional", true}, {"position", {0, 0, 0}}, {"direction", {0, 0, 0}},
                                     {"intensity", {1, 1, 1}}}}; },
       {"lights[0]", "direction"}},
      {"negative intensity", [](json& j) { j["lights"][0]["intensity"] = {-1, 1, 1}; },
       {"lights[0].intensity", "negative"}},
      {"negative sky", [](json& j) { j["sky"][0] = {0, -1, 0}; }, {"sky.top", "negative"}},
      {"fps 0", [](json& j) { j["fps"] = 0; }, {"fps"}},
      {"bad frame pattern", [](json& j) { j["meshes"][0]["frames"] = "f%s.obj"; }, {"meshes[0].frames"}},
  };
  for (const Case& c : cases) {
    INFO(c.what);
    const bool record = std::string(c.expect[0]).rfind("instances[0]", 0) == 0;
    write_file_atomic(path, record ? forge_instance(good, c.edit) : forge(good, c.edit));
    std::string msg;
    try {
      load_world(path);
    } catch (const Error& e) {
      msg = e.what();
    }
    if (msg.empty()) {
      FAIL_CHECK(c.what << ": accepted");
      continue;
    }
    CHECK_MESSAGE(msg.rfind(path + ": ", 0) == 0, c.what << ": \"" << msg << "\" does not start with " << path);
    CHECK_MESSAGE(msg.find("ground.obj") == std::string::npos, c.what << ": \"" << msg << "\" names the mesh");
    CHECK_MESSAGE(msg.find('\n') == std::string::npos, c.what << ": not one line");
    for (const std::string& p : c.expect)
      CHECK_MESSAGE(msg.find(p) != std::string::npos, c.what << ": \"" << msg << "\" does not contain '" << p << "'");
  }
  // The unedited sections, resealed, load: the refusals above are about the edits.
  write_file_atomic(path, forge(good, [](json&) {}));
  CHECK_NOTHROW(load_world(path));
  write_file_atomic(path, forge_instance(good, [](json&) {}));
  CHECK_NOTHROW(load_world(path));
  // instances in the scene section (format 3's place for them) are refused
  write_file_atomic(path, forge(good, [](json& j) { j["instances"] = json::array(); }));
  CHECK_THROWS_WITH_AS(load_world(path), doctest::Contains("instances belong in the instances section"), Error);
  std::remove(path.c_str());
}
