/// The benchmark (include/clrt/bench.h, src/bench/bench.h): every available tracer on
/// identical rays, in one process: throughput (median of timed repetitions after a warm-up),
/// build figures, and error against the double-precision reference; the build-quality sweep;
/// render convergence and scaling with mesh size and instance count.
#include "bench.h"

#include <algorithm>
#include <cmath>

#include "api/api_impl.h"
#include "bench_rays.h"
#include "core/build_quality.h"
#include "core/error.h"
#include "core/file_util.h"
#include "core/timer.h"
#include "render/render.h"
#include "trace/cl_tracer.h"
#include "trace/embree_tracer.h"
#include "trace/host_tracer.h"
#include "world/clrt_file.h"

namespace clrt {

namespace {

using nlohmann::json;

void check_options(const BenchOptions& o) {
  auto positive = [](int v, const char* what) {
    if (v < 1) throw Error(std::string("BenchOptions::") + what, std::to_string(v) + " is not positive");
  };
  positive(o.width, "width"), positive(o.height, "height"), positive(o.reps, "reps");
  positive(o.convergence_width, "convergence_width"), positive(o.convergence_height, "convergence_height");
  if (o.threads < 0) throw Error("BenchOptions::threads", std::to_string(o.threads) + " is negative (0: all cores)");
}

std::string assets_dir(const BenchOptions& o) { return o.assets_dir.empty() ? CLRT_ASSET_DIR : o.assets_dir; }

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
  std::vector<std::string> clock_note(n);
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
      if (!t.timings().clock_note.empty()) clock_note[i] = t.timings().clock_note;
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
    if (!clock_note[i].empty()) j["clock_note"] = clock_note[i];
  }
  return out;
}

/// One context per OpenCL device that BenchOptions::devices asks for (all, cl, cl:P:D; none
/// for anything else).
std::vector<std::shared_ptr<ClContext>> bench_contexts(const BenchOptions& o) {
  std::vector<std::shared_ptr<ClContext>> contexts;
  if (o.devices == "all")
    for (const ClDeviceInfo& d : list_cl_devices()) contexts.push_back(std::make_shared<ClContext>(d.spec()));
  else if (o.devices == "cl" || o.devices.rfind("cl:", 0) == 0)
    contexts.push_back(std::make_shared<ClContext>(o.devices));
  return contexts;
}

/// The tracers to compare: host float, host double (reference), OpenCL devices, Embree.
std::vector<std::unique_ptr<Tracer>> make_tracers(const BenchOptions& o, const World& world) {
  std::vector<std::unique_ptr<Tracer>> t;
  for (Layout l : o.layouts) {
    t.push_back(std::make_unique<HostTracer>(Precision::single, o.threads, l));
    // the packet walk on every ray kind (auto would walk the diffuse rays one by one)
    if (l == Layout::wide) t.push_back(std::make_unique<HostTracer>(Precision::single, o.threads, l, Packets::on));
  }
  t.push_back(std::make_unique<HostTracer>(Precision::dual, o.threads));
  if (o.methods)
    for (Precision p : {Precision::plain_slab, Precision::plain_triangle, Precision::plain})
      t.push_back(std::make_unique<HostTracer>(p, o.threads));
  for (const std::shared_ptr<ClContext>& context : bench_contexts(o)) {
    for (Layout l : o.layouts) {
      t.push_back(std::make_unique<ClTracer>(context, true, "trace.cl", std::vector<std::string>{}, l));
      if (l == Layout::wide)  // the packet kernels on every ray kind
        t.push_back(std::make_unique<ClTracer>(context, true, "trace.cl", std::vector<std::string>{}, l, Packets::on));
    }
    if (!o.methods) continue;
    for (std::vector<std::string> d : {std::vector<std::string>{"RT_PLAIN_SLAB"}, {"RT_PLAIN_TRIANGLE"},
                                       {"RT_PLAIN_SLAB", "RT_PLAIN_TRIANGLE"}})
      t.push_back(std::make_unique<ClTracer>(context, true, "trace.cl", d, Layout::binary));
  }
  if (o.embree && embree_available()) {
    // Embree's single-ray API, and its packet API over consecutive rays of the set (a scan
    // line's camera rays, the shadow rays of neighbouring hits), the coherent flag set.
    for (int packet : {1, 8, 16}) t.push_back(make_embree_tracer(world, o.threads, false, packet));
  }
  return t;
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

double rmse(const std::vector<float>& a, const std::vector<float>& b) {
  double s = 0;
  for (size_t i = 0; i < a.size(); ++i) s += (a[i] - b[i]) * (a[i] - b[i]);
  return std::sqrt(s / double(a.size()));
}

/// Per-frame TLAS rebuild times (World::set_time), ms, with the collapse's part of each.
struct TlasFrames {
  std::vector<double> ms, collapse_ms;
};

/// Times per-frame TLAS rebuilds. The first frames after the build pay for fresh memory and
/// the pool's first wake-ups, so the frames run to 101 (at least reps, and no more than about
/// a second's worth beyond reps).
TlasFrames time_tlas_frames(World& world, int reps) {
  constexpr int kTlasFrames = 101;
  TlasFrames f;
  Timer frames;
  for (int r = 0; r < std::max(3, reps) || (r < kTlasFrames && frames.ms() < 1000.0); ++r) {
    FrameTimings ft = world.set_time(0);
    f.ms.push_back(ft.tlas_ms);
    f.collapse_ms.push_back(ft.tlas_collapse_ms);
  }
  return f;
}

}  // namespace

json bench_scene_json(const std::string& path, const BenchOptions& o) {
  check_options(o);
  json out;
  out["scene"] = path;
  Timer load;
  std::unique_ptr<World> loaded =
      ends_with(path, ".clrt") ? load_world(path) : std::make_unique<World>(load_scene(path));
  World& world = *loaded;
  out["load_ms"] = load.ms();
  const TlasFrames frames = time_tlas_frames(world, o.reps);
  out["tlas_frames"] = frames.ms.size();
  const SceneBuffers& sb = world.buffers();
  double blas_sah = 0, collapse_ms = 0, wide_sah = 0;
  size_t blas_nodes = 0;
  for (const Blas& b : world.blases()) {
    blas_sah = std::max(blas_sah, b.stats().sah_cost), blas_nodes += b.stats().nodes;
    collapse_ms += b.collapse_ms();
    wide_sah = std::max(wide_sah, wide_stats(b.wide().nodes).sah_cost);
  }
  out["build"] = {{"blas_ms", world.blas_build_ms()}, {"tlas_ms_median", median(frames.ms)},
                  {"blas_sah_max", blas_sah}, {"tlas_sah", tlas_stats(world.tlas()).sah_cost},
                  {"blas_nodes", blas_nodes}, {"tlas_nodes", world.tlas().nodes.size()},
                  {"memory_bytes", sb.memory_bytes()}, {"unique_triangles", world.scene().unique_triangle_count()},
                  {"wide_memory_bytes", sb.memory_bytes(Layout::wide)}, {"blas_collapse_ms", collapse_ms},
                  {"compressed_memory_bytes", sb.memory_bytes(Layout::compressed)},
                  {"tlas_collapse_ms_median", median(frames.collapse_ms)}, {"wide_sah_max", wide_sah},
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
json bench_quality_json(const std::string& path, const BenchOptions& o) {
  check_options(o);
  json out;
  out["scene"] = path;
  if (ends_with(path, ".clrt")) throw Error(path, "the quality sweep builds the BLASes itself: give the scene file");
  if (o.qualities.empty()) throw Error("BenchOptions::qualities", "no build quality to compare");
  const SceneDesc scene = load_scene(path);
  const int builds = std::max(3, o.reps);
  struct Level {
    BuildQuality quality;
    std::string name;
    std::unique_ptr<World> world;
    std::vector<double> build_ms;
  };
  std::vector<Level> levels;
  for (BuildQuality q : o.qualities) levels.push_back({q, quality_name(q), nullptr, {}});
  // builds of every level take turns, so a drifting load falls on all alike
  for (int r = 0; r < builds; ++r)
    for (Level& l : levels) {
      WorldOptions wo;
      wo.blas.quality = l.quality;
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

json bench_scaling_json(const BenchOptions& o) {
  check_options(o);
  json out;
  const std::string assets = assets_dir(o);
  std::vector<double> tris, build, mrays;
  for (const char* f : {"dragon_11k.obj", "dragon_48k.obj", "dragon_202k.obj", "dragon_871k.obj"}) {
    World w(load_scene(assets + "/cache/" + f));
    double m = host_mrays(w, o, o.width, o.height);
    tris.push_back(double(w.scene().unique_triangle_count()));
    build.push_back(w.blas_build_ms());
    mrays.push_back(m);
    out["meshes"].push_back({{"mesh", f}, {"triangles", tris.back()}, {"build_ms", build.back()}, {"mrays", m}});
  }
  out["mesh_build_exponent"] = fit_exponent(tris, build);
  std::vector<double> inv;
  for (double m : mrays) inv.push_back(1.0 / m);
  out["mesh_ray_cost_exponent"] = fit_exponent(tris, inv);
  SceneDesc swarm = load_scene(assets + "/scenes/swarm.json");
  std::vector<double> count, tlas, cost;
  for (size_t n : {1u, 10u, 100u, 1000u, 10000u}) {
    SceneDesc s = swarm;
    s.instances.resize(std::min(n, s.instances.size()));
    World w(s);
    const std::vector<double> ms = time_tlas_frames(w, o.reps).ms;
    double m = host_mrays(w, o, o.width, o.height);
    count.push_back(double(n));
    tlas.push_back(median(ms));
    cost.push_back(1.0 / m);
    out["instances"].push_back(
        {{"instances", n}, {"triangles", s.instanced_triangle_count()}, {"tlas_ms", median(ms)}, {"mrays", m}});
  }
  out["tlas_build_exponent"] = fit_exponent(std::vector<double>(count.begin() + 1, count.end()),
                                            std::vector<double>(tlas.begin() + 1, tlas.end()));
  out["instance_ray_cost_exponent"] = fit_exponent(count, cost);
  return out;
}

json bench_convergence_json(const BenchOptions& o, Device& device) {
  check_options(o);
  json out = json::array();
  // Through the public Device: it gives its tracer the convergence scene and, at its next trace
  // or render, the caller's scene again. Its renderer is kept across the renders, so render_ms
  // is a warm renderer's time, as for the frames of clrt render.
  Scene scene = Scene::load(assets_dir(o) + "/scenes/default.json");
  RenderOptions ro;
  ro.width = o.convergence_width;
  ro.height = o.convergence_height;
  ro.spp = 256;
  std::vector<float> ref(3 * ro.region().pixel_count()), img(ref.size());
  device.render(scene, ro, ref.data());
  for (int spp = 1; spp <= 64; spp *= 2) {
    ro.spp = spp;
    ro.seed = 7;  // a different seed than the reference's
    Timer t;
    device.render(scene, ro, img.data());
    double ms = t.ms();
    out.push_back({{"spp", spp}, {"render_ms", ms}, {"rmse", rmse(img, ref)}});
  }
  return out;
}

std::string bench_scene(const std::string& scene_path, const BenchOptions& options) {
  return bench_scene_json(scene_path, options).dump(1);
}

std::string bench_quality(const std::string& scene_path, const BenchOptions& options) {
  return bench_quality_json(scene_path, options).dump(1);
}

std::string bench_scaling(const BenchOptions& options) { return bench_scaling_json(options).dump(1); }

std::string bench_convergence(const BenchOptions& options, Device& device) {
  return bench_convergence_json(options, device).dump(1);
}

}  // namespace clrt
