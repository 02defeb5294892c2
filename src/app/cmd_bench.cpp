/// clrt bench: the benchmark of the library (include/clrt/bench.h, src/bench/) on the command
/// line: every available tracer on identical rays, in one process: throughput (median of timed
/// repetitions after a warm-up), build figures, and error against the double-precision
/// reference; optionally render convergence and scaling with mesh size and instance count.
/// This file parses the options, prints the tables and writes the --json file.
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "app.h"

#include <clrt/bench.h>
#include <clrt/names.h>

namespace clrt {

namespace {

using nlohmann::json;

/// A figure of the library's report. Its JSON text writes a figure that is not finite (a rate
/// over no time) as null: that prints as nan.
double num(const json& j) { return j.is_number() ? j.get<double>() : std::nan(""); }

/// The command's arguments: the library's options, the scenes and what to run on them.
struct BenchArgs {
  BenchOptions bench;
  std::vector<std::string> scenes;
  std::string device = "all";
  std::string json_path;
  std::string layout = "all";
  bool scaling = false, convergence = false, gpu_figures = false;
  std::vector<std::string> qualities;  ///< --quality levels to compare (the build-quality sweep)
  /// The library's options for these arguments.
  BenchOptions options() const {
    BenchOptions o = bench;
    o.devices = device;
    if (layout != "all") o.layouts = {parse_layout(layout, "--layout")};
    o.qualities.clear();
    for (const std::string& q : qualities) o.qualities.push_back(parse_quality(q, "--quality"));
    return o;
  }
};

/// The first clock note of a tracer's ray kinds (empty when its kernels were timed by its
/// own clock).
std::string clock_note_of(const json& tracer) {
  for (const auto& kind : tracer["kinds"].items())
    if (kind.value().contains("clock_note")) return kind.value()["clock_note"].get<std::string>();
  return "";
}

void print_quality(const json& s) {
  std::printf("\n== %s: build quality (wide layout; host camera / shadow, then each device's)\n",
              s["scene"].get<std::string>().c_str());
  std::printf("%-8s %10s %10s %8s %8s %8s  %s\n", "quality", "build ms", "binary ms", "SAH", "wide SAH", "refs/tri",
              "Mrays/s camera / shadow per tracer");
  for (const json& l : s["levels"]) {
    std::printf("%-8s %10.1f %10.1f %8.2f %8.2f %8.3f ", l["quality"].get<std::string>().c_str(),
                num(l["build_ms_median"]), num(l["binary_build_ms"]), num(l["sah"]),
                num(l["wide_sah"]), num(l["references_per_triangle"]));
    std::string notes;
    for (const json& t : l["tracers"]) {
      std::string note = clock_note_of(t);
      std::printf(" %s %s / %s%s;", t["name"].get<std::string>().substr(0, 14).c_str(),
                  format_significant(num(t["kinds"]["camera"]["mrays_median"])).c_str(),
                  t["kinds"].contains("shadow") ? format_significant(num(t["kinds"]["shadow"]["mrays_median"])).c_str() : "-",
                  note.empty() ? "" : " (*)");
      if (!note.empty()) notes += "  (*) " + t["name"].get<std::string>() + ": " + note + "\n";
    }
    std::printf("\n%s", notes.c_str());
  }
  for (const json& e : s["embree"])
    std::printf("%-24s build %10.1f ms, camera %s, shadow %s Mrays/s\n", e["name"].get<std::string>().c_str(),
                num(e["build_ms_median"]), format_significant(num(e["kinds"]["camera"]["mrays_median"])).c_str(),
                e["kinds"].contains("shadow") ? format_significant(num(e["kinds"]["shadow"]["mrays_median"])).c_str() : "-");
  if (s.contains("break_even"))
    for (const json& b : s["break_even"])
      std::printf("break-even %s -> %s: %s\n", b["from"].get<std::string>().c_str(), b["to"].get<std::string>().c_str(),
                  b["rays"].is_null() ? "never (no faster on camera rays)"
                                      : (format_significant(num(b["rays"]) / 1e6) + " M camera rays").c_str());
}

void print_scene(const json& s) {
  const json& b = s["build"];
  std::printf("\n== %s: %zu instances, %zu unique / %zu instanced triangles, %s variant\n",
              s["scene"].get<std::string>().c_str(), b["instances"].get<size_t>(), b["unique_triangles"].get<size_t>(),
              b["instanced_triangles"].get<size_t>(), b["variant"].get<std::string>().c_str());
  std::printf("build: BLAS %.1f ms (max SAH %.2f, %zu nodes), TLAS %.3f ms median (SAH %.2f, %zu nodes), memory %.2f MiB\n",
              num(b["blas_ms"]), num(b["blas_sah_max"]), b["blas_nodes"].get<size_t>(),
              num(b["tlas_ms_median"]), num(b["tlas_sah"]), b["tlas_nodes"].get<size_t>(),
              num(b["memory_bytes"]) / 1048576.0);
  double tris = std::max(1.0, num(b["unique_triangles"]));
  std::printf("layouts: binary %.1f B/triangle; wide %.1f B/triangle, compressed %.1f (%zu nodes, %zu packets, max "
              "SAH %.2f), collapse BLAS %.1f ms (in the BLAS time), TLAS %.3f ms median (in the TLAS time)\n",
              num(b["memory_bytes"]) / tris, num(b["wide_memory_bytes"]) / tris,
              num(b["compressed_memory_bytes"]) / tris,
              b["wide_nodes"].get<size_t>(), b["packets"].get<size_t>(), num(b["wide_sah_max"]),
              num(b["blas_collapse_ms"]), num(b["tlas_collapse_ms_median"]));
  if (s.contains("offset_ns_per_origin"))
    std::printf("offset origin (Waechter-Binder): %.2f ns each; shadow0/diffuse0 are the shadow/diffuse rays leaving "
                "the hit point itself, checked against the answers for the offset rays\n",
                num(s["offset_ns_per_origin"]));
  std::printf("%-52s %-8s %9s %9s %9s %9s %9s %10s %10s %10s %10s %10s %10s\n", "tracer", "rays", "Mrays/s", "min", "max",
              "kern ms", "xfer ms", "hit/miss", "id diff", "max rel t", "mean rel t", "occ flips", "self hits");
  for (const json& t : s["tracers"]) {
    for (const char* kind : {"camera", "shadow", "diffuse", "shadow0", "diffuse0"}) {
      if (!t["kinds"].contains(kind)) continue;
      const json& k = t["kinds"][kind];
      const json& e = k["error"];
      std::printf("%-52s %-8s %9s %9s %9s %9.1f %9.1f %10.2e %10.2e %10.2e %10.2e %10.2e %10.2e\n",
                  t["name"].get<std::string>().substr(0, 52).c_str(), kind,
                  format_significant(num(k["mrays_median"])).c_str(),
                  format_significant(num(k["mrays_min"])).c_str(),
                  format_significant(num(k["mrays_max"])).c_str(), num(k["kernel_ms_median"]),
                  num(k["transfer_ms_median"]), num(e["hit_miss_differs"]),
                  num(e["id_differs"]), num(e["max_rel_t_error"]),
                  num(e["mean_rel_t_error"]), num(e["occlusion_flips"]), num(e["self_hits"]));
    }
    if (t.contains("compile_ms"))
      std::printf("%-52s kernel build %.1f ms (0 = reused this run), upload %.2f ms, %s\n", "",
                  num(t["compile_ms"]), num(t["upload_ms"]), t["variant"].get<std::string>().c_str());
    std::string note = clock_note_of(t);
    if (!note.empty()) std::printf("%-52s note: %s\n", "", note.c_str());
    if (t.contains("embree_blas_ms"))
      std::printf("%-52s Embree build: BLAS %.1f ms, TLAS %.3f ms\n", "", num(t["embree_blas_ms"]),
                  num(t["embree_tlas_ms"]));
  }
}

void print_scaling(const json& s, const BenchOptions& o) {
  std::printf("\n== scaling with mesh size (host float, %dx%d camera rays)\n%-18s %10s %10s %10s\n", o.width, o.height,
              "mesh", "triangles", "build ms", "Mrays/s");
  for (const json& m : s["meshes"])
    std::printf("%-18s %10zu %10.1f %10s\n", m["mesh"].get<std::string>().c_str(), size_t(num(m["triangles"])),
                num(m["build_ms"]), format_significant(num(m["mrays"])).c_str());
  std::printf("fit: build ms ~ N^%.2f, time per ray ~ N^%.3f\n", num(s["mesh_build_exponent"]),
              num(s["mesh_ray_cost_exponent"]));
  std::printf("\n== scaling with instances (swarm.json prefixes, host float)\n%-10s %12s %10s %10s\n", "instances",
              "triangles", "TLAS ms", "Mrays/s");
  for (const json& i : s["instances"])
    std::printf("%-10zu %12zu %10.3f %10s\n", i["instances"].get<size_t>(), i["triangles"].get<size_t>(),
                num(i["tlas_ms"]), format_significant(num(i["mrays"])).c_str());
  std::printf("fit: TLAS ms ~ N^%.2f (10 to 10,000), time per ray ~ N^%.3f\n", num(s["tlas_build_exponent"]),
              num(s["instance_ray_cost_exponent"]));
}

/// The GPU compilers' figures per kernel variant: the largest local (NVIDIA) and private
/// (AMD) bytes and the most VGPRs over the variant's kernels.
void print_gpu_figures(const json& g) {
  std::printf("\n== GPU-shaped kernels (%s): per work-item, the variant's largest figure over its kernels\n",
              g["compiler"].get<std::string>().c_str());
  std::printf("%-46s %12s %25s %25s\n", "", "NVIDIA sm_80", "AMD gfx90a, -nogpulib", "AMD gfx90a, libclc");
  std::printf("%-46s %12s %9s %6s %8s %9s %6s %8s\n", "variant", "local B", "private B", "VGPRs", "spilled", "private B",
              "VGPRs", "spilled");
  auto amd = [](const json& kernels, size_t& priv, size_t& vgprs, size_t& spills) {
    priv = vgprs = spills = 0;
    for (const auto& [name, f] : kernels.items()) {
      priv = std::max<size_t>(priv, f.value("private_bytes", size_t(0)));
      vgprs = std::max<size_t>(vgprs, f.value("vgprs", size_t(0)));
      spills = std::max<size_t>(spills, f.value("vgpr_spills", size_t(0)));
    }
  };
  for (const json& v : g["variants"]) {
    size_t local = 0, priv, vgprs, spills, cpriv = 0, cvgprs = 0, cspills = 0;
    for (const auto& [name, f] : v["nvptx_sm80"].items()) local = std::max<size_t>(local, f["local_bytes"].get<size_t>());
    amd(v["amdgcn_gfx90a"], priv, vgprs, spills);
    if (v.contains("amdgcn_gfx90a_libclc")) amd(v["amdgcn_gfx90a_libclc"], cpriv, cvgprs, cspills);
    std::printf("%-46s %12zu %9zu %6zu %8zu %9zu %6zu %8zu\n", v["variant"].get<std::string>().c_str(), local, priv,
                vgprs, spills, cpriv, cvgprs, cspills);
  }
}

void print_convergence(const json& c, const BenchOptions& o, const Device& device) {
  std::printf("\n== convergence: default.json at %dx%d on %s, RMSE (linear RGB) against 256 spp\n%6s %10s %12s\n",
              o.convergence_width, o.convergence_height, device.name().c_str(), "spp", "render ms", "RMSE");
  for (const json& r : c)
    std::printf("%6d %10.1f %12.5f\n", r["spp"].get<int>(), num(r["render_ms"]), num(r["rmse"]));
}

}  // namespace

void add_bench(CLI::App& app) {
  auto* cmd = app.add_subcommand("bench", "compare every tracer on identical rays: speed and error against the reference");
  auto o = std::make_shared<BenchArgs>();
  cmd->add_option("scenes", o->scenes, "scene files (.json, .obj, .clrt)")->required();
  cmd->add_option("--device", o->device, "OpenCL devices to include: all, none, cl or cl:P:D")->capture_default_str();
  cmd->add_option("--json", o->json_path, "write every figure to this JSON file");
  cmd->add_option("--width", o->bench.width, "camera width")->capture_default_str()->check(CLI::Range(1, 16384));
  cmd->add_option("--height", o->bench.height, "camera height")->capture_default_str()->check(CLI::Range(1, 16384));
  cmd->add_option("--reps", o->bench.reps, "timed repetitions after one warm-up")->capture_default_str()->check(CLI::Range(1, 1000));
  cmd->add_option("--layout", o->layout, "layouts to compare: binary|wide|compressed|all")
      ->capture_default_str()
      ->check(CLI::IsMember(with_choice(layout_names(), "all")));
  cmd->add_option("--threads", o->bench.threads, "host and Embree threads (0 = all cores)");
  cmd->add_flag("--scaling", o->scaling, "also measure scaling over dragon resolutions and instance counts");
  cmd->add_flag("--convergence", o->convergence, "also render the default scene at 1..64 spp against 256 spp");
  cmd->add_flag("--gpu-figures", o->gpu_figures,
                "also compile each trace kernel variant for an NVIDIA (sm_80) and an AMD (gfx90a) GPU with clang 14 "
                "and report local/private bytes, VGPRs and spills per work-item");
  cmd->add_flag("!--no-embree", o->bench.embree, "leave Embree out");
  cmd->add_option("--quality", o->qualities,
                  "build-quality sweep instead of the tracer comparison: the levels to compare (fast medium high), "
                  "each scene's BLASes built at each, Embree medium and high beside them")
      ->check(CLI::IsMember(quality_names()));
  cmd->add_flag("--methods", o->bench.methods,
                "robustness cost: also trace with the plain slab test, Moeller-Trumbore, and both (host and "
                "OpenCL), and the secondary rays without the origin offset");
  cmd->callback([o] {
    if (!o->json_path.empty()) check_writable(o->json_path);  // before the benchmark, not after it
    const BenchOptions bo = o->options();
    json all;
    all["embree"] = embree_available();
    std::printf("clrt bench: %d x %d camera rays, %d timed repetitions after a warm-up, medians; error against the "
                "double-precision host reference%s\n", bo.width, bo.height, bo.reps,
                embree_available() ? "" : " (Embree column left out: clrt was built without libembree-dev)");
    std::printf("columns: hit/miss and id diff = fraction of rays whose hit/miss or triangle differs from the "
                "reference; max/mean rel t = relative t error of the hits on the reference's triangle; occ flips = "
                "fraction of occlusion answers that differ; self hits = fraction of closest hits on the triangle the "
                "ray leaves\n");
    for (const std::string& s : o->scenes) {
      if (!o->qualities.empty()) {
        json r = json::parse(bench_quality(s, bo));
        print_quality(r);
        all["quality"].push_back(r);
        continue;
      }
      json r = json::parse(bench_scene(s, bo));
      print_scene(r);
      all["scenes"].push_back(r);
    }
    if (o->scaling) {
      all["scaling"] = json::parse(bench_scaling(bo));
      print_scaling(all["scaling"], bo);
    }
    if (o->gpu_figures) {
      all["gpu_figures"] = json::parse(gpu_kernel_figures());
      print_gpu_figures(all["gpu_figures"]);
    }
    if (o->convergence) {
      DeviceArgs d;
      d.device = o->device == "all" ? "auto" : (o->device == "none" ? "host" : o->device);
      d.threads = bo.threads;
      Device device = d.make();
      all["convergence"] = json::parse(bench_convergence(bo, device));
      print_convergence(all["convergence"], bo, device);
    }
    if (!o->json_path.empty()) {
      write_file_atomic(o->json_path, all.dump(1) + "\n");
      std::printf("\nwrote %s\n", o->json_path.c_str());
    }
  });
}

}  // namespace clrt
