#pragma once
/// Triangle meshes as loaded from OBJ files.
#include <cstdint>
#include <string>
#include <vector>

#include "core/aabb.h"
#include "core/vec.h"

namespace clrt {

/// An indexed triangle mesh in object space. Triangle i has corners indices[3i..3i+2]; its
/// index i (OBJ face order after triangulation) is the prim_id the tracers report.
struct Mesh {
  std::string name;
  std::string file;                 ///< path it was loaded from ("" for generated meshes)
  std::vector<Vec3> positions;      ///< vertex positions
  std::vector<uint32_t> indices;    ///< 3 per triangle, into positions
  std::vector<Vec3> corner_normals; ///< 3 per triangle when the OBJ has normals, else empty
  std::vector<float> corner_uvs;    ///< 6 per triangle when the OBJ has texcoords, else empty
  std::string diffuse_texture;      ///< map_Kd of the first material, resolved path, or ""

  size_t triangle_count() const { return indices.size() / 3; }
  Vec3 vertex(size_t tri, int corner) const { return positions[indices[3 * tri + corner]]; }
  Aabb bounds() const;
};

/// Loads an OBJ file (triangulated). Throws Error naming the file (and line, for bad
/// vertices) on unreadable files, syntax errors, out-of-range indices and non-finite values.
Mesh load_obj(const std::string& path, const std::string& name);

/// Writes a mesh as OBJ (positions and faces); used by tests and generated assets.
void save_obj(const Mesh& mesh, const std::string& path);

}  // namespace clrt
