#include "bench_rays.h"

#include <clrt/bench.h>

#include <cmath>
#include <cstring>

#include "api/api_impl.h"
#include "rt_camera.h"

namespace clrt {

RtHit to_hit(const ExactHit& e) {
  RtHit h{};
  h.t = float(e.t), h.u = float(e.u), h.v = float(e.v), h.instance_id = e.instance_id, h.prim_id = e.prim_id;
  return h;
}

Secondary secondary_rays(const World& world, const RaySet& camera, bool bare) {
  Secondary s;
  s.shadow.kind = "shadow", s.shadow0.kind = "shadow0";
  s.shadow.occlusion = s.shadow0.occlusion = true;
  s.diffuse.kind = "diffuse", s.diffuse0.kind = "diffuse0";
  // The hits' surface points; then the shadow rays light by light (consecutive rays toward one
  // light, as the renderer lays them out), then one diffuse ray per hit.
  std::vector<std::pair<uint32_t, SurfacePoint>> hits;
  for (size_t i = 0; i < camera.rays.size(); ++i)
    if (camera.ref[i].instance_id != RT_INVALID)
      hits.emplace_back(uint32_t(i), surface_point(world, camera.rays[i], to_hit(camera.ref[i])));
  for (const Light& l : world.scene().lights)
    for (const auto& [i, sp] : hits) {
      RtRay r, r0;
      double ndl, d2;
      if (!shadow_ray(sp, l, r, ndl, d2)) continue;
      s.shadow.rays.push_back(r);
      s.shadow.primary.push_back(i);
      if (!bare) continue;
      if (!shadow_ray(sp, l, r0, ndl, d2, false)) r0 = r, r0.o_x = sp.p.x, r0.o_y = sp.p.y, r0.o_z = sp.p.z;
      s.shadow0.rays.push_back(r0);
      s.shadow0.primary.push_back(i);
    }
  for (const auto& [i, sp] : hits) {
    const ExactHit& e = camera.ref[i];
    uint32_t h = rt_hash(uint32_t(i) * 0x9E3779B9u + 17u);
    double u1 = rt_unit(h), u2 = rt_unit(rt_hash(h));
    Vec3d n = sp.n_geo;
    Vec3d a = std::fabs(n.x) > 0.5 ? Vec3d{0, 1, 0} : Vec3d{1, 0, 0};
    Vec3d tx = normalize(cross(a, n)), ty = cross(n, tx);
    double r = std::sqrt(u1), phi = 2 * M_PI * u2;
    Vec3d d = tx * (r * std::cos(phi)) + ty * (r * std::sin(phi)) + n * std::sqrt(std::max(0.0, 1 - u1));
    Vec3 o = offset_point(sp.p, n);
    s.diffuse.rays.push_back(RtRay{o.x, o.y, o.z, 0.0f, float(d.x), float(d.y), float(d.z), INFINITY});
    s.diffuse.origin.emplace_back(e.instance_id, e.prim_id);
    s.diffuse.primary.push_back(uint32_t(i));
    s.points.push_back(sp);
    if (!bare) continue;
    s.diffuse0.rays.push_back(RtRay{sp.p.x, sp.p.y, sp.p.z, 0.0f, float(d.x), float(d.y), float(d.z), INFINITY});
    s.diffuse0.origin.emplace_back(e.instance_id, e.prim_id);
    s.diffuse0.primary.push_back(uint32_t(i));
  }
  return s;
}

SecondaryRays secondary_rays(const Scene& scene, const std::vector<Ray>& primary, int threads) {
  if (threads < 0)
    throw Error("secondary_rays", "threads " + std::to_string(threads) + " is negative (0: all cores)");
  const World& world = scene.impl().built("secondary_rays");
  // Ray and RtRay are the same 32-byte record (checked in src/api/device.cpp).
  RaySet camera;
  camera.rays.resize(primary.size());
  if (!primary.empty()) std::memcpy(camera.rays.data(), primary.data(), primary.size() * sizeof(Ray));
  HostTracer reference(Precision::dual, threads);
  reference.set_scene(world.buffers());
  reference.closest_exact(camera.rays, camera.ref);
  Secondary sec = secondary_rays(world, camera, false);
  auto to_rays = [](const std::vector<RtRay>& rays) {
    std::vector<Ray> out(rays.size());
    if (!out.empty()) std::memcpy(out.data(), rays.data(), rays.size() * sizeof(Ray));
    return out;
  };
  SecondaryRays out;
  out.shadow = to_rays(sec.shadow.rays);
  out.shadow_primary = std::move(sec.shadow.primary);
  out.diffuse = to_rays(sec.diffuse.rays);
  out.diffuse_primary = std::move(sec.diffuse.primary);
  return out;
}

}  // namespace clrt
