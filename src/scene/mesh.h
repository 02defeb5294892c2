#pragma once
/// Triangle meshes as loaded from OBJ files (or glTF primitives, gltf.h).
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/aabb.h"
#include "core/vec.h"

namespace clrt {

/// An indexed triangle mesh in object space. Triangle i has corners indices[3i..3i+2]; its
/// index i (OBJ face order after triangulation) is the prim_id the tracers report.
struct Mesh {
  std::string name;
  std::string file;                  ///< path it was loaded from ("" for generated meshes)
  std::vector<Vec3> positions;       ///< vertex positions
  std::vector<uint32_t> indices;     ///< 3 per triangle, into positions
  std::vector<Vec3> corner_normals;  ///< 3 per triangle when the OBJ has normals, else empty
  std::vector<float> corner_uvs;     ///< 6 per triangle when the OBJ has texcoords, else empty
  std::string diffuse_texture;       ///< map_Kd of the first material, resolved path, or ""
  /// Encoded image bytes of a texture embedded in the scene file (glTF), or null; diffuse_texture
  /// then names it ("scene.glb#images[0]") instead of being a path.
  std::shared_ptr<const std::string> texture_data;

  size_t triangle_count() const { return indices.size() / 3; }
  Vec3 vertex(size_t tri, int corner) const { return positions[indices[3 * tri + corner]]; }
  Aabb bounds() const;
};

/// Loads an OBJ file (triangulated). Throws Error naming the file, and the line where there is
/// one, on: unreadable or binary files, UTF-16/32 text; vertices with fewer than three decimal
/// coordinates or non-finite ones (also in float); faces of fewer than 3 or more than 4096
/// corners; indices that are 0, malformed, or out of range (negative indices count back from
/// the last element defined so far, as OBJ says; forward references are out of range); files
/// without faces (only points or lines); a material texture that cannot be read. A missing
/// mtllib file is accepted: materials only supply that texture, and a default one is used.
Mesh load_obj(const std::string& path, const std::string& name);

/// Writes a mesh as OBJ (positions and faces); used by tests and generated assets.
void save_obj(const Mesh& mesh, const std::string& path);

}  // namespace clrt
