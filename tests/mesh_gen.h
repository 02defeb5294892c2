#pragma once
/// Meshes generated for tests: closed UV spheres, tori and height-field grids.
#include <cmath>
#include <string>

#include "scene/mesh.h"

namespace clrt::test {

/// Closed UV sphere: poles shared, every edge shared by exactly two triangles.
inline Mesh uv_sphere(Vec3d center, double radius, int segments, int rings, const std::string& name = "sphere") {
  Mesh m;
  m.name = name;
  m.positions.push_back(Vec3(center + Vec3d{0, radius, 0}));
  for (int r = 1; r < rings; ++r) {
    double phi = M_PI * r / rings;
    for (int s = 0; s < segments; ++s) {
      double th = 2 * M_PI * s / segments;
      m.positions.push_back(Vec3(center + Vec3d{std::sin(phi) * std::cos(th), std::cos(phi), std::sin(phi) * std::sin(th)} * radius));
    }
  }
  m.positions.push_back(Vec3(center - Vec3d{0, radius, 0}));
  auto ring = [&](int r, int s) { return uint32_t(1 + (r - 1) * segments + (s % segments)); };
  uint32_t south = uint32_t(m.positions.size() - 1);
  for (int s = 0; s < segments; ++s) m.indices.insert(m.indices.end(), {0u, ring(1, s + 1), ring(1, s)});
  for (int r = 1; r < rings - 1; ++r)
    for (int s = 0; s < segments; ++s) {
      uint32_t a = ring(r, s), b = ring(r, s + 1), c = ring(r + 1, s), d = ring(r + 1, s + 1);
      m.indices.insert(m.indices.end(), {a, b, d, a, d, c});
    }
  for (int s = 0; s < segments; ++s) m.indices.insert(m.indices.end(), {south, ring(rings - 1, s), ring(rings - 1, s + 1)});
  return m;
}

/// Torus around the y axis.
inline Mesh torus(double major, double minor, int nu, int nv) {
  Mesh m;
  m.name = "torus";
  for (int i = 0; i < nu; ++i)
    for (int j = 0; j < nv; ++j) {
      double u = 2 * M_PI * i / nu, v = 2 * M_PI * j / nv;
      m.positions.push_back(Vec3(Vec3d{(major + minor * std::cos(v)) * std::cos(u), minor * std::sin(v),
                                       (major + minor * std::cos(v)) * std::sin(u)}));
    }
  for (int i = 0; i < nu; ++i)
    for (int j = 0; j < nv; ++j) {
      uint32_t a = uint32_t(i * nv + j), b = uint32_t(((i + 1) % nu) * nv + j), c = uint32_t(i * nv + (j + 1) % nv),
               d = uint32_t(((i + 1) % nu) * nv + (j + 1) % nv);
      m.indices.insert(m.indices.end(), {a, b, d, a, d, c});
    }
  return m;
}

/// n x n grid in the xz plane with heights h(x, z).
template <typename H>
Mesh height_grid(int n, H h, const std::string& name = "grid") {
  Mesh m;
  m.name = name;
  for (int z = 0; z <= n; ++z)
    for (int x = 0; x <= n; ++x) m.positions.push_back({float(x) / n, float(h(double(x) / n, double(z) / n)), float(z) / n});
  for (int z = 0; z < n; ++z)
    for (int x = 0; x < n; ++x) {
      uint32_t a = uint32_t(z * (n + 1) + x), b = a + 1, c = a + uint32_t(n + 1), d = c + 1;
      m.indices.insert(m.indices.end(), {a, d, b, a, c, d});
    }
  return m;
}

}  // namespace clrt::test

namespace clrt::test {

/// Triangle fan around the y axis: centre vertex 0 at height `apex`, joined to a ring of
/// `segments` vertices (radius about 1, irregular but increasing angles) in the plane y = 0.
/// Triangle i is (centre, ring i, ring i + 1); every spoke from the centre to a ring vertex
/// is shared by exactly two triangles, the ring edges are the boundary.
inline Mesh fan(int segments, double apex, const std::string& name = "fan") {
  Mesh m;
  m.name = name;
  m.positions.push_back(Vec3(Vec3d{0, apex, 0}));
  for (int i = 0; i < segments; ++i) {
    double th = 2 * M_PI * (i + 0.35 * std::sin(1.7 * i + 0.3)) / segments;
    double r = 1 + 0.2 * std::sin(2.3 * i);
    m.positions.push_back(Vec3(Vec3d{r * std::cos(th), 0, r * std::sin(th)}));
  }
  for (int i = 0; i < segments; ++i)
    m.indices.insert(m.indices.end(), {0u, uint32_t(1 + i), uint32_t(1 + (i + 1) % segments)});
  return m;
}

/// Closed axis-aligned box [lo, hi], each face an n x n grid of quads (two triangles each).
/// Vertices on the box's edges are repeated per face with bit-identical coordinates, so the
/// surface is closed for a watertight triangle test.
inline Mesh box_mesh(Vec3d lo, Vec3d hi, int n, const std::string& name = "box") {
  Mesh m;
  m.name = name;
  auto coord = [&](int axis, int i) { return lo[axis] + (hi[axis] - lo[axis]) * i / n; };
  for (int axis = 0; axis < 3; ++axis)
    for (int side = 0; side < 2; ++side) {
      int u = (axis + 1) % 3, v = (axis + 2) % 3;
      uint32_t base = uint32_t(m.positions.size());
      for (int j = 0; j <= n; ++j)
        for (int i = 0; i <= n; ++i) {
          Vec3d p;
          p[axis] = side ? hi[axis] : lo[axis];
          p[u] = coord(u, i);
          p[v] = coord(v, j);
          m.positions.push_back(Vec3(p));
        }
      for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
          uint32_t a = base + uint32_t(j * (n + 1) + i), b = a + 1, c = a + uint32_t(n + 1), d = c + 1;
          m.indices.insert(m.indices.end(), {a, b, d, a, d, c});
        }
    }
  return m;
}

}  // namespace clrt::test
