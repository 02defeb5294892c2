#include "shade_buffers.h"

#include <map>
#include <string>

#include "core/error.h"
#include "core/file_util.h"

namespace clrt {

std::vector<std::string> ShadeBuffers::defines() const {
  std::vector<std::string> d;
  if (normals) d.push_back("RT_NORMALS");
  if (textures) d.push_back("RT_TEXTURES");
  if (mirror) d.push_back("RT_MIRROR");
  return d;
}

std::string ShadeBuffers::describe() const {
  std::string s;
  s += normals ? "vertex normals" : "geometric normals (no mesh has normals)";
  s += textures ? ", textures" : ", no texture code (no textures)";
  s += mirror ? ", mirror reflection" : ", no reflection code (no mirrors)";
  return s;
}

void update_shading(const World& world, ShadeBuffers& sb) {
  const SceneDesc& scene = world.scene();
  sb.mirror = false;
  for (const Instance& i : scene.instances) sb.mirror = sb.mirror || i.mirror > 0;
  sb.lights.clear();
  for (const Light& l : scene.lights) {
    RtLight r{};
    Vec3d p = l.type == Light::Type::point ? l.position : l.direction;
    r.x = float(p.x), r.y = float(p.y), r.z = float(p.z);
    r.type = l.type == Light::Type::point ? 0u : 1u;
    r.r = float(l.intensity.x), r.g = float(l.intensity.y), r.b = float(l.intensity.z);
    sb.lights.push_back(r);
  }
}

ShadeBuffers shade_features(const World& world) {
  ShadeBuffers sb;
  for (const Mesh& m : world.scene().meshes) {
    sb.normals = sb.normals || !m.corner_normals.empty();
    sb.textures = sb.textures || (!m.diffuse_texture.empty() && !m.corner_uvs.empty());
  }
  update_shading(world, sb);
  return sb;
}

ShadeBuffers make_shade_buffers(const World& world) {
  ShadeBuffers sb = shade_features(world);
  const SceneDesc& scene = world.scene();
  if (sb.normals || sb.textures) {
    const SceneBuffers& bufs = world.buffers();
    sb.attribs.assign(bufs.tris.size(), RtTriAttrib{});
    // The flattened triangles, mesh after mesh (a held BLAS has no array of its own to read).
    size_t slot = 0;
    for (size_t mi = 0; mi < scene.meshes.size(); ++mi) {
      const Mesh& m = scene.meshes[mi];
      for (size_t end = slot + world.blas(mi).sizes().tris; slot < end;) {
        const RtTriangle& t = bufs.tris[slot];
        RtTriAttrib& a = sb.attribs[slot++];
        size_t k = 3 * size_t(t.prim_id);
        if (!m.corner_normals.empty()) {
          a.n0_x = m.corner_normals[k].x, a.n0_y = m.corner_normals[k].y, a.n0_z = m.corner_normals[k].z;
          a.n1_x = m.corner_normals[k + 1].x, a.n1_y = m.corner_normals[k + 1].y, a.n1_z = m.corner_normals[k + 1].z;
          a.n2_x = m.corner_normals[k + 2].x, a.n2_y = m.corner_normals[k + 2].y, a.n2_z = m.corner_normals[k + 2].z;
        }
        if (!m.corner_uvs.empty()) {
          a.uv0_u = m.corner_uvs[2 * k], a.uv0_v = m.corner_uvs[2 * k + 1];
          a.uv1_u = m.corner_uvs[2 * k + 2], a.uv1_v = m.corner_uvs[2 * k + 3];
          a.uv2_u = m.corner_uvs[2 * k + 4], a.uv2_v = m.corner_uvs[2 * k + 5];
        }
      }
    }
  }
  update_shade_buffers(world, sb);
  return sb;
}

void update_shade_buffers(const World& world, ShadeBuffers& sb) {
  const SceneDesc& scene = world.scene();
  const SceneBuffers& bufs = world.buffers();
  size_t slots = bufs.instances.size();
  sb.materials.assign(slots, RtMaterial{});
  sb.world_from_object.assign(12 * slots, 0.0f);
  for (size_t s = 0; s < slots; ++s) {
    uint32_t id = bufs.instances[s].instance_id;
    const Instance& inst = scene.instances[id];
    RtMaterial& m = sb.materials[s];
    m.r = float(inst.color.x), m.g = float(inst.color.y), m.b = float(inst.color.z);
    m.mirror = float(inst.mirror);
    m.texture = RT_INVALID;
    auto t = world.textures().of_mesh.find(inst.mesh);
    if (t != world.textures().of_mesh.end()) m.texture = t->second[0], m.tex_width = t->second[1], m.tex_height = t->second[2];
    m.flags = scene.meshes[inst.mesh].corner_normals.empty() ? 0u : RT_MATERIAL_NORMALS;
    const Mat4& w = world.world_from_object(id);
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) sb.world_from_object[12 * s + 4 * r + c] = float(w(r, c));
  }
}

}  // namespace clrt
