/// clrt bench: every available tracer on identical rays, in one process: throughput (median of
/// timed repetitions after a warm-up), build figures, and error against the double-precision
/// reference; optionally render convergence and scaling with mesh size and instance count.
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "app.h"
#include "bench_rays.h"
#include "core/error.h"
#include "core/file_util.h"
#include "core/format.h"
#include "core/timer.h"
#include "render/render.h"
#include "rt_camera.h"
#include "trace/cl_tracer.h"
#include "trace/embree_tracer.h"
#include "trace/host_tracer.h"

namespace clrt {

namespace {

using nlohmann::json;

struct BenchOptions {
  std::vector<std::string> scenes;
  std::string device = "all";
  std::string json_path;
  std::string layout = "all";
  int width = 1280, height = 720, reps = 5, threads = 0;
  bool scaling = false, convergence = false, embree = true, methods = false;
  std::vector<std::string> qualities;  ///< --quality levels to compare (the build-quality sweep)
  int conv_width = 320, conv_height = 180;
};

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : (v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]));
}

/// Nanoseconds per origin that offset_point takes (median of reps over all points).
double offset_ns(const std::vector<SurfacePoint>& points, int reps) {
  std::vector<double> ns;
  volatile float sink = 0;
  for (int r = 0; r <= reps && !points.empty(); ++r) {
    Timer t;
    float acc = 0;
    for (const SurfacePoint& sp : points) {
      Vec3 o = offset_point(sp.p, sp.n_geo);
      acc += o.x + o.y + o.z;
    }
    sink = sink + acc;
    if (r > 0) ns.push_back(t.ms() * 1e6 / double(points.size()));
  }
  return median(ns);
}

/// Error of a tracer's answers against the reference.
json errors(const RaySet& set, const std::vector<RtHit>& hits, const std::vector<uint8_t>& occ) {
  size_t n = set.rays.size(), hm = 0, id = 0, flips = 0, both = 0, self = 0;
  double max_rel = 0, sum_rel = 0;
  for (size_t i = 0; i < n; ++i) {
    if (set.occlusion) {
      flips += occ[i] != set.ref_occ[i];
      continue;
    }
    const ExactHit& r = set.ref[i];
    const RtHit& h = hits[i];
    bool a = h.instance_id != RT_INVALID, b = r.instance_id != RT_INVALID;
    if (a != b) {
      hm++;
      continue;
    }
    if (!a) continue;
    if (!set.origin.empty() && set.origin[i] == std::make_pair(h.instance_id, h.prim_id)) self++;
    // Another triangle: a different answer, unless at the very same float t (an exact tie on
    // a shared edge or vertex). The t error is that of the hits on the reference's triangle.
    if (h.instance_id != r.instance_id || h.prim_id != r.prim_id) {
      id += h.t != float(r.t);
      continue;
    }
    double rel = std::fabs(double(h.t) - r.t) / std::max(r.t, 1e-30);
    max_rel = std::max(max_rel, rel);
    sum_rel += rel;
    both++;
  }
  json e;
  e["hit_miss_differs"] = n ? double(hm) / n : 0.0;
  e["id_differs"] = n ? double(id) / n : 0.0;
  e["max_rel_t_error"] = max_rel;
  e["mean_rel_t_error"] = both ? sum_rel / both : 0.0;
  e["occlusion_flips"] = set.occlusion && n ? double(flips) / n : 0.0;
  e["self_hits"] = n ? double(self) / n : 0.0;
  return e;
}

/// Times the tracers on one ray set, interleaved: a warm-up round, whose answers are checked
/// against the reference, then reps rounds of each tracer once, so that a load drifting on a
/// shared machine falls on every tracer alike.
std::vector<json> time_tracers(const std::vector<std::unique_ptr<Tracer>>& tracers, const RaySet& set, int reps) {
  size_t n = tracers.size();
  std::vector<std::vector<double>> ms(n), transfer(n);
  std::vector<json> out(n);
  std::vector<RtHit> hits;
  std::vector<uint8_t> occ;
  for (int r = 0; r <= reps; ++r)
    for (size_t i = 0; i < n; ++i) {
      Tracer& t = *tracers[i];
      if (set.occlusion)
        t.occluded(set.rays, occ);
      else
        t.closest(set.rays, hits);
      if (r == 0) {
        if (!(set.occlusion ? set.ref_occ.empty() : set.ref.empty())) out[i]["error"] = errors(set, hits, occ);
        continue;
      }
      ms[i].push_back(t.timings().kernel_ms);
      transfer[i].push_back(t.timings().transfer_ms);
    }
  auto mrays = [&](double m) { return m > 0 ? set.rays.size() / (m * 1e3) : 0.0; };
  for (size_t i = 0; i < n; ++i) {
    json& j = out[i];
    j["rays"] = set.rays.size();
    j["mrays_median"] = mrays(median(ms[i]));
    j["mrays_min"] = mrays(*std::max_element(ms[i].begin(), ms[i].end()));
    j["mrays_max"] = mrays(*std::min_element(ms[i].begin(), ms[i].end()));
    j["kernel_ms_median"] = median(ms[i]);
    j["transfer_ms_median"] = median(transfer[i]);
  }
  return out;
}

/// One context per OpenCL device that --device asks for (all, cl, cl:P:D; none for none).
std::vector<std::shared_ptr<ClContext>> bench_contexts(const BenchOptions& o) {
  std::vector<std::shared_ptr<ClContext>> contexts;
  if (o.device == "all")
    for (const ClDeviceInfo& d : list_cl_devices()) contexts.push_back(std::make_shared<ClContext>(d.spec()));
  else if (o.device == "cl" || o.device.rfind("cl:", 0) == 0)
    contexts.push_back(std::make_shared<ClContext>(o.device));
  return contexts;
}

/// The tracers to compare: host float, host double (reference), OpenCL devices, Embree.
std::vector<std::unique_ptr<Tracer>> make_tracers(const BenchOptions& o, const World& world) {
  std::vector<std::unique_ptr<Tracer>> t;
  std::vector<Layout> layouts;
  if (o.layout == "all") layouts = {Layout::binary, Layout::wide, Layout::compressed};
  else layouts = {parse_layout(o.layout)};
  for (Layout l : layouts) t.push_back(std::make_unique<HostTracer>(Precision::single, o.threads, l));
  t.push_back(std::make_unique<HostTracer>(Precision::dual, o.threads));
  if (o.methods)
    for (Precision p : {Precision::plain_slab, Precision::plain_triangle, Precision::plain})
      t.push_back(std::make_unique<HostTracer>(p, o.threads));
  for (const std::shared_ptr<ClContext>& context : bench_contexts(o)) {
    for (Layout l : layouts)
      t.push_back(std::make_unique<ClTracer>(context, true, "trace.cl", std::vector<std::string>{}, l));
    if (!o.methods) continue;
    for (std::vector<std::string> d : {std::vector<std::string>{"RT_PLAIN_SLAB"}, {"RT_PLAIN_TRIANGLE"},
                                       {"RT_PLAIN_SLAB", "RT_PLAIN_TRIANGLE"}})
      t.push_back(std::make_unique<ClTracer>(context, true, "trace.cl", d, Layout::binary));
  }
  if (o.embree && embree_available()) t.push_back(make_embree_tracer(world, o.threads));
  return t;
}

json bench_scene(const BenchOptions& o, const std::string& path) {
  json out;
  out["scene"] = path;
  Timer load;
  SceneDesc scene = load_scene(path);
  out["load_ms"] = load.ms();
  World world(std::move(scene));
  std::vector<double> tlas_ms, tlas_collapse_ms;
  for (int r = 0; r < std::max(3, o.reps); ++r) {
    FrameTimings ft = world.set_time(0);
    tlas_ms.push_back(ft.tlas_ms);
    tlas_collapse_ms.push_back(ft.tlas_collapse_ms);
  }
  const SceneBuffers& sb = world.buffers();
  double blas_sah = 0, collapse_ms = 0, wide_sah = 0;
  size_t blas_nodes = 0;
  for (const Blas& b : world.blases()) {
    blas_sah = std::max(blas_sah, b.stats().sah_cost), blas_nodes += b.stats().nodes;
    collapse_ms += b.collapse_ms();
    wide_sah = std::max(wide_sah, wide_stats(b.wide().nodes).sah_cost);
  }
  out["build"] = {{"blas_ms", world.blas_build_ms()}, {"tlas_ms_median", median(tlas_ms)},
                  {"blas_sah_max", blas_sah}, {"tlas_sah", world.tlas().stats.sah_cost},
                  {"blas_nodes", blas_nodes}, {"tlas_nodes", world.tlas().nodes.size()},
                  {"memory_bytes", sb.memory_bytes()}, {"unique_triangles", world.scene().unique_triangle_count()},
                  {"wide_memory_bytes", sb.memory_bytes(Layout::wide)}, {"blas_collapse_ms", collapse_ms},
                  {"compressed_memory_bytes", sb.memory_bytes(Layout::compressed)},
                  {"tlas_collapse_ms_median", median(tlas_collapse_ms)}, {"wide_sah_max", wide_sah},
                  {"wide_nodes", sb.wide_nodes.size()}, {"packets", sb.packets.size()},
                  {"instanced_triangles", world.scene().instanced_triangle_count()},
                  {"instances", world.scene().instances.size()}, {"variant", sb.single ? "single" : "tlas"}};

  HostTracer reference(Precision::dual, o.threads);
  reference.set_scene(sb);
  std::vector<RaySet> sets(1);
  sets[0].kind = "camera";
  sets[0].rays = camera_rays(world.scene(), o.width, o.height);
  reference.closest_exact(sets[0].rays, sets[0].ref);
  Secondary sec = secondary_rays(world, sets[0], o.methods);
  reference.occluded(sec.shadow.rays, sec.shadow.ref_occ);
  reference.closest_exact(sec.diffuse.rays, sec.diffuse.ref);
  sets.push_back(std::move(sec.shadow));
  sets.push_back(std::move(sec.diffuse));
  if (o.methods) {
    sec.shadow0.ref_occ = sets[1].ref_occ;
    sec.diffuse0.ref = sets[2].ref;
    sets.push_back(std::move(sec.shadow0));
    sets.push_back(std::move(sec.diffuse0));
    out["offset_ns_per_origin"] = offset_ns(sec.points, o.reps);
  }

  std::vector<std::unique_ptr<Tracer>> tracers = make_tracers(o, world);
  std::vector<json> tj(tracers.size());
  for (size_t i = 0; i < tracers.size(); ++i) {
    Tracer* t = tracers[i].get();
    tj[i]["name"] = t->name();
    Timer setup;
    t->set_scene(sb);
    tj[i]["setup_ms"] = setup.ms();
    if (auto* cl = dynamic_cast<ClTracer*>(t)) {
      tj[i]["compile_ms"] = cl->compile_ms();
      tj[i]["upload_ms"] = cl->upload_ms();
      tj[i]["variant"] = cl->variant().describe();
    }
#ifdef CLRT_HAVE_EMBREE
    if (auto* e = dynamic_cast<EmbreeTracer*>(t)) {
      tj[i]["embree_blas_ms"] = e->blas_build_ms();
      tj[i]["embree_tlas_ms"] = e->tlas_build_ms();
    }
#endif
  }
  for (const RaySet& set : sets) {
    if (set.rays.empty()) continue;
    std::vector<json> k = time_tracers(tracers, set, o.reps);
    for (size_t i = 0; i < tracers.size(); ++i) tj[i]["kinds"][set.kind] = std::move(k[i]);
  }
  for (json& t : tj) out["tracers"].push_back(std::move(t));
  return out;
}

/// The build-quality sweep of one scene: per level, the BLAS build (median of builds), its SAH
/// cost and references per triangle, and the wide layout's camera and shadow rays on the host
/// and the OpenCL devices, beside Embree's medium and high builds, all timed in the same
/// rounds; then the rays after which each slower build has paid for itself.
json quality_scene(const BenchOptions& o, const std::string& path) {
  json out;
  out["scene"] = path;
  if (ends_with(path, ".clrt")) throw Error(path, "the quality sweep builds the BLASes itself: give the scene file");
  const SceneDesc scene = load_scene(path);
  const int builds = std::max(3, o.reps);
  struct Level {
    std::string name;
    std::unique_ptr<World> world;
    std::vector<double> build_ms;
  };
  std::vector<Level> levels;
  for (const std::string& q : o.qualities) levels.push_back({q, nullptr, {}});
  // builds of every level take turns, so a drifting load falls on all alike
  for (int r = 0; r < builds; ++r)
    for (Level& l : levels) {
      WorldOptions wo;
      wo.blas.quality = parse_quality(l.name, "--quality");
      wo.quality_override = true;
      l.world = std::make_unique<World>(scene, wo);
      l.build_ms.push_back(l.world->blas_build_ms());
    }
  const World& base = *levels[0].world;
  HostTracer reference(Precision::dual, o.threads);
  reference.set_scene(base.buffers());
  std::vector<RaySet> sets(1);
  sets[0].kind = "camera";
  sets[0].rays = camera_rays(scene, o.width, o.height);
  reference.closest_exact(sets[0].rays, sets[0].ref);
  Secondary sec = secondary_rays(base, sets[0], false);
  reference.occluded(sec.shadow.rays, sec.shadow.ref_occ);
  sets.push_back(std::move(sec.shadow));

  std::vector<std::unique_ptr<Tracer>> tracers;
  std::vector<std::string> owner;  // the level or Embree build each tracer traces
  const std::vector<std::shared_ptr<ClContext>> contexts = bench_contexts(o);
  for (Level& l : levels) {
    tracers.push_back(std::make_unique<HostTracer>(Precision::single, o.threads, Layout::wide));
    owner.push_back(l.name);
    for (auto& c : contexts) {
      tracers.push_back(std::make_unique<ClTracer>(c, true, "trace.cl", std::vector<std::string>{}, Layout::wide));
      owner.push_back(l.name);
    }
    for (size_t i = tracers.size() - 1 - contexts.size(); i < tracers.size(); ++i) tracers[i]->set_scene(l.world->buffers());
  }
  json embree = json::array();
  if (o.embree && embree_available()) {
#ifdef CLRT_HAVE_EMBREE
    for (bool high : {false, true}) {
      std::vector<double> ms;
      std::unique_ptr<Tracer> t;
      for (int r = 0; r < builds; ++r) {
        t = make_embree_tracer(base, o.threads, high);
        ms.push_back(static_cast<EmbreeTracer&>(*t).blas_build_ms());
      }
      embree.push_back({{"name", t->name()}, {"build_ms_median", median(ms)}});
      tracers.push_back(std::move(t));
      owner.push_back(high ? "embree high" : "embree medium");
    }
#endif
  }
  std::vector<json> tj(tracers.size());
  for (size_t i = 0; i < tracers.size(); ++i) tj[i] = {{"name", tracers[i]->name()}, {"build", owner[i]}};
  for (const RaySet& set : sets) {
    if (set.rays.empty()) continue;
    std::vector<json> k = time_tracers(tracers, set, o.reps);
    for (size_t i = 0; i < tracers.size(); ++i) tj[i]["kinds"][set.kind] = std::move(k[i]);
  }
  for (Level& l : levels) {
    size_t refs = 0, tris = 0;
    double sah = 0, wide_sah = 0, binary_ms = 0;
    for (size_t m = 0; m < l.world->blases().size(); ++m) {
      const Blas& b = l.world->blases()[m];
      refs += b.triangles().size(), tris += l.world->scene().meshes[m].triangle_count();
      sah = std::max(sah, b.stats().sah_cost), binary_ms += b.stats().build_ms;
      wide_sah = std::max(wide_sah, wide_stats(b.wide().nodes).sah_cost);
    }
    json j = {{"quality", l.name}, {"build_ms_median", median(l.build_ms)}, {"binary_build_ms", binary_ms},
              {"sah", sah}, {"wide_sah", wide_sah}, {"references_per_triangle", tris ? double(refs) / tris : 0.0},
              {"wide_memory_bytes", l.world->buffers().memory_bytes(Layout::wide)}};
    for (size_t i = 0; i < tracers.size(); ++i)
      if (owner[i] == l.name) j["tracers"].push_back(tj[i]);
    out["levels"].push_back(j);
  }
  for (size_t e = 0; e < embree.size(); ++e) {
    for (size_t i = 0; i < tracers.size(); ++i)
      if (owner[i] == (e ? "embree high" : "embree medium")) embree[e]["kinds"] = tj[i]["kinds"];
  }
  out["embree"] = embree;
  // rays after which level b's build has paid for itself against level a's, on the host's
  // camera rays: (build_b - build_a) / (1 / rate_a - 1 / rate_b)
  auto host_rate = [](const json& level) { return level["tracers"][0]["kinds"]["camera"]["mrays_median"].get<double>(); };
  const json& lv = out["levels"];
  for (size_t a = 0; a < lv.size(); ++a)
    for (size_t b = 0; b < lv.size(); ++b) {
      double dt = (lv[b]["build_ms_median"].get<double>() - lv[a]["build_ms_median"].get<double>()) * 1e-3;
      double ra = host_rate(lv[a]) * 1e6, rb = host_rate(lv[b]) * 1e6;
      if (a == b || dt <= 0) continue;
      json be = {{"from", lv[a]["quality"]}, {"to", lv[b]["quality"]}};
      be["rays"] = rb > ra ? json(dt / (1 / ra - 1 / rb)) : json(nullptr);
      out["break_even"].push_back(be);
    }
  return out;
}

void print_quality(const json& s) {
  std::printf("\n== %s: build quality (wide layout; host camera / shadow, then each device's)\n",
              s["scene"].get<std::string>().c_str());
  std::printf("%-8s %10s %10s %8s %8s %8s  %s\n", "quality", "build ms", "binary ms", "SAH", "wide SAH", "refs/tri",
              "Mrays/s camera / shadow per tracer");
  for (const json& l : s["levels"]) {
    std::printf("%-8s %10.1f %10.1f %8.2f %8.2f %8.3f ", l["quality"].get<std::string>().c_str(),
                l["build_ms_median"].get<double>(), l["binary_build_ms"].get<double>(), l["sah"].get<double>(),
                l["wide_sah"].get<double>(), l["references_per_triangle"].get<double>());
    for (const json& t : l["tracers"])
      std::printf(" %s %s / %s;", t["name"].get<std::string>().substr(0, 14).c_str(),
                  format_significant(t["kinds"]["camera"]["mrays_median"].get<double>()).c_str(),
                  t["kinds"].contains("shadow") ? format_significant(t["kinds"]["shadow"]["mrays_median"].get<double>()).c_str() : "-");
    std::printf("\n");
  }
  for (const json& e : s["embree"])
    std::printf("%-24s build %10.1f ms, camera %s, shadow %s Mrays/s\n", e["name"].get<std::string>().c_str(),
                e["build_ms_median"].get<double>(), format_significant(e["kinds"]["camera"]["mrays_median"].get<double>()).c_str(),
                e["kinds"].contains("shadow") ? format_significant(e["kinds"]["shadow"]["mrays_median"].get<double>()).c_str() : "-");
  if (s.contains("break_even"))
    for (const json& b : s["break_even"])
      std::printf("break-even %s -> %s: %s\n", b["from"].get<std::string>().c_str(), b["to"].get<std::string>().c_str(),
                  b["rays"].is_null() ? "never (no faster on camera rays)"
                                      : (format_significant(b["rays"].get<double>() / 1e6) + " M camera rays").c_str());
}

void print_scene(const json& s) {
  const json& b = s["build"];
  std::printf("\n== %s: %zu instances, %zu unique / %zu instanced triangles, %s variant\n",
              s["scene"].get<std::string>().c_str(), b["instances"].get<size_t>(), b["unique_triangles"].get<size_t>(),
              b["instanced_triangles"].get<size_t>(), b["variant"].get<std::string>().c_str());
  std::printf("build: BLAS %.1f ms (max SAH %.2f, %zu nodes), TLAS %.3f ms median (SAH %.2f, %zu nodes), memory %.2f MiB\n",
              b["blas_ms"].get<double>(), b["blas_sah_max"].get<double>(), b["blas_nodes"].get<size_t>(),
              b["tlas_ms_median"].get<double>(), b["tlas_sah"].get<double>(), b["tlas_nodes"].get<size_t>(),
              b["memory_bytes"].get<double>() / 1048576.0);
  double tris = std::max(1.0, b["unique_triangles"].get<double>());
  std::printf("layouts: binary %.1f B/triangle; wide %.1f B/triangle, compressed %.1f (%zu nodes, %zu packets, max "
              "SAH %.2f), collapse BLAS %.1f ms (in the BLAS time), TLAS %.3f ms median (in the TLAS time)\n",
              b["memory_bytes"].get<double>() / tris, b["wide_memory_bytes"].get<double>() / tris,
              b["compressed_memory_bytes"].get<double>() / tris,
              b["wide_nodes"].get<size_t>(), b["packets"].get<size_t>(), b["wide_sah_max"].get<double>(),
              b["blas_collapse_ms"].get<double>(), b["tlas_collapse_ms_median"].get<double>());
  if (s.contains("offset_ns_per_origin"))
    std::printf("offset origin (Waechter-Binder): %.2f ns each; shadow0/diffuse0 are the shadow/diffuse rays leaving "
                "the hit point itself, checked against the answers for the offset rays\n",
                s["offset_ns_per_origin"].get<double>());
  std::printf("%-52s %-8s %9s %9s %9s %9s %9s %10s %10s %10s %10s %10s %10s\n", "tracer", "rays", "Mrays/s", "min", "max",
              "kern ms", "xfer ms", "hit/miss", "id diff", "max rel t", "mean rel t", "occ flips", "self hits");
  for (const json& t : s["tracers"]) {
    for (const char* kind : {"camera", "shadow", "diffuse", "shadow0", "diffuse0"}) {
      if (!t["kinds"].contains(kind)) continue;
      const json& k = t["kinds"][kind];
      const json& e = k["error"];
      std::printf("%-52s %-8s %9s %9s %9s %9.1f %9.1f %10.2e %10.2e %10.2e %10.2e %10.2e %10.2e\n",
                  t["name"].get<std::string>().substr(0, 52).c_str(), kind,
                  format_significant(k["mrays_median"].get<double>()).c_str(),
                  format_significant(k["mrays_min"].get<double>()).c_str(),
                  format_significant(k["mrays_max"].get<double>()).c_str(), k["kernel_ms_median"].get<double>(),
                  k["transfer_ms_median"].get<double>(), e["hit_miss_differs"].get<double>(),
                  e["id_differs"].get<double>(), e["max_rel_t_error"].get<double>(),
                  e["mean_rel_t_error"].get<double>(), e["occlusion_flips"].get<double>(), e["self_hits"].get<double>());
    }
    if (t.contains("compile_ms"))
      std::printf("%-52s kernel build %.1f ms (0 = reused this run), upload %.2f ms, %s\n", "",
                  t["compile_ms"].get<double>(), t["upload_ms"].get<double>(), t["variant"].get<std::string>().c_str());
    if (t.contains("embree_blas_ms"))
      std::printf("%-52s Embree build: BLAS %.1f ms, TLAS %.3f ms\n", "", t["embree_blas_ms"].get<double>(),
                  t["embree_tlas_ms"].get<double>());
  }
}

/// Least-squares slope of log(y) against log(x): the exponent of y ~ x^b.
double fit_exponent(const std::vector<double>& x, const std::vector<double>& y) {
  double n = double(x.size()), sx = 0, sy = 0, sxx = 0, sxy = 0;
  for (size_t i = 0; i < x.size(); ++i) {
    double lx = std::log(x[i]), ly = std::log(std::max(y[i], 1e-12));
    sx += lx, sy += ly, sxx += lx * lx, sxy += lx * ly;
  }
  double d = n * sxx - sx * sx;
  return d != 0 ? (n * sxy - sx * sy) / d : 0.0;
}

/// Camera-ray throughput of the host tracer on a world (median of reps).
double host_mrays(const World& w, const BenchOptions& o, int width, int height) {
  std::vector<std::unique_ptr<Tracer>> t;
  t.push_back(std::make_unique<HostTracer>(Precision::single, o.threads));
  t[0]->set_scene(w.buffers());
  RaySet set;
  set.rays = camera_rays(w.scene(), width, height);
  return time_tracers(t, set, o.reps)[0]["mrays_median"].get<double>();
}

json scaling(const BenchOptions& o) {
  json out;
  std::string cache = std::string(CLRT_ASSET_DIR) + "/cache/";
  std::vector<double> tris, build, mrays;
  std::printf("\n== scaling with mesh size (host float, %dx%d camera rays)\n%-18s %10s %10s %10s\n", o.width, o.height,
              "mesh", "triangles", "build ms", "Mrays/s");
  for (const char* f : {"dragon_11k.obj", "dragon_48k.obj", "dragon_202k.obj", "dragon_871k.obj"}) {
    World w(load_scene(cache + f));
    double m = host_mrays(w, o, o.width, o.height);
    tris.push_back(double(w.scene().unique_triangle_count()));
    build.push_back(w.blas_build_ms());
    mrays.push_back(m);
    std::printf("%-18s %10zu %10.1f %10s\n", f, w.scene().unique_triangle_count(), w.blas_build_ms(),
                format_significant(m).c_str());
    out["meshes"].push_back({{"mesh", f}, {"triangles", tris.back()}, {"build_ms", build.back()}, {"mrays", m}});
  }
  out["mesh_build_exponent"] = fit_exponent(tris, build);
  std::vector<double> inv;
  for (double m : mrays) inv.push_back(1.0 / m);
  out["mesh_ray_cost_exponent"] = fit_exponent(tris, inv);
  std::printf("fit: build ms ~ N^%.2f, time per ray ~ N^%.3f\n", out["mesh_build_exponent"].get<double>(),
              out["mesh_ray_cost_exponent"].get<double>());
  SceneDesc swarm = load_scene(std::string(CLRT_ASSET_DIR) + "/scenes/swarm.json");
  std::vector<double> count, tlas, cost;
  std::printf("\n== scaling with instances (swarm.json prefixes, host float)\n%-10s %12s %10s %10s\n", "instances",
              "triangles", "TLAS ms", "Mrays/s");
  for (size_t n : {1u, 10u, 100u, 1000u, 10000u}) {
    SceneDesc s = swarm;
    s.instances.resize(std::min(n, s.instances.size()));
    World w(s);
    std::vector<double> ms;
    for (int r = 0; r < std::max(3, o.reps); ++r) ms.push_back(w.set_time(0).tlas_ms);
    double m = host_mrays(w, o, o.width, o.height);
    count.push_back(double(n));
    tlas.push_back(median(ms));
    cost.push_back(1.0 / m);
    std::printf("%-10zu %12zu %10.3f %10s\n", n, s.instanced_triangle_count(), median(ms), format_significant(m).c_str());
    out["instances"].push_back({{"instances", n}, {"tlas_ms", median(ms)}, {"mrays", m}});
  }
  out["tlas_build_exponent"] = fit_exponent(std::vector<double>(count.begin() + 1, count.end()),
                                            std::vector<double>(tlas.begin() + 1, tlas.end()));
  out["instance_ray_cost_exponent"] = fit_exponent(count, cost);
  std::printf("fit: TLAS ms ~ N^%.2f (10 to 10,000), time per ray ~ N^%.3f\n", out["tlas_build_exponent"].get<double>(),
              out["instance_ray_cost_exponent"].get<double>());
  return out;
}

double rmse(const Image& a, const Image& b) {
  double s = 0;
  for (size_t i = 0; i < a.rgb.size(); ++i) s += (a.rgb[i] - b.rgb[i]) * (a.rgb[i] - b.rgb[i]);
  return std::sqrt(s / double(a.rgb.size()));
}

json convergence(const BenchOptions& o, Tracer& tracer) {
  json out;
  World world(load_scene(std::string(CLRT_ASSET_DIR) + "/scenes/default.json"));
  RenderOptions ro;
  ro.width = o.conv_width;
  ro.height = o.conv_height;
  ro.spp = 256;
  RenderStats st;
  Image ref = render(world, tracer, ro, st);
  std::printf("\n== convergence: default.json at %dx%d on %s, RMSE (linear RGB) against 256 spp\n%6s %10s %12s\n",
              ro.width, ro.height, tracer.name().c_str(), "spp", "render ms", "RMSE");
  for (int spp = 1; spp <= 64; spp *= 2) {
    ro.spp = spp;
    ro.seed = 7;  // a different seed than the reference's
    RenderStats s;
    Timer t;
    Image img = render(world, tracer, ro, s);
    double ms = t.ms();
    double e = rmse(img, ref);
    std::printf("%6d %10.1f %12.5f\n", spp, ms, e);
    out.push_back({{"spp", spp}, {"render_ms", ms}, {"rmse", e}});
  }
  return out;
}

}  // namespace

void add_bench(CLI::App& app) {
  auto* cmd = app.add_subcommand("bench", "compare every tracer on identical rays: speed and error against the reference");
  auto o = std::make_shared<BenchOptions>();
  cmd->add_option("scenes", o->scenes, "scene files (.json, .obj, .clrt)")->required();
  cmd->add_option("--device", o->device, "OpenCL devices to include: all, none, cl or cl:P:D")->capture_default_str();
  cmd->add_option("--json", o->json_path, "write every figure to this JSON file");
  cmd->add_option("--width", o->width, "camera width")->capture_default_str()->check(CLI::Range(1, 16384));
  cmd->add_option("--height", o->height, "camera height")->capture_default_str()->check(CLI::Range(1, 16384));
  cmd->add_option("--reps", o->reps, "timed repetitions after one warm-up")->capture_default_str()->check(CLI::Range(1, 1000));
  cmd->add_option("--layout", o->layout, "layouts to compare: binary|wide|compressed|all")
      ->capture_default_str()
      ->check(CLI::IsMember({"binary", "wide", "compressed", "all"}));
  cmd->add_option("--threads", o->threads, "host and Embree threads (0 = all cores)");
  cmd->add_flag("--scaling", o->scaling, "also measure scaling over dragon resolutions and instance counts");
  cmd->add_flag("--convergence", o->convergence, "also render the default scene at 1..64 spp against 256 spp");
  cmd->add_flag("!--no-embree", o->embree, "leave Embree out");
  cmd->add_option("--quality", o->qualities,
                  "build-quality sweep instead of the tracer comparison: the levels to compare (fast medium high), "
                  "each scene's BLASes built at each, Embree medium and high beside them")
      ->check(CLI::IsMember({"fast", "medium", "high"}));
  cmd->add_flag("--methods", o->methods,
                "robustness cost: also trace with the plain slab test, Moeller-Trumbore, and both (host and "
                "OpenCL), and the secondary rays without the origin offset");
  cmd->callback([o] {
    if (!o->json_path.empty()) check_writable(o->json_path);  // before the benchmark, not after it
    json all;
    std::vector<ClDeviceInfo> devs = list_cl_devices();
    all["embree"] = embree_available();
    std::printf("clrt bench: %d x %d camera rays, %d timed repetitions after a warm-up, medians; error against the "
                "double-precision host reference%s\n", o->width, o->height, o->reps,
                embree_available() ? "" : " (Embree column left out: clrt was built without libembree-dev)");
    std::printf("columns: hit/miss and id diff = fraction of rays whose hit/miss or triangle differs from the "
                "reference; max/mean rel t = relative t error of the hits on the reference's triangle; occ flips = "
                "fraction of occlusion answers that differ; self hits = fraction of closest hits on the triangle the "
                "ray leaves\n");
    for (const std::string& s : o->scenes) {
      if (!o->qualities.empty()) {
        json r = quality_scene(*o, s);
        print_quality(r);
        all["quality"].push_back(r);
        continue;
      }
      json r = bench_scene(*o, s);
      print_scene(r);
      all["scenes"].push_back(r);
    }
    if (o->scaling) all["scaling"] = scaling(*o);
    if (o->convergence) {
      DeviceArgs d;
      d.device = o->device == "all" ? "auto" : (o->device == "none" ? "host" : o->device);
      d.threads = o->threads;
      Device device = d.make();
      all["convergence"] = convergence(*o, *device.impl().tracer);
    }
    if (!o->json_path.empty()) {
      write_file_atomic(o->json_path, all.dump(1) + "\n");
      std::printf("\nwrote %s\n", o->json_path.c_str());
    }
  });
}

}  // namespace clrt
