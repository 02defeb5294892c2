// clrt bench on a small scene: every figure is present and finite; the library's benchmark
// (clrt/bench.h) has the report's structure, and its error figures are those an independent
// oracle gives for the same tracers' answers. Speeds are never asserted.
#include <doctest/doctest.h>

#include <clrt/bench.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <set>
#include <unistd.h>

#include "api/api_impl.h"
#include "cli_util.h"
#include "core/file_util.h"
#include "mesh_gen.h"
#include "oracle.h"
#include "trace/embree_tracer.h"
#include "trace/host_tracer.h"

namespace {

void check_finite(const nlohmann::json& j, const std::string& where, size_t& numbers) {
  if (j.is_number()) {
    numbers++;
    INFO(where);
    CHECK(std::isfinite(j.get<double>()));
  } else if (j.is_object()) {
    for (auto it = j.begin(); it != j.end(); ++it) check_finite(it.value(), where + "." + it.key(), numbers);
  } else if (j.is_array()) {
    for (size_t i = 0; i < j.size(); ++i) check_finite(j[i], where + "[" + std::to_string(i) + "]", numbers);
  }
}

/// A small scene of generated meshes (a torus, two balls, the ground), in a TLAS, with a point
/// and a directional light: cheap for the brute-force oracle.
std::string write_small_scene(const clrt::test::TempDir& dir) {
  clrt::save_obj(clrt::test::torus(1.0, 0.35, 48, 24), dir.path() + "/torus.obj");
  clrt::save_obj(clrt::test::uv_sphere({0, 0, 0}, 0.6, 32, 16), dir.path() + "/ball.obj");
  return dir.write("small.json", R"({
 "meshes": [{"name": "torus", "file": "torus.obj"}, {"name": "ball", "file": "ball.obj"},
            {"name": "ground", "file": ")" + std::string(CLRT_ASSET_DIR) + R"(/ground.obj"}],
 "instances": [
  {"mesh": "ground", "scale": [8, 1, 8]},
  {"mesh": "torus", "translate": [0, 0.8, 0], "rotate": [1, 0, 0, 60]},
  {"mesh": "ball", "translate": [-1.8, 0.6, 0.5]},
  {"mesh": "ball", "translate": [1.7, 0.9, -0.6], "scale": [1, 1.5, 0.7]}
 ],
 "camera": {"eye": [0, 3, 6], "target": [0, 0.6, 0], "up": [0, 1, 0], "fov_y": 45},
 "lights": [{"type": "point", "position": [3, 6, 4], "intensity": [50, 50, 50]},
            {"type": "directional", "direction": [-0.3, -1, -0.2], "intensity": [0.4, 0.4, 0.4]}]
})");
}

/// The bench's error figures for one tracer's answers, computed here against the oracle's
/// hits instead of the bench's double-precision reference.
struct OracleErrors {
  size_t hit_miss = 0, id = 0, flips = 0, self = 0, same = 0;
  double max_rel = 0, sum_rel = 0;
};

OracleErrors closest_errors(const std::vector<clrt::test::OracleHit>& ref, const std::vector<clrt::Hit>& hits,
                            const std::vector<std::pair<uint32_t, uint32_t>>& origin = {}) {
  OracleErrors e;
  for (size_t i = 0; i < hits.size(); ++i) {
    const clrt::Hit& h = hits[i];
    const clrt::test::OracleHit& r = ref[i];
    if ((h.instance != clrt::kInvalidId) != r.hit) {
      e.hit_miss++;
      continue;
    }
    if (!r.hit) continue;
    if (!origin.empty() && origin[i] == std::make_pair(h.instance, h.primitive)) e.self++;
    if (h.instance != r.instance || h.primitive != r.prim) {
      e.id += h.t != float(r.t);
      continue;
    }
    double rel = std::fabs(double(h.t) - r.t) / r.t;
    e.max_rel = std::max(e.max_rel, rel);
    e.sum_rel += rel;
    e.same++;
  }
  return e;
}

std::vector<RtRay> rt_rays(const std::vector<clrt::Ray>& rays) {
  std::vector<RtRay> out(rays.size());
  if (!rays.empty()) std::memcpy(out.data(), rays.data(), rays.size() * sizeof(clrt::Ray));
  return out;
}

/// The double-precision reference's hits (what the bench compares against) in the oracle's form.
std::vector<clrt::test::OracleHit> reference_hits(const clrt::World& world, const std::vector<RtRay>& rays) {
  clrt::HostTracer reference(clrt::Precision::dual, 0);
  reference.set_scene(world.buffers());
  std::vector<clrt::ExactHit> exact;
  reference.closest_exact(rays, exact);
  std::vector<clrt::test::OracleHit> out(exact.size());
  for (size_t i = 0; i < exact.size(); ++i) {
    out[i].hit = exact[i].instance_id != RT_INVALID;
    out[i].t = exact[i].t, out[i].instance = exact[i].instance_id, out[i].prim = exact[i].prim_id;
  }
  return out;
}

/// How far apart in t the reference's and the oracle's hits on the same triangle lie, relative:
/// the largest and the mean difference, what two figures of t error measured against either
/// may differ by.
struct Deviation {
  double max = 0, mean = 0;
};

Deviation reference_deviation(const std::vector<clrt::test::OracleHit>& ref, const std::vector<clrt::test::OracleHit>& oracle) {
  Deviation d;
  size_t n = 0;
  for (size_t i = 0; i < ref.size(); ++i)
    if (ref[i].hit && oracle[i].hit && ref[i].instance == oracle[i].instance && ref[i].prim == oracle[i].prim) {
      double rel = std::fabs(ref[i].t - oracle[i].t) / oracle[i].t;
      d.max = std::max(d.max, rel), d.mean += rel, n++;
    }
  d.mean = n ? d.mean / double(n) : 0;
  return d;
}

/// A figure of the report against the same figure computed here, to within `tolerance`.
void check_figure(const nlohmann::json& error, const char* key, double expected, double tolerance, const char* against) {
  double got = error[key].get<double>();
  CHECK_MESSAGE(std::fabs(got - expected) <= tolerance,
                key << ": the report says " << got << ", " << against << " gives " << expected << " (tolerance "
                    << tolerance << ")");
}

/// The report's figures for closest hits against those of `e`: counts exactly, the t errors to
/// within `dev` (1e-12 relative where `e` was measured against the report's own reference).
void check_closest(const nlohmann::json& err, const OracleErrors& e, double n, const Deviation& dev, const char* against) {
  check_figure(err, "hit_miss_differs", double(e.hit_miss) / n, 1e-15, against);
  check_figure(err, "id_differs", double(e.id) / n, 1e-15, against);
  check_figure(err, "self_hits", double(e.self) / n, 1e-15, against);
  const double mean = e.same ? e.sum_rel / double(e.same) : 0.0;
  check_figure(err, "max_rel_t_error", e.max_rel, dev.max * 1.01 + 1e-12 * e.max_rel, against);
  check_figure(err, "mean_rel_t_error", mean, dev.mean * 1.01 + 1e-12 * mean, against);
  CHECK(err["occlusion_flips"].get<double>() == 0);
  CHECK(e.same > 0);
}

}  // namespace

TEST_CASE("clrt bench: every figure present and finite for every tracer and ray kind" * doctest::test_suite("opencl")) {
  std::string out = "/tmp/clrt_bench_" + std::to_string(getpid()) + ".json";
  std::string scene = std::string(CLRT_ASSET_DIR) + "/scenes/mixed.json";
  std::string cmd = std::string(CLRT_BINARY) + " bench " + scene + " --width 64 --height 36 --reps 1 --json " + out + " > /dev/null";
  REQUIRE(std::system(cmd.c_str()) == 0);
  nlohmann::json j = nlohmann::json::parse(clrt::read_file(out));
  std::remove(out.c_str());
  REQUIRE(j["scenes"].size() == 1);
  const nlohmann::json& s = j["scenes"][0];
  for (const char* k : {"blas_ms", "tlas_ms_median", "blas_sah_max", "tlas_sah", "blas_nodes", "tlas_nodes", "memory_bytes"})
    CHECK_MESSAGE(s["build"].contains(k), "build figure " << k << " missing");
  size_t expected_tracers = 2 + (j["embree"].get<bool>() ? 1 : 0);
  CHECK(s["tracers"].size() >= expected_tracers);
  for (const nlohmann::json& t : s["tracers"]) {
    for (const char* kind : {"camera", "shadow", "diffuse"}) {
      INFO(t["name"].get<std::string>() << " " << kind);
      REQUIRE(t["kinds"].contains(kind));
      const nlohmann::json& k = t["kinds"][kind];
      for (const char* f : {"rays", "mrays_median", "mrays_min", "mrays_max", "kernel_ms_median", "transfer_ms_median"})
        CHECK_MESSAGE(k.contains(f), f << " missing");
      for (const char* f : {"hit_miss_differs", "id_differs", "max_rel_t_error", "mean_rel_t_error", "occlusion_flips"})
        CHECK_MESSAGE(k["error"].contains(f), f << " missing");
      CHECK(k["mrays_median"].get<double>() > 0);
    }
  }
  size_t numbers = 0;
  check_finite(j, "bench", numbers);
  MESSAGE(numbers << " figures, all finite");
}

TEST_CASE("clrt bench --methods: plain-method tracers and the rays without the origin offset" * doctest::test_suite("opencl")) {
  std::string out = "/tmp/clrt_bench_methods_" + std::to_string(getpid()) + ".json";
  std::string scene = std::string(CLRT_ASSET_DIR) + "/scenes/mixed.json";
  std::string cmd = std::string(CLRT_BINARY) + " bench " + scene +
                    " --width 64 --height 36 --reps 1 --methods --no-embree --json " + out + " > /dev/null";
  REQUIRE(std::system(cmd.c_str()) == 0);
  nlohmann::json j = nlohmann::json::parse(clrt::read_file(out));
  std::remove(out.c_str());
  const nlohmann::json& s = j["scenes"][0];
  CHECK(s["offset_ns_per_origin"].get<double>() > 0);
  size_t plain = 0, device_plain = 0;
  for (const nlohmann::json& t : s["tracers"]) {
    std::string name = t["name"].get<std::string>();
    INFO(name);
    if (name.find("plain") != std::string::npos) (name.rfind("cl:", 0) == 0 ? device_plain : plain)++;
    for (const char* kind : {"camera", "shadow", "diffuse", "shadow0", "diffuse0"}) {
      INFO(kind);
      REQUIRE(t["kinds"].contains(kind));
      CHECK(t["kinds"][kind]["rays"].get<size_t>() > 0);
    }
    // The bare rays are the offset rays with another origin: one for one.
    CHECK(t["kinds"]["shadow0"]["rays"] == t["kinds"]["shadow"]["rays"]);
    CHECK(t["kinds"]["diffuse0"]["rays"] == t["kinds"]["diffuse"]["rays"]);
    // Offset origins never hit the triangle they leave, whatever the slab and triangle tests.
    CHECK(t["kinds"]["diffuse"]["error"]["self_hits"].get<double>() == 0);
  }
  CHECK(plain == 3);
  // Three plain-method tracers per OpenCL device (every implementation installed is benched).
  std::set<std::string> devices;
  for (const nlohmann::json& t : s["tracers"]) {
    std::string name = t["name"].get<std::string>();
    if (name.rfind("cl:", 0) == 0) devices.insert(name.substr(0, name.find(' ')));
  }
  CHECK(device_plain == 3 * devices.size());
}

TEST_CASE("bench_scene (clrt/bench.h): the report's tracers and ray kinds, and error figures an oracle confirms") {
  clrt::test::TempDir dir("clrt_bench");
  const std::string path = write_small_scene(dir);
  clrt::BenchOptions o;
  o.width = 48, o.height = 32, o.reps = 1, o.devices = "none";
  const nlohmann::json r = nlohmann::json::parse(clrt::bench_scene(path, o));
  CHECK(r["scene"] == path);
  CHECK(r["build"]["instances"].get<size_t>() == 4);
  CHECK(r["build"]["variant"] == "tlas");

  clrt::Scene scene = clrt::Scene::load(path);
  const std::vector<clrt::Ray> camera = clrt::camera_rays(scene, o.width, o.height);
  const clrt::SecondaryRays sec = clrt::secondary_rays(scene, camera);
  REQUIRE(camera.size() == size_t(o.width * o.height));
  REQUIRE(!sec.shadow.empty());
  REQUIRE(!sec.diffuse.empty());
  REQUIRE(sec.shadow_primary.size() == sec.shadow.size());
  REQUIRE(sec.diffuse_primary.size() == sec.diffuse.size());
  CHECK(std::is_sorted(sec.diffuse_primary.begin(), sec.diffuse_primary.end()));
  CHECK(sec.diffuse_primary.back() < camera.size());

  // The tracers: the host in each layout (the wide one also as packets), the double reference,
  // Embree when built with it.
  std::vector<std::string> expected;
  for (clrt::Layout l : o.layouts) {
    clrt::DeviceOptions d;
    d.layout = l;
    expected.push_back(clrt::Device("host", d).name());
    if (l == clrt::Layout::wide) {  // and the packet walk on every ray kind
      d.packets = clrt::Packets::on;
      expected.push_back(clrt::Device("host", d).name());
      CHECK(expected.back().find(", packets (") != std::string::npos);
    }
  }
  expected.push_back("host double");
  const bool embree = clrt::embree_available();
  // Embree: its single-ray API, then its packets of 8 and 16.
  const std::vector<std::string> peers = {"(", ", packets of 8 (", ", packets of 16 ("};
  REQUIRE(r["tracers"].size() == expected.size() + (embree ? peers.size() : 0));
  for (size_t i = 0; i < r["tracers"].size(); ++i) {
    const nlohmann::json& t = r["tracers"][i];
    const std::string name = t["name"].get<std::string>();
    INFO("tracer " << name);
    if (i < expected.size()) {
      CHECK(name.rfind(expected[i], 0) == 0);
    } else {
      CHECK(name.rfind("embree", 0) == 0);
      CHECK(name.find(peers[i - expected.size()]) != std::string::npos);
    }
    REQUIRE(t["kinds"].size() == 3);
    CHECK(t["kinds"]["camera"]["rays"].get<size_t>() == camera.size());
    CHECK(t["kinds"]["shadow"]["rays"].get<size_t>() == sec.shadow.size());
    CHECK(t["kinds"]["diffuse"]["rays"].get<size_t>() == sec.diffuse.size());
    for (const char* kind : {"camera", "shadow", "diffuse"}) {
      INFO(std::string(kind));
      const nlohmann::json& e = t["kinds"][kind]["error"];
      REQUIRE(e.size() == 6);
      for (auto it = e.begin(); it != e.end(); ++it) {
        INFO(it.key());
        double v = it.value().get<double>();
        CHECK(std::isfinite(v));
        CHECK(v >= 0);
        CHECK(v <= 1);
      }
      if (i < expected.size()) CHECK(e["self_hits"].get<double>() == 0);  // the offset origin
    }
    if (name == "host double")
      for (const char* kind : {"camera", "shadow", "diffuse"})
        for (const char* f : {"hit_miss_differs", "id_differs", "occlusion_flips"}) {
          INFO(std::string(kind) << " " << f);
          CHECK(t["kinds"][kind]["error"][f].get<double>() == 0);  // the reference itself
        }
  }

  // The host tracers' figures again, from their answers through the public Device: against
  // the bench's reference (the same arithmetic, so to rounding), and against the oracle (brute
  // force in double over the scene's double transforms, independent of clrt's traversal):
  // counts exactly, t errors to within how far the reference's t lies from the oracle's.
  const clrt::World& world = *scene.impl().world;
  const clrt::test::Oracle oracle(world);
  const std::vector<RtRay> cam = rt_rays(camera), shadow = rt_rays(sec.shadow), diffuse = rt_rays(sec.diffuse);
  const std::vector<clrt::test::OracleHit> cam_oracle = clrt::test::oracle_hits(oracle, cam);
  const std::vector<clrt::test::OracleHit> shadow_oracle = clrt::test::oracle_hits(oracle, shadow);
  const std::vector<clrt::test::OracleHit> diffuse_oracle = clrt::test::oracle_hits(oracle, diffuse);
  const std::vector<clrt::test::OracleHit> cam_ref = reference_hits(world, cam);
  const std::vector<clrt::test::OracleHit> diffuse_ref = reference_hits(world, diffuse);
  const Deviation cam_dev = reference_deviation(cam_ref, cam_oracle);
  const Deviation diffuse_dev = reference_deviation(diffuse_ref, diffuse_oracle);
  MESSAGE("reference t against the oracle's, relative: camera rays " << cam_dev.max << " at most, " << cam_dev.mean
                                                                       << " mean; diffuse rays " << diffuse_dev.max
                                                                       << " at most, " << diffuse_dev.mean << " mean");
  std::vector<std::pair<uint32_t, uint32_t>> origin;
  for (uint32_t c : sec.diffuse_primary) {
    REQUIRE(cam_ref[c].hit);  // diffuse rays leave from the camera rays' reference hits
    origin.emplace_back(cam_ref[c].instance, cam_ref[c].prim);
  }
  for (size_t i = 0; i < o.layouts.size(); ++i) {
    clrt::DeviceOptions d;
    d.layout = o.layouts[i];
    clrt::Device device("host", d);
    const nlohmann::json& kinds = r["tracers"][i]["kinds"];
    INFO(device.name());
    const std::vector<clrt::Hit> cam_hits = device.closest(scene, camera), diffuse_hits = device.closest(scene, sec.diffuse);
    const double nc = double(camera.size()), nd = double(sec.diffuse.size());
    {
      INFO("camera rays");
      check_closest(kinds["camera"]["error"], closest_errors(cam_ref, cam_hits), nc, {}, "the reference");
      check_closest(kinds["camera"]["error"], closest_errors(cam_oracle, cam_hits), nc, cam_dev, "the oracle");
    }
    {
      INFO("diffuse rays");
      check_closest(kinds["diffuse"]["error"], closest_errors(diffuse_ref, diffuse_hits, origin), nd, {}, "the reference");
      check_closest(kinds["diffuse"]["error"], closest_errors(diffuse_oracle, diffuse_hits, origin), nd, diffuse_dev,
                    "the oracle");
    }
    INFO("shadow rays");
    std::vector<uint8_t> occluded = device.any(scene, sec.shadow);
    size_t flips = 0;
    for (size_t k = 0; k < occluded.size(); ++k) flips += (occluded[k] != 0) != shadow_oracle[k].hit;
    check_figure(kinds["shadow"]["error"], "occlusion_flips", double(flips) / double(sec.shadow.size()), 1e-15, "the oracle");
  }
}

TEST_CASE("secondary_rays (clrt/bench.h): the rays clrt rays --kind shadow|diffuse writes, byte for byte") {
  clrt::test::TempDir dir("clrt_bench_rays");
  const std::string path = write_small_scene(dir);
  clrt::Scene scene = clrt::Scene::load(path);
  const clrt::SecondaryRays sec = clrt::secondary_rays(scene, clrt::camera_rays(scene, 40, 24));
  for (const char* kind : {"shadow", "diffuse"}) {
    INFO(std::string(kind));
    const std::string out = dir.path() + "/" + kind + ".bin";
    clrt::test::Result run =
        clrt::test::run(dir, {"rays", path, "--kind", kind, "--width", "40", "--height", "24", "-o", out});
    REQUIRE_MESSAGE(run.status == 0, run.command << ": " << run.err);
    const std::vector<clrt::Ray>& rays = std::strcmp(kind, "shadow") == 0 ? sec.shadow : sec.diffuse;
    const std::string bytes = clrt::test::slurp(out);
    REQUIRE(bytes.size() == rays.size() * sizeof(clrt::Ray));
    CHECK(std::memcmp(bytes.data(), rays.data(), bytes.size()) == 0);
  }
  // From another thread count, the same rays: the reference hits do not depend on it.
  const clrt::SecondaryRays one = clrt::secondary_rays(scene, clrt::camera_rays(scene, 40, 24), 1);
  REQUIRE(one.shadow.size() == sec.shadow.size());
  CHECK(std::memcmp(one.shadow.data(), sec.shadow.data(), sec.shadow.size() * sizeof(clrt::Ray)) == 0);
  CHECK(one.shadow_primary == sec.shadow_primary);
  CHECK_THROWS_AS(clrt::secondary_rays(scene, {}, -1), clrt::Error);
}

TEST_CASE("bench_quality (clrt/bench.h): one entry per level, each level's tracers on the same rays") {
  clrt::test::TempDir dir("clrt_bench_quality");
  const std::string path = write_small_scene(dir);
  clrt::BenchOptions o;
  o.width = 32, o.height = 24, o.reps = 1, o.devices = "none", o.embree = false;
  o.qualities = {clrt::BuildQuality::fast, clrt::BuildQuality::high};
  const nlohmann::json r = nlohmann::json::parse(clrt::bench_quality(path, o));
  REQUIRE(r["levels"].size() == 2);
  CHECK(r["levels"][0]["quality"] == "fast");
  CHECK(r["levels"][1]["quality"] == "high");
  CHECK(r["embree"].empty());
  for (const nlohmann::json& l : r["levels"]) {
    INFO(l["quality"].get<std::string>());
    CHECK(l["references_per_triangle"].get<double>() >= 1);
    REQUIRE(l["tracers"].size() == 1);  // the host, wide layout
    const nlohmann::json& k = l["tracers"][0]["kinds"];
    CHECK(k["camera"]["rays"].get<size_t>() == 32 * 24);
    CHECK(k["shadow"]["rays"] == r["levels"][0]["tracers"][0]["kinds"]["shadow"]["rays"]);
    CHECK(k["camera"]["error"]["hit_miss_differs"].get<double>() <= 1);
  }
  for (const nlohmann::json& b : r.value("break_even", nlohmann::json::array())) {
    CHECK(b["from"] != b["to"]);
    CHECK((b["rays"].is_null() || b["rays"].get<double>() > 0));
  }
  o.qualities.clear();
  CHECK_THROWS_AS(clrt::bench_quality(path, o), clrt::Error);
  o.qualities = {clrt::BuildQuality::medium};
  o.reps = 0;
  CHECK_THROWS_AS(clrt::bench_quality(path, o), clrt::Error);
}

TEST_CASE("bench_convergence (clrt/bench.h): RMSE per spp, and the device traces its own scene afterwards") {
  clrt::test::TempDir dir("clrt_bench_conv");
  clrt::Scene scene = clrt::Scene::load(write_small_scene(dir));
  clrt::Device device("host");
  const std::vector<clrt::Ray> camera = clrt::camera_rays(scene, 24, 16);
  const std::vector<clrt::Hit> before = device.closest(scene, camera);
  clrt::BenchOptions o;
  o.convergence_width = 32, o.convergence_height = 18;
  const nlohmann::json c = nlohmann::json::parse(clrt::bench_convergence(o, device));
  REQUIRE(c.size() == 7);
  for (size_t i = 0; i < c.size(); ++i) {
    CHECK(c[i]["spp"].get<int>() == 1 << i);
    CHECK(std::isfinite(c[i]["rmse"].get<double>()));
    CHECK(c[i]["rmse"].get<double>() > 0);
  }
  CHECK(c[6]["rmse"].get<double>() < c[0]["rmse"].get<double>());
  // The renders gave the device's tracer the convergence scene; tracing ours gives it back.
  const std::vector<clrt::Hit> after = device.closest(scene, camera);
  REQUIRE(after.size() == before.size());
  CHECK(std::memcmp(after.data(), before.data(), after.size() * sizeof(clrt::Hit)) == 0);
}

TEST_CASE("clrt bench: a built .clrt scene is benchmarked as its scene file is, as the help says") {
  const std::string dir = "/tmp/clrt_bench_clrt_" + std::to_string(getpid());
  const std::string built = dir + ".clrt", out = dir + ".json";
  const std::string scene = std::string(CLRT_ASSET_DIR) + "/scenes/mixed.json";
  REQUIRE(std::system((std::string(CLRT_BINARY) + " build " + scene + " -o " + built + " > /dev/null").c_str()) == 0);
  const std::string cmd = std::string(CLRT_BINARY) + " bench " + built +
                          " --width 32 --height 18 --reps 1 --device none --no-embree --layout wide --json " + out +
                          " > /dev/null";
  const int rc = std::system(cmd.c_str());
  std::remove(built.c_str());
  REQUIRE(rc == 0);
  nlohmann::json j = nlohmann::json::parse(clrt::read_file(out));
  std::remove(out.c_str());
  const nlohmann::json& s = j["scenes"][0];
  CHECK(s["build"]["instances"].get<size_t>() == clrt::Scene::load(scene).info().instances);
  CHECK(s["tracers"].size() == 3);  // host wide, host wide packets, host double
  for (const nlohmann::json& t : s["tracers"]) CHECK(t["kinds"]["camera"]["rays"].get<size_t>() == 32 * 18);
}

TEST_CASE("gpu_kernel_figures (clrt/bench.h): every trace kernel variant compiles for NVIDIA sm_80 and AMD gfx90a with its figures") {
  const nlohmann::json g = nlohmann::json::parse(clrt::gpu_kernel_figures());
  CHECK(g["compiler"].get<std::string>().find("clang version 14") != std::string::npos);
  REQUIRE(g["variants"].size() == 15);
  // a GPU gets a GPU walk in every layout, for one instance and with a TLAS (ClTracer's choice)
  for (const char* layout : {"binary", "wide", "compressed"})
    for (const char* kind : {"TLAS", "single instance", "TLAS, masks and all hits"}) {
      const std::string want = std::string(layout) + " GPU walk, " + kind;
      bool found = false;
      for (const nlohmann::json& v : g["variants"]) found = found || v["variant"] == want;
      CHECK_MESSAGE(found, want);
    }
  for (const nlohmann::json& v : g["variants"]) {
    const std::string name = v["variant"].get<std::string>();
    INFO(name);
    const nlohmann::json &nv = v["nvptx_sm80"], &amd = v["amdgcn_gfx90a"];
    const bool packets = name.find("packets") != std::string::npos;
    for (const char* k : {"rt_closest_kernel", "rt_occluded_kernel"}) {
      REQUIRE(nv.contains(k));
      REQUIRE(amd.contains(k));
      CHECK(amd[k]["vgprs"].get<size_t>() > 0);
      CHECK(amd[k].contains("private_bytes"));
      CHECK(amd[k].contains("vgpr_spills"));
    }
    // Debian's libclc-15 (setup.sh installs it for rusticl) links the built-ins in
    REQUIRE(v.contains("amdgcn_gfx90a_libclc"));
    CHECK(v["amdgcn_gfx90a_libclc"]["rt_closest_kernel"]["vgprs"].get<size_t>() > 0);
    if (packets) {
      CHECK(nv.contains("rt_closest_packets_kernel"));
      CHECK(amd.contains("rt_occluded_packets_kernel"));
    }
    // every variant keeps walk stacks in per-work-item memory somewhere (kernel or callee)
    size_t local = 0;
    for (const auto& [fn, f] : nv.items()) local = std::max<size_t>(local, f["local_bytes"].get<size_t>());
    CHECK(local > 0);
    // the walk GPUs get (issue #23's goal, compiler output): at most 1 KB per work-item on both
    // targets and at most 128 VGPRs on gfx90a, the built-ins inlined
    if (name.find("GPU walk") != std::string::npos) {
      CHECK(local <= 1024);
      for (const auto& item : v["amdgcn_gfx90a_libclc"].items()) {
        const std::string fn = item.key();
        const nlohmann::json& f = item.value();
        INFO(fn);
        CHECK(f["private_bytes"].get<size_t>() <= 1024);
        CHECK(f["vgprs"].get<size_t>() <= 128);
        CHECK(f["vgpr_spills"].get<size_t>() == 0);
      }
    }
    MESSAGE(name << ": NVIDIA local " << local << " B; AMD closest-hit private "
                 << amd["rt_closest_kernel"]["private_bytes"].get<size_t>() << " B, "
                 << amd["rt_closest_kernel"]["vgprs"].get<size_t>() << " VGPRs, "
                 << amd["rt_closest_kernel"]["vgpr_spills"].get<size_t>() << " spilled");
  }
}
