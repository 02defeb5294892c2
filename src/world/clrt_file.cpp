#include "clrt_file.h"

#include "scene/json_parse.h"

#include <nlohmann/json.hpp>

#include <cstdio>
#include <cstring>
#include <filesystem>

#include "core/error.h"
#include "core/file_util.h"

namespace clrt {

namespace {

using nlohmann::json;

constexpr char kMagic[8] = {'C', 'L', 'R', 'T', 'S', 'C', 'N', 0};
constexpr uint32_t kFormatVersion = 2;  // 2: wide BVH sections after each BLAS
constexpr uint32_t kByteOrderMark = 0x01020304u;

struct Header {
  char magic[8];
  uint32_t format_version, layout_version, byte_order, node_size, triangle_size, instance_size;
  uint32_t section_count, reserved;
  uint64_t payload_bytes, checksum;
};
static_assert(sizeof(Header) == 56, "header layout");

enum Tag : uint32_t { scene_json = 1, positions, indices, normals, uvs, nodes, triangles, wide_nodes, packets };

uint64_t fnv1a(const char* p, size_t n, uint64_t h = 1469598103934665603ull) {
  for (size_t i = 0; i < n; ++i) h = (h ^ uint8_t(p[i])) * 1099511628211ull;
  return h;
}

json vec(const Vec3d& v) { return json::array({v.x, v.y, v.z}); }
Vec3d vec(const json& j) { return {j.at(0).get<double>(), j.at(1).get<double>(), j.at(2).get<double>()}; }

json scene_to_json(const SceneDesc& s) {
  json j;
  j["path"] = s.path;
  for (size_t m = 0; m < s.meshes.size(); ++m)
    j["meshes"].push_back({{"name", s.meshes[m].name}, {"file", s.meshes[m].file},
                           {"texture", s.meshes[m].diffuse_texture}, {"frames", s.frame_patterns[m]},
                           {"quality", m < s.mesh_quality.size() ? s.mesh_quality[m] : ""}});
  for (const Instance& i : s.instances)
    j["instances"].push_back({{"mesh", i.mesh}, {"matrix", i.world_from_object.m}, {"color", vec(i.color)},
                              {"mirror", i.mirror},
                              {"motion", {{"spin_axis", vec(i.motion.spin_axis)}, {"spin", i.motion.spin_deg_per_s},
                                          {"bounce", vec(i.motion.bounce)}, {"period", i.motion.period},
                                          {"phase", i.motion.phase}}}});
  j["camera"] = {{"eye", vec(s.camera.eye)}, {"target", vec(s.camera.target)}, {"up", vec(s.camera.up)},
                 {"fov_y", s.camera.fov_y}};
  j["lights"] = json::array();
  for (const Light& l : s.lights)
    j["lights"].push_back({{"directional", l.type == Light::Type::directional}, {"position", vec(l.position)},
                           {"direction", vec(l.direction)}, {"intensity", vec(l.intensity)}});
  j["sky"] = {vec(s.sky_top), vec(s.sky_bottom)};
  j["fps"] = s.fps;
  return j;
}

SceneDesc scene_from_json(const json& j) {
  SceneDesc s;
  s.path = j.at("path").get<std::string>();
  for (const json& m : j.at("meshes")) {
    Mesh mesh;
    mesh.name = m.at("name").get<std::string>();
    mesh.file = m.at("file").get<std::string>();
    mesh.diffuse_texture = m.at("texture").get<std::string>();
    s.meshes.push_back(std::move(mesh));
    s.frame_patterns.push_back(m.at("frames").get<std::string>());
    s.mesh_quality.push_back(m.value("quality", std::string()));
  }
  if (j.contains("instances"))
    for (const json& i : j.at("instances")) {
      Instance inst;
      inst.mesh = i.at("mesh").get<uint32_t>();
      inst.world_from_object.m = i.at("matrix").get<std::array<double, 16>>();
      inst.color = vec(i.at("color"));
      inst.mirror = i.at("mirror").get<double>();
      const json& mo = i.at("motion");
      inst.motion.spin_axis = vec(mo.at("spin_axis"));
      inst.motion.spin_deg_per_s = mo.at("spin").get<double>();
      inst.motion.bounce = vec(mo.at("bounce"));
      inst.motion.period = mo.at("period").get<double>();
      inst.motion.phase = mo.at("phase").get<double>();
      s.instances.push_back(inst);
    }
  const json& c = j.at("camera");
  s.camera = {vec(c.at("eye")), vec(c.at("target")), vec(c.at("up")), c.at("fov_y").get<double>()};
  for (const json& l : j.at("lights")) {
    Light light;
    light.type = l.at("directional").get<bool>() ? Light::Type::directional : Light::Type::point;
    light.position = vec(l.at("position"));
    light.direction = vec(l.at("direction"));
    light.intensity = vec(l.at("intensity"));
    s.lights.push_back(light);
  }
  s.sky_top = vec(j.at("sky").at(0));
  s.sky_bottom = vec(j.at("sky").at(1));
  s.fps = j.at("fps").get<double>();
  return s;
}

/// The checks parse_scene makes on the values it reads (scene.h), here on the scene section of
/// a .clrt file, which may have been edited or crafted: every error names the .clrt file.
void check_scene(SceneDesc& s, const std::string& path) {
  if (s.meshes.size() > kMaxMeshes) throw Error(path, "meshes: too many meshes (limit " + std::to_string(kMaxMeshes) + ")");
  if (s.instances.size() > kMaxInstances)
    throw Error(path, "instances: too many instances (limit " + std::to_string(kMaxInstances) + ")");
  if (s.lights.size() > kMaxLights) throw Error(path, "lights: too many lights (limit " + std::to_string(kMaxLights) + ")");
  for (size_t m = 0; m < s.meshes.size(); ++m)
    if (!s.frame_patterns[m].empty())
      check_frame_pattern(s.frame_patterns[m], path + ": meshes[" + std::to_string(m) + "].frames");
  for (size_t m = 0; m < s.mesh_quality.size(); ++m)
    if (!s.mesh_quality[m].empty()) parse_quality(s.mesh_quality[m], path + ": meshes[" + std::to_string(m) + "].quality");
  for (size_t i = 0; i < s.instances.size(); ++i) {
    const Instance& inst = s.instances[i];
    std::string where = "instances[" + std::to_string(i) + "]";
    if (inst.mesh >= s.meshes.size()) throw Error(path, "corrupt file: " + where + " of an unknown mesh");
    check_transform(inst.world_from_object, path + ": " + where + ".matrix");
    check_rgb(inst.color, path, where + ".color");
    check_mirror(inst.mirror, path, where + ".mirror");
    check_motion(inst.motion, path, where + ".motion");
  }
  check_camera(s.camera, path);
  for (size_t i = 0; i < s.lights.size(); ++i) {
    Light& l = s.lights[i];
    check_light(l, path, "lights[" + std::to_string(i) + "]");
    if (l.type == Light::Type::directional) l.direction = normalize(l.direction);
  }
  check_rgb(s.sky_top, path, "sky.top");
  check_rgb(s.sky_bottom, path, "sky.bottom");
  check_fps(s.fps, path);
}

class Writer {
 public:
  template <typename T>
  void section(Tag tag, const std::vector<T>& v) {
    section(tag, v.data(), v.size() * sizeof(T));
  }
  void section(Tag tag, const void* data, size_t bytes) {
    uint32_t head[2] = {tag, 0};
    uint64_t n = bytes;
    out.append(reinterpret_cast<const char*>(head), 8);
    out.append(reinterpret_cast<const char*>(&n), 8);
    out.append(static_cast<const char*>(data), bytes);
    count++;
  }
  std::string out;
  uint32_t count = 0;
};

class Reader {
 public:
  Reader(const std::string& data, size_t offset, const std::string& path) : d_(data), p_(offset), path_(path) {}
  template <typename T>
  std::vector<T> section(Tag tag, const char* what) {
    std::string bytes = raw(tag, what);
    if (bytes.size() % sizeof(T) != 0) throw Error(path_, std::string("corrupt file: section '") + what + "' has a bad size");
    std::vector<T> v(bytes.size() / sizeof(T));
    if (!v.empty()) std::memcpy(v.data(), bytes.data(), bytes.size());
    return v;
  }
  std::string raw(Tag tag, const char* what) {
    if (d_.size() - p_ < 16) throw Error(path_, std::string("truncated file: section '") + what + "' missing");
    uint32_t head[2];
    uint64_t n;
    std::memcpy(head, d_.data() + p_, 8);
    std::memcpy(&n, d_.data() + p_ + 8, 8);
    p_ += 16;
    if (head[0] != tag) throw Error(path_, std::string("corrupt file: expected section '") + what + "'");
    if (n > d_.size() - p_) throw Error(path_, std::string("truncated file: section '") + what + "' cut short");
    std::string s = d_.substr(p_, size_t(n));
    p_ += size_t(n);
    return s;
  }

 private:
  const std::string& d_;
  size_t p_;
  const std::string& path_;
};

}  // namespace

void reseal_clrt(std::string& bytes) {
  if (bytes.size() < sizeof(Header)) return;
  Header h;
  std::memcpy(&h, bytes.data(), sizeof h);
  h.payload_bytes = bytes.size() - sizeof h;
  h.checksum = fnv1a(bytes.data() + sizeof h, bytes.size() - sizeof h);
  std::memcpy(&bytes[0], &h, sizeof h);
}

std::string scene_hash(const SceneDesc& s) {
  json j = scene_to_json(s);
  j.erase("path");
  for (json& m : j["meshes"]) {
    m.erase("file");
    m.erase("quality");  // the tree, not the scene: the same image up to exact ties
    for (const char* key : {"texture", "frames"})
      m[key] = std::filesystem::path(m[key].get<std::string>()).filename().string();
  }
  std::string text = j.dump();
  uint64_t h = fnv1a(text.data(), text.size());
  auto add = [&h](const auto& v) { h = fnv1a(reinterpret_cast<const char*>(v.data()), v.size() * sizeof v[0], h); };
  for (const Mesh& mesh : s.meshes) {
    add(mesh.positions);
    add(mesh.indices);
    add(mesh.corner_normals);
    add(mesh.corner_uvs);
  }
  char hex[17];
  std::snprintf(hex, sizeof hex, "%016llx", (unsigned long long)h);
  return hex;
}

void save_world(const World& world, const std::string& path) {
  const SceneDesc& s = world.scene();
  // The scene section has no place for these yet; refused rather than dropped.
  for (const Instance& i : s.instances)
    if (i.node_chain) throw Error(s.path, "glTF node animation cannot be stored in a .clrt file (yet)");
  for (const Mesh& m : s.meshes)
    if (m.texture_data)
      throw Error(s.path, "texture " + m.diffuse_texture + " is embedded in the file; a .clrt file stores textures by path only");
  Writer w;
  json sj = scene_to_json(s);
  // the quality each BLAS was built at, for rebuilds of deforming meshes and for info
  for (size_t m = 0; m < s.meshes.size(); ++m) sj["meshes"][m]["quality"] = quality_name(world.blases()[m].quality());
  std::string j = sj.dump();
  w.section(scene_json, j.data(), j.size());
  for (size_t m = 0; m < s.meshes.size(); ++m) {
    const Mesh& mesh = s.meshes[m];
    w.section(positions, mesh.positions);
    w.section(indices, mesh.indices);
    w.section(normals, mesh.corner_normals);
    w.section(uvs, mesh.corner_uvs);
    w.section(nodes, world.blases()[m].nodes());
    w.section(triangles, world.blases()[m].triangles());
    w.section(wide_nodes, world.blases()[m].wide().nodes);
    w.section(packets, world.blases()[m].wide().packets);
  }
  Header h{};
  std::memcpy(h.magic, kMagic, 8);
  h.format_version = kFormatVersion;
  h.layout_version = kLayoutVersion;
  h.byte_order = kByteOrderMark;
  h.node_size = sizeof(RtNode);
  h.triangle_size = sizeof(RtTriangle);
  h.instance_size = sizeof(RtInstance);
  h.section_count = w.count;
  h.payload_bytes = w.out.size();
  h.checksum = fnv1a(w.out.data(), w.out.size());
  std::string file(reinterpret_cast<const char*>(&h), sizeof h);
  file += w.out;
  write_file_atomic(path, file);
}

std::unique_ptr<World> load_world(const std::string& path, const WorldOptions& options) {
  std::string data = read_file(path);
  Header h;
  if (data.size() < sizeof h) throw Error(path, "not a .clrt file (too short for the header)");
  std::memcpy(&h, data.data(), sizeof h);
  if (std::memcmp(h.magic, kMagic, 8) != 0) throw Error(path, "not a .clrt file (bad magic)");
  if (h.byte_order != kByteOrderMark) throw Error(path, "written on a machine of the other byte order");
  if (h.format_version != kFormatVersion)
    throw Error(path, "format version " + std::to_string(h.format_version) + ", this clrt reads " +
                          std::to_string(kFormatVersion) + "; rebuild it with clrt build");
  if (h.layout_version != kLayoutVersion || h.node_size != sizeof(RtNode) || h.triangle_size != sizeof(RtTriangle) ||
      h.instance_size != sizeof(RtInstance))
    throw Error(path, "layout version " + std::to_string(h.layout_version) + " differs from this clrt's " +
                          std::to_string(kLayoutVersion) + "; rebuild it with clrt build");
  if (h.payload_bytes != data.size() - sizeof h)
    throw Error(path, "truncated or padded file (" + std::to_string(data.size() - sizeof h) + " payload bytes, header says " +
                          std::to_string(h.payload_bytes) + ")");
  if (fnv1a(data.data() + sizeof h, data.size() - sizeof h) != h.checksum) throw Error(path, "corrupt file (checksum mismatch)");
  Reader r(data, sizeof h, path);
  SceneDesc scene;
  try {
    scene = scene_from_json(parse_json(r.raw(scene_json, "scene"), path));
  } catch (const json::exception& e) {
    throw Error(path, std::string("corrupt scene section: ") + e.what());
  }
  // From here on the scene is this file's: errors at load and later (per-frame transforms)
  // name it, not the scene or mesh file it was built from.
  scene.path = path;
  check_scene(scene, path);
  std::vector<Blas> blases;
  for (size_t m = 0; m < scene.meshes.size(); ++m) {
    Mesh& mesh = scene.meshes[m];
    mesh.positions = r.section<Vec3>(positions, "positions");
    mesh.indices = r.section<uint32_t>(indices, "indices");
    mesh.corner_normals = r.section<Vec3>(normals, "normals");
    mesh.corner_uvs = r.section<float>(uvs, "uvs");
    for (uint32_t i : mesh.indices)
      if (i >= mesh.positions.size()) throw Error(path, "corrupt file: mesh index out of range");
    if (mesh.indices.size() % 3 || (!mesh.corner_normals.empty() && mesh.corner_normals.size() != mesh.indices.size()) ||
        (!mesh.corner_uvs.empty() && mesh.corner_uvs.size() != 2 * mesh.indices.size()))
      throw Error(path, "corrupt file: mesh arrays of inconsistent sizes");
    auto n = r.section<RtNode>(nodes, "BLAS nodes");
    auto t = r.section<RtTriangle>(triangles, "BLAS triangles");
    WideTree wide;
    wide.nodes = r.section<RtWideNode>(wide_nodes, "wide BVH nodes");
    wide.packets = r.section<RtTriPacket>(packets, "triangle packets");
    const BuildQuality q = scene.mesh_quality[m].empty() ? BuildQuality::medium : parse_quality(scene.mesh_quality[m], path);
    blases.push_back(Blas::from_arrays(std::move(n), std::move(t), std::move(wide), mesh.triangle_count(), path, q));
  }
  return std::make_unique<World>(std::move(scene), std::move(blases), options);
}

}  // namespace clrt
