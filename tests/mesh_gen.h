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
