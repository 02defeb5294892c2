#pragma once
/// Test oracle, independent of the code under test: every triangle of every instance is
/// transformed to world space in double precision (with the scene's double matrices) and
/// intersected by brute force (Moeller-Trumbore in double), with only a conservative
/// double-precision box per run of 64 consecutive triangles to keep it affordable.
#include <random>
#include <string>
#include <vector>

#include "random.h"
#include "world/world.h"

namespace clrt::test {

struct OracleHit {
  bool hit = false;
  double t = INFINITY, u = 0, v = 0;
  uint32_t instance = RT_INVALID, prim = RT_INVALID;
};

class Oracle {
 public:
  /// World-space copy of the scene with the given instance transforms (world_from_object).
  Oracle(const SceneDesc& scene, const std::vector<Mat4>& world_from_object);
  explicit Oracle(const World& world);
  OracleHit closest(const RtRay& ray) const;
  /// Every triangle the ray meets with tmin < t < tmax, ordered by t (then instance, then
  /// triangle), seen by a ray of `ray_mask` (instance_masks by instance id; empty: all ones).
  std::vector<OracleHit> all(const RtRay& ray, const std::vector<uint32_t>& instance_masks = {},
                             uint32_t ray_mask = ~0u) const;
  /// The generalised winding number about p of each instance's triangles (the sum of their
  /// signed solid angles over 4 pi, Van Oosterom and Strackee's formula, in double), by
  /// instance id: about +-1 inside a closed mesh (-1 when mirrored), 0 outside.
  std::vector<double> winding_numbers(const Vec3d& p) const;
  /// t where the ray meets triangle (instance, prim) when the point where it meets the
  /// triangle's plane lies within `slack` world units outside the triangle (slack < 0: that
  /// far inside), else NaN.
  double hit_with_slack(const RtRay& ray, uint32_t instance, uint32_t prim, double slack) const;
  /// True when the ray lies in the plane of the triangle (its direction and its origin's
  /// offset from a vertex both orthogonal to the normal, to 1e-12 relative, in double): the
  /// documented answer for such a ray is that it never hits that triangle.
  bool in_plane(const RtRay& r, uint32_t instance, uint32_t prim) const;
  /// How precisely a float tracer can place this ray's hit on triangle (instance, prim): 16
  /// float ulps of the largest coordinate involved (origin, hit point, scene extent), divided
  /// by the cosine between ray and triangle normal (the problem's condition: a grazing ray
  /// moves its hit far along the surface for a tiny change in the data) and multiplied by the
  /// instance transform's shape condition (its condition for moving the ray). World units.
  double position_tolerance(const RtRay& ray, double t, uint32_t instance, uint32_t prim) const;
  const Aabb& bounds() const { return bounds_; }

 private:
  struct Tri {
    Vec3d a, b, c;
    uint32_t instance, prim;
  };
  struct Chunk {
    Vec3d min, max;
    uint32_t first, count;
  };
  std::vector<Tri> tris_;
  std::vector<Chunk> chunks_, groups_;  // runs of 64 triangles, runs of 64 chunks
  std::vector<size_t> first_tri_of_instance_;
  std::vector<size_t> index_of_;
  std::vector<double> shape_of_instance_;  ///< shape condition / 3 (its bound for rotations)  ///< position in tris_ of (first_tri_of_instance + prim)
  std::vector<uint32_t> mesh_of_instance_;
  Aabb bounds_;
  double extent_ = 0;
  const Tri* find(uint32_t instance, uint32_t prim) const;
};

/// Result of comparing a tracer's closest hits with the oracle.
struct Comparison {
  size_t rays = 0, hits = 0, hit_miss_differs = 0, prim_differs = 0, ties = 0, t_outside = 0;
  size_t in_plane_hits = 0;  ///< tracer hits on a triangle whose plane the ray lies in
  double max_rel_t_error = 0;
  /// Largest |t - t_oracle| as a fraction of the tolerance it was held to (same triangle):
  /// how much of the tolerance the tracer uses.
  double max_tolerance_used = 0;
  std::string first_failure;
  bool ok() const { return hit_miss_differs == 0 && prim_differs == 0 && t_outside == 0 && in_plane_hits == 0; }
  std::string summary() const;
};

/// Compares hits ray by ray. A tie (not counted as a failure) is a difference that lies
/// within position_tolerance of a triangle edge, or two triangles at the same t within it.
Comparison compare_with_oracle(const Oracle& oracle, const std::vector<RtRay>& rays,
                               const std::vector<RtHit>& hits);
/// The oracle's closest hit of every ray (in parallel), for comparing several tracers' answers
/// on the same rays without tracing them again.
std::vector<OracleHit> oracle_hits(const Oracle& oracle, const std::vector<RtRay>& rays);
/// The same comparison against the oracle hits of oracle_hits(oracle, rays).
Comparison compare_with_oracle(const Oracle& oracle, const std::vector<RtRay>& rays,
                               const std::vector<RtHit>& hits, const std::vector<OracleHit>& refs);

/// The ray mix of the foundation tests: random, from inside the bounds, grazing, and
/// axis-aligned with +0 and -0 components; seeded.
std::vector<RtRay> test_rays(const Mesh& mesh, const Aabb& world_bounds, size_t count, uint32_t seed);
/// How many of a suite's `count` random rays to trace: all, or in the sanitizer pass
/// (CLRT_TEST_RAY_SCALE, 0.25) that fraction of them but at least 4,000: memory and
/// undefined-behaviour checks need the code paths, not every ray. The rays are a prefix of
/// the full set.
size_t scaled_ray_count(size_t count);

/// test_rays of the world's first mesh over the world's bounds, then the scene camera's rays at
/// 320x180: the mix the layout and device comparisons trace.
std::vector<RtRay> mixed_rays(const World& world, size_t count, uint32_t seed);

/// Path of a fetched mesh under assets/cache; fails the test naming the mesh (and the reason
/// fetch.sh gave) when it is missing.
std::string cached_mesh(const std::string& file);

}  // namespace clrt::test
