#include "oracle.h"

#include <algorithm>

#include "bvh/sah_builder.h"

#include <doctest/doctest.h>

#include <cstdlib>
#include <fstream>
#include <sstream>
#include <sys/stat.h>

#include "render/render.h"
#include "trace/host_tracer.h"

namespace clrt::test {

Oracle::Oracle(const World& world) : Oracle(world.scene(), [&] {
  std::vector<Mat4> m;
  for (size_t i = 0; i < world.scene().instances.size(); ++i) m.push_back(world.world_from_object(i));
  return m;
}()) {}

Oracle::Oracle(const SceneDesc& scene, const std::vector<Mat4>& wfo) {
  for (size_t i = 0; i < scene.instances.size(); ++i) {
    const Mesh& mesh = scene.meshes[scene.instances[i].mesh];
    first_tri_of_instance_.push_back(tris_.size());
    shape_of_instance_.push_back(wfo[i].shape_condition() / 3.0);
    mesh_of_instance_.push_back(scene.instances[i].mesh);
    for (size_t p = 0; p < mesh.triangle_count(); ++p) {
      Tri t{wfo[i].point(Vec3d{mesh.vertex(p, 0)}), wfo[i].point(Vec3d{mesh.vertex(p, 1)}),
            wfo[i].point(Vec3d{mesh.vertex(p, 2)}), uint32_t(i), uint32_t(p)};
      tris_.push_back(t);
      bounds_.grow(Vec3(t.a));
      bounds_.grow(Vec3(t.b));
      bounds_.grow(Vec3(t.c));
    }
  }
  // Spatially coherent runs: sort by a coarse grid cell of the centroid (x-major).
  Vec3d lo{bounds_.min}, ext{bounds_.extent()};
  auto cell = [&](const Tri& t) {
    Vec3d c = (t.a + t.b + t.c) / 3.0 - lo;
    auto q = [&](double x, double e) { return e > 0 ? std::min(63, int(64 * x / e)) : 0; };
    int x = q(c.x, ext.x), y = q(c.y, ext.y), z = q(c.z, ext.z);
    return (x << 12) | ((x & 1 ? 63 - y : y) << 6) | (y & 1 ? 63 - z : z);
  };
  std::vector<Tri> sorted = tris_;
  std::stable_sort(sorted.begin(), sorted.end(), [&](const Tri& a, const Tri& b) { return cell(a) < cell(b); });
  index_of_.assign(tris_.size(), 0);
  tris_.swap(sorted);
  for (size_t k = 0; k < tris_.size(); ++k) index_of_[first_tri_of_instance_[tris_[k].instance] + tris_[k].prim] = k;
  for (uint32_t first = 0; first < tris_.size(); first += 64) {
    Chunk c{{INFINITY, INFINITY, INFINITY}, {-INFINITY, -INFINITY, -INFINITY}, first,
            uint32_t(std::min<size_t>(64, tris_.size() - first))};
    for (uint32_t k = first; k < first + c.count; ++k)
      for (const Vec3d& p : {tris_[k].a, tris_[k].b, tris_[k].c}) c.min = vmin(c.min, p), c.max = vmax(c.max, p);
    Vec3d pad = (vmax(vmax(c.min * -1.0, c.max), c.max * -1.0) + Vec3d{1, 1, 1}) * 1e-9;
    c.min = c.min - pad, c.max = c.max + pad;
    chunks_.push_back(c);
  }
  for (size_t g = 0; g < chunks_.size(); g += 64) {
    Chunk group = chunks_[g];
    for (size_t k = g; k < std::min(chunks_.size(), g + 64); ++k)
      group.min = vmin(group.min, chunks_[k].min), group.max = vmax(group.max, chunks_[k].max);
    groups_.push_back(group);
  }
  extent_ = length(Vec3d{bounds_.extent()});
}

namespace {

/// Moeller-Trumbore in double; boundary counts as inside, by `slack` in barycentrics.
bool mt(const Vec3d& o, const Vec3d& d, const Vec3d& a, const Vec3d& b, const Vec3d& c, double slack,
        double& t, double& u, double& v) {
  Vec3d e1 = b - a, e2 = c - a, p = cross(d, e2);
  double det = dot(e1, p);
  if (det == 0 || !std::isfinite(det)) return false;
  double inv = 1 / det;
  Vec3d s = o - a;
  u = dot(s, p) * inv;
  if (u < -slack || u > 1 + slack) return false;
  Vec3d q = cross(s, e1);
  v = dot(d, q) * inv;
  if (v < -slack || u + v > 1 + slack) return false;
  t = dot(e2, q) * inv;
  return std::isfinite(t);
}

bool slab(const Vec3d& o, const Vec3d& inv, const Vec3d& mn, const Vec3d& mx, double tmin, double tmax) {
  for (int a = 0; a < 3; ++a) {
    double t0 = (mn[a] - o[a]) * inv[a], t1 = (mx[a] - o[a]) * inv[a];
    if (std::isnan(t0) || std::isnan(t1)) continue;  // in the slab's plane: keep
    if (t0 > t1) std::swap(t0, t1);
    tmin = std::max(tmin, t0), tmax = std::min(tmax, t1);
  }
  return tmin <= tmax;
}

}  // namespace

OracleHit Oracle::closest(const RtRay& r) const {
  OracleHit best;
  Vec3d o{r.o_x, r.o_y, r.o_z}, d{r.d_x, r.d_y, r.d_z};
  if (!finite(o) || !finite(d) || (d.x == 0 && d.y == 0 && d.z == 0)) return best;
  Vec3d inv{1 / d.x, 1 / d.y, 1 / d.z};
  double tmax = r.tmax;
  for (size_t g = 0; g < chunks_.size(); g += 64) {
    const Chunk& group = groups_[g / 64];
    if (!slab(o, inv, group.min, group.max, r.tmin, tmax)) continue;
    for (size_t ci = g; ci < std::min(chunks_.size(), g + 64); ++ci) {
    const Chunk& c = chunks_[ci];
    if (!slab(o, inv, c.min, c.max, r.tmin, tmax)) continue;
    for (uint32_t k = c.first; k < c.first + c.count; ++k) {
      double t, u, v;
      const Tri& tr = tris_[k];
      if (mt(o, d, tr.a, tr.b, tr.c, 0.0, t, u, v) && t > r.tmin && t < tmax) {
        tmax = t;
        best = {true, t, u, v, tr.instance, tr.prim};
      }
    }
    }
  }
  return best;
}

std::vector<OracleHit> Oracle::all(const RtRay& r, const std::vector<uint32_t>& instance_masks, uint32_t ray_mask) const {
  std::vector<OracleHit> out;
  Vec3d o{r.o_x, r.o_y, r.o_z}, d{r.d_x, r.d_y, r.d_z};
  if (!finite(o) || !finite(d) || (d.x == 0 && d.y == 0 && d.z == 0) || std::isnan(r.tmin) || std::isnan(r.tmax))
    return out;
  Vec3d inv{1 / d.x, 1 / d.y, 1 / d.z};
  for (size_t ci = 0; ci < chunks_.size(); ++ci) {
    const Chunk& c = chunks_[ci];
    if (!slab(o, inv, c.min, c.max, r.tmin, r.tmax)) continue;
    for (uint32_t k = c.first; k < c.first + c.count; ++k) {
      const Tri& tr = tris_[k];
      if (!instance_masks.empty() && (instance_masks[tr.instance] & ray_mask) == 0) continue;
      if (instance_masks.empty() && ray_mask == 0) continue;
      double t, u, v;
      if (mt(o, d, tr.a, tr.b, tr.c, 0.0, t, u, v) && t > r.tmin && t < r.tmax)
        out.push_back({true, t, u, v, tr.instance, tr.prim});
    }
  }
  std::sort(out.begin(), out.end(), [](const OracleHit& a, const OracleHit& b) {
    return a.t != b.t ? a.t < b.t : a.instance != b.instance ? a.instance < b.instance : a.prim < b.prim;
  });
  return out;
}

std::vector<double> Oracle::winding_numbers(const Vec3d& p) const {
  std::vector<double> sum(first_tri_of_instance_.size(), 0.0);
  for (const Tri& tr : tris_) {
    Vec3d a = tr.a - p, b = tr.b - p, c = tr.c - p;
    double la = length(a), lb = length(b), lc = length(c);
    double num = dot(a, cross(b, c));
    double den = la * lb * lc + dot(a, b) * lc + dot(b, c) * la + dot(c, a) * lb;
    sum[tr.instance] += 2 * std::atan2(num, den) / (4 * M_PI);
  }
  return sum;
}

const Oracle::Tri* Oracle::find(uint32_t instance, uint32_t prim) const {
  if (instance >= first_tri_of_instance_.size()) return nullptr;
  size_t slot = first_tri_of_instance_[instance] + prim;
  if (slot >= index_of_.size()) return nullptr;
  size_t k = index_of_[slot];
  if (tris_[k].instance != instance || tris_[k].prim != prim) return nullptr;
  return &tris_[k];
}

double Oracle::hit_with_slack(const RtRay& r, uint32_t instance, uint32_t prim, double slack) const {
  const Tri* tr = find(instance, prim);
  if (!tr) return NAN;
  Vec3d e[3] = {tr->b - tr->a, tr->c - tr->b, tr->a - tr->c};
  double longest = std::max({length(e[0]), length(e[1]), length(e[2])});
  double altitude = length(cross(e[0], tr->c - tr->a)) / longest;
  if (!(altitude > 0)) return NAN;
  double t, u, v;
  if (!mt({r.o_x, r.o_y, r.o_z}, {r.d_x, r.d_y, r.d_z}, tr->a, tr->b, tr->c, slack / altitude, t, u, v)) return NAN;
  return t;
}

bool Oracle::in_plane(const RtRay& r, uint32_t instance, uint32_t prim) const {
  const Tri* tr = find(instance, prim);
  if (!tr) return false;
  Vec3d o{r.o_x, r.o_y, r.o_z}, d{r.d_x, r.d_y, r.d_z}, n = cross(tr->b - tr->a, tr->c - tr->a), oa = o - tr->a;
  double ln = length(n);
  return ln > 0 && std::fabs(dot(n, d)) <= 1e-12 * ln * length(d) && std::fabs(dot(n, oa)) <= 1e-12 * ln * length(oa);
}

double Oracle::position_tolerance(const RtRay& r, double t, uint32_t instance, uint32_t prim) const {
  const Tri* tr = find(instance, prim);
  Vec3d o{r.o_x, r.o_y, r.o_z}, d{r.d_x, r.d_y, r.d_z};
  auto inf_norm = [](const Vec3d& v) { return std::max({std::fabs(v.x), std::fabs(v.y), std::fabs(v.z)}); };
  double mag = inf_norm(o) + std::fabs(t) * inf_norm(d) + (tr ? std::max({inf_norm(tr->a), inf_norm(tr->b), inf_norm(tr->c)}) : extent_);
  double cos_theta = 1;
  if (tr) {
    Vec3d n = cross(tr->b - tr->a, tr->c - tr->a);
    cos_theta = std::fabs(dot(n, d)) / (length(n) * length(d));
  }
  // An instance's object-space ray is off by its transform's shape condition times the float
  // rounding (see kMaxShapeCondition); rotations and axis scales have 1.
  double shape = tr ? std::max(1.0, shape_of_instance_[tr->instance]) : 1.0;
  return 16.0 * std::ldexp(1.0, -24) * mag * shape / std::max(cos_theta, 1e-7);
}

std::string Comparison::summary() const {
  std::ostringstream s;
  s << rays << " rays, " << hits << " hits; hit/miss differs " << hit_miss_differs << ", triangle differs "
    << prim_differs << ", ties " << ties << ", t outside tolerance " << t_outside << ", in-plane hits " << in_plane_hits << ", max rel t error "
    << max_rel_t_error << ", max t error / tolerance " << max_tolerance_used;
  if (!first_failure.empty()) s << "; first failure: " << first_failure;
  return s.str();
}

std::vector<OracleHit> oracle_hits(const Oracle& oracle, const std::vector<RtRay>& rays) {
  std::vector<OracleHit> refs(rays.size());
  parallel_ranges(rays.size(), 0, [&](size_t begin, size_t end) {
    for (size_t i = begin; i < end; ++i) refs[i] = oracle.closest(rays[i]);
  });
  return refs;
}

Comparison compare_with_oracle(const Oracle& oracle, const std::vector<RtRay>& rays,
                               const std::vector<RtHit>& hits) {
  std::vector<OracleHit> refs(rays.size());
  for (size_t i = 0; i < rays.size(); ++i) refs[i] = oracle.closest(rays[i]);
  return compare_with_oracle(oracle, rays, hits, refs);
}

Comparison compare_with_oracle(const Oracle& oracle, const std::vector<RtRay>& rays,
                               const std::vector<RtHit>& hits, const std::vector<OracleHit>& refs) {
  Comparison c;
  c.rays = rays.size();
  auto fail = [&](size_t i, const std::string& what, const OracleHit& ref) {
    if (!c.first_failure.empty()) return;
    const RtRay& r = rays[i];
    std::ostringstream s;
    s.precision(9);
    s << "ray " << i << " o=(" << r.o_x << "," << r.o_y << "," << r.o_z << ") d=(" << r.d_x << "," << r.d_y << ","
      << r.d_z << ") [" << r.tmin << "," << r.tmax << "]: " << what << " (tracer t=" << hits[i].t << " inst "
      << hits[i].instance_id << " prim " << hits[i].prim_id << "; oracle t=" << ref.t << " inst " << ref.instance
      << " prim " << ref.prim << ")";
    c.first_failure = s.str();
  };
  for (size_t i = 0; i < rays.size(); ++i) {
    const RtRay& r = rays[i];
    const OracleHit& ref = refs[i];
    const RtHit& h = hits[i];
    bool tracer_hit = h.instance_id != RT_INVALID;
    if (ref.hit) c.hits++;
    if (tracer_hit && oracle.in_plane(r, h.instance_id, h.prim_id)) {
      c.in_plane_hits++;
      fail(i, "hit on a triangle whose plane the ray lies in", ref);
      continue;
    }
    if (tracer_hit != ref.hit) {
      // A tie: the triangle one side hit is met within the tolerance of its edge.
      uint32_t inst = tracer_hit ? h.instance_id : ref.instance, prim = tracer_hit ? h.prim_id : ref.prim;
      double t = tracer_hit ? double(h.t) : ref.t;
      double tol = oracle.position_tolerance(r, t, inst, prim);
      bool tie = !std::isnan(oracle.hit_with_slack(r, inst, prim, tol)) &&
                 std::isnan(oracle.hit_with_slack(r, inst, prim, -tol));
      if (tie) {
        c.ties++;
      } else {
        c.hit_miss_differs++;
        fail(i, "hit/miss differs", ref);
      }
      continue;
    }
    if (!ref.hit) continue;
    double tol = oracle.position_tolerance(r, ref.t, ref.instance, ref.prim) / length(Vec3d{r.d_x, r.d_y, r.d_z});
    if (h.instance_id != ref.instance || h.prim_id != ref.prim) {
      double tol_other = oracle.position_tolerance(r, h.t, h.instance_id, h.prim_id);
      double t_other = oracle.hit_with_slack(r, h.instance_id, h.prim_id, tol_other);
      bool tracer_on_edge = std::isnan(oracle.hit_with_slack(r, h.instance_id, h.prim_id, -tol_other));
      tol_other /= length(Vec3d{r.d_x, r.d_y, r.d_z});
      double tt = std::max(tol, tol_other);
      bool same_t = !std::isnan(t_other) && std::fabs(t_other - ref.t) <= tt && std::fabs(h.t - ref.t) <= tt;
      // The oracle's triangle is met only within the tolerance of its edge, so a float
      // tracer may pass it by and find the next surface, which it must then really hit.
      bool ref_on_edge = std::isnan(oracle.hit_with_slack(r, ref.instance, ref.prim, -tol * length(Vec3d{r.d_x, r.d_y, r.d_z})));
      bool next_ok = !std::isnan(t_other) && std::fabs(t_other - h.t) <= tol_other;
      if (same_t || ((ref_on_edge || tracer_on_edge) && next_ok)) {
        c.ties++;
      } else {
        c.prim_differs++;
        fail(i, "triangle differs", ref);
      }
      continue;
    }
    double err = std::fabs(h.t - ref.t);
    c.max_rel_t_error = std::max(c.max_rel_t_error, err / std::max(ref.t, 1e-300));
    if (tol > 0) c.max_tolerance_used = std::max(c.max_tolerance_used, err / tol);
    if (err > tol) {
      c.t_outside++;
      fail(i, "t outside tolerance " + std::to_string(tol), ref);
    }
  }
  return c;
}

size_t scaled_ray_count(size_t count) {
  if (const char* scale = std::getenv("CLRT_TEST_RAY_SCALE")) {
    const double f = std::atof(scale);
    if (f > 0 && f < 1) count = std::max(std::min<size_t>(count, 4000), size_t(double(count) * f));
  }
  return count;
}

std::vector<RtRay> test_rays(const Mesh& mesh, const Aabb& wb, size_t count, uint32_t seed) {
  count = scaled_ray_count(count);
  std::mt19937 rng(seed);
  test::Uniform<float> uni(0.0f, 1.0f);
  test::Normal<float> gauss;
  Vec3 lo = wb.min, ext = wb.extent();
  float diag = length(ext);
  auto inside = [&] { return Vec3{lo.x + uni(rng) * ext.x, lo.y + uni(rng) * ext.y, lo.z + uni(rng) * ext.z}; };
  auto sphere = [&] {
    Vec3 d{gauss(rng), gauss(rng), gauss(rng)};
    return length(d) > 0 ? d / length(d) : Vec3{1, 0, 0};
  };
  std::vector<RtRay> rays;
  rays.reserve(count);
  auto push = [&](Vec3 o, Vec3 d) {
    rays.push_back(RtRay{o.x, o.y, o.z, 0.0f, d.x, d.y, d.z, INFINITY});
  };
  for (size_t i = 0; i < count; ++i) {
    switch (i % 4) {
      case 0: {  // random: from a sphere around the bounds towards a point inside
        Vec3 o = wb.center() + sphere() * diag;
        push(o, (inside() - o) * (0.5f + uni(rng)));
        break;
      }
      case 1:  // from inside the bounds in a random direction
        push(inside(), sphere() * (0.1f + 4 * uni(rng)));
        break;
      case 2: {  // grazing: along a random triangle's plane, tilted very slightly
        size_t t = size_t(uni(rng) * mesh.triangle_count()) % std::max<size_t>(1, mesh.triangle_count());
        Vec3 a = mesh.vertex(t, 0), b = mesh.vertex(t, 1), c = mesh.vertex(t, 2);
        Vec3 n = cross(b - a, c - a);
        if (!(length(n) > 0)) n = {0, 1, 0};
        n = n / length(n);
        float u = uni(rng), v = uni(rng);
        if (u + v > 1) u = 1 - u, v = 1 - v;
        Vec3 p = a + (b - a) * u + (c - a) * v;
        Vec3 tang = normalize(cross(n, sphere()));
        Vec3 d = tang + n * ((uni(rng) - 0.5f) * 1e-3f);
        push(p - d * (0.5f * diag), d);
        break;
      }
      default: {  // axis-aligned, +0 or -0 in the other components
        int axis = int(uni(rng) * 3) % 3;
        float s = uni(rng) < 0.5f ? -1.0f : 1.0f;
        Vec3 d{uni(rng) < 0.5f ? 0.0f : -0.0f, uni(rng) < 0.5f ? 0.0f : -0.0f, uni(rng) < 0.5f ? 0.0f : -0.0f};
        d[axis] = s;
        Vec3 o = inside();
        o[axis] = s > 0 ? lo[axis] - 0.1f * diag : wb.max[axis] + 0.1f * diag;
        if (i % 8 == 7) {  // origin exactly on a vertex coordinate plane
          size_t t = size_t(uni(rng) * mesh.triangle_count()) % std::max<size_t>(1, mesh.triangle_count());
          Vec3 vtx = mesh.vertex(t, 0);
          for (int k = 0; k < 3; ++k)
            if (k != axis) o[k] = vtx[k];
        }
        push(o, d);
      }
    }
  }
  return rays;
}

std::string cached_mesh(const std::string& file) {
  std::string path = std::string(CLRT_ASSET_DIR) + "/cache/" + file;
  struct stat st;
  if (stat(path.c_str(), &st) != 0) {
    std::string reason = "not fetched";
    std::ifstream skipped(std::string(CLRT_ASSET_DIR) + "/cache/SKIPPED");
    std::string line;
    while (std::getline(skipped, line))
      if (line.rfind(file + ":", 0) == 0) reason = line.substr(file.size() + 1);
    FAIL("mesh " << file << " is missing (" << reason << "); run assets/fetch.sh");
  }
  return path;
}

std::vector<RtRay> mixed_rays(const World& world, size_t count, uint32_t seed) {
  std::vector<RtRay> rays = test_rays(world.scene().meshes[0], world.scene().world_bounds(), count, seed);
  std::vector<RtRay> cam = camera_rays(world.scene(), 320, 180);
  rays.insert(rays.end(), cam.begin(), cam.end());
  return rays;
}

}  // namespace clrt::test
