// clrt bench on a small scene: every figure is present and finite. Speeds are never asserted.
#include <doctest/doctest.h>

#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdlib>
#include <unistd.h>

#include "core/file_util.h"
#include "oracle.h"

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

}  // namespace

TEST_CASE("clrt bench: every figure present and finite for every tracer and ray kind") {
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

TEST_CASE("clrt bench --methods: plain-method tracers and the rays without the origin offset") {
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
  size_t devices = 0;
  for (const nlohmann::json& t : s["tracers"]) devices += t["name"].get<std::string>().rfind("cl:", 0) == 0;
  CHECK(device_plain == devices / 4 * 3);
}
