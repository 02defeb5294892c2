#include "mesh.h"

#include <tiny_obj_loader.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include "core/error.h"
#include "core/file_util.h"

namespace clrt {

Aabb Mesh::bounds() const {
  Aabb b;
  for (uint32_t i : indices) b.grow(positions[i]);
  return b;
}

namespace {

/// 1-based line number of the n-th (0-based) line starting with the given OBJ keyword.
size_t line_of_nth(const std::string& path, const std::string& keyword, size_t n) {
  std::ifstream in(path);
  std::string line;
  size_t line_no = 0, seen = 0;
  while (std::getline(in, line)) {
    ++line_no;
    size_t p = line.find_first_not_of(" \t");
    if (p != std::string::npos && line.compare(p, keyword.size() + 1, keyword + " ") == 0) {
      if (seen++ == n) return line_no;
    }
  }
  return 0;
}

}  // namespace

Mesh load_obj(const std::string& path, const std::string& name) {
  check_readable(path);
  tinyobj::ObjReaderConfig config;
  config.triangulate = true;
  config.vertex_color = false;
  tinyobj::ObjReader reader;
  if (!reader.ParseFromFile(path, config)) {
    std::string e = reader.Error();
    while (!e.empty() && (e.back() == '\n' || e.back() == '\r')) e.pop_back();
    for (char& c : e)
      if (c == '\n') c = ' ';
    throw Error(path, e.empty() ? "cannot parse OBJ" : e);
  }
  const tinyobj::attrib_t& attrib = reader.GetAttrib();
  Mesh mesh;
  mesh.name = name;
  mesh.file = path;
  size_t vertex_count = attrib.vertices.size() / 3;
  mesh.positions.resize(vertex_count);
  for (size_t i = 0; i < vertex_count; ++i) {
    Vec3 p{attrib.vertices[3 * i], attrib.vertices[3 * i + 1], attrib.vertices[3 * i + 2]};
    if (!finite(p))
      throw Error(path + ":" + std::to_string(line_of_nth(path, "v", i)),
                  "vertex " + std::to_string(i + 1) + " of mesh '" + name + "' is not finite");
    mesh.positions[i] = p;
  }
  size_t normal_count = attrib.normals.size() / 3, uv_count = attrib.texcoords.size() / 2;
  bool all_normals = true, all_uvs = true;
  size_t face_no = 0;
  for (const tinyobj::shape_t& shape : reader.GetShapes()) {
    const tinyobj::mesh_t& m = shape.mesh;
    for (size_t f = 0; f < m.num_face_vertices.size(); ++f, ++face_no) {
      if (m.num_face_vertices[f] != 3)
        throw Error(path + ":" + std::to_string(line_of_nth(path, "f", face_no)),
                    "face is not a triangle after triangulation");
      for (int k = 0; k < 3; ++k) {
        const tinyobj::index_t& idx = m.indices[3 * f + k];
        if (idx.vertex_index < 0 || size_t(idx.vertex_index) >= vertex_count)
          throw Error(path + ":" + std::to_string(line_of_nth(path, "f", face_no)),
                      "face refers to vertex " + std::to_string(idx.vertex_index + 1) +
                          ", but the file has " + std::to_string(vertex_count));
        if (idx.normal_index < 0 || size_t(idx.normal_index) >= normal_count) all_normals = false;
        if (idx.texcoord_index < 0 || size_t(idx.texcoord_index) >= uv_count) all_uvs = false;
      }
    }
  }
  for (const tinyobj::shape_t& shape : reader.GetShapes()) {
    const tinyobj::mesh_t& m = shape.mesh;
    for (size_t c = 0; c < m.indices.size(); ++c) {
      const tinyobj::index_t& idx = m.indices[c];
      mesh.indices.push_back(uint32_t(idx.vertex_index));
      if (all_normals) {
        Vec3 n{attrib.normals[3 * idx.normal_index], attrib.normals[3 * idx.normal_index + 1],
               attrib.normals[3 * idx.normal_index + 2]};
        mesh.corner_normals.push_back(finite(n) ? n : Vec3{0, 0, 0});
      }
      if (all_uvs) {
        mesh.corner_uvs.push_back(attrib.texcoords[2 * idx.texcoord_index]);
        mesh.corner_uvs.push_back(attrib.texcoords[2 * idx.texcoord_index + 1]);
      }
    }
  }
  if (mesh.indices.empty()) mesh.corner_normals.clear(), mesh.corner_uvs.clear();
  for (const tinyobj::material_t& mat : reader.GetMaterials()) {
    if (!mat.diffuse_texname.empty()) {
      mesh.diffuse_texture = join_path(parent_dir(path), mat.diffuse_texname);
      check_readable(mesh.diffuse_texture);
      break;
    }
  }
  return mesh;
}

void save_obj(const Mesh& mesh, const std::string& path) {
  std::ostringstream out;
  out.precision(9);
  for (const Vec3& p : mesh.positions) out << "v " << p.x << ' ' << p.y << ' ' << p.z << '\n';
  for (size_t t = 0; t < mesh.triangle_count(); ++t)
    out << "f " << mesh.indices[3 * t] + 1 << ' ' << mesh.indices[3 * t + 1] + 1 << ' '
        << mesh.indices[3 * t + 2] + 1 << '\n';
  write_file_atomic(path, out.str());
}

}  // namespace clrt
