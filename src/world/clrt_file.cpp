#include "clrt_file.h"

#include "scene/json_parse.h"

#include <fcntl.h>
#include <nlohmann/json.hpp>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>
#include <xxhash.h>

#include <cstdio>
#include <cstring>
#include <filesystem>
#include <functional>
#include <future>
#include <memory>
#include <type_traits>

#include "core/big_array.h"
#include "core/error.h"
#include "core/file_util.h"

namespace clrt {

namespace {

using nlohmann::json;

constexpr char kMagic[8] = {'C', 'L', 'R', 'T', 'S', 'C', 'N', 0};
// 2: wide BVH sections after each BLAS; 3: XXH3-64 checksum; 4: instances as binary records
constexpr uint32_t kFormatVersion = 4;
constexpr uint32_t kByteOrderMark = 0x01020304u;

struct Header {
  char magic[8];
  uint32_t format_version, layout_version, byte_order, node_size, triangle_size, instance_size;
  uint32_t section_count, reserved;
  uint64_t payload_bytes, checksum;
};
static_assert(sizeof(Header) == 56, "header layout");

enum Tag : uint32_t { scene_json = 1, positions, indices, normals, uvs, nodes, triangles, wide_nodes, packets, instances };

/// One instance as the instances section stores it (format 4): what the scene JSON's
/// instance objects held, 240 bytes in place of about 400 of JSON and its parse. Little-endian.
struct InstanceRecord {
  double matrix[16];  // world_from_object, row-major
  double color[3];
  double mirror;
  double spin_axis[3];
  double spin_deg_per_s;
  double bounce[3];
  double period, phase;
  uint32_t mesh, mask;
};
static_assert(sizeof(InstanceRecord) == 240 && std::is_trivially_copyable<InstanceRecord>::value, "instance record layout");

InstanceRecord instance_record(const Instance& i) {
  InstanceRecord r{};
  std::copy(i.world_from_object.m.begin(), i.world_from_object.m.end(), r.matrix);
  r.color[0] = i.color.x, r.color[1] = i.color.y, r.color[2] = i.color.z;
  r.mirror = i.mirror;
  r.spin_axis[0] = i.motion.spin_axis.x, r.spin_axis[1] = i.motion.spin_axis.y, r.spin_axis[2] = i.motion.spin_axis.z;
  r.spin_deg_per_s = i.motion.spin_deg_per_s;
  r.bounce[0] = i.motion.bounce.x, r.bounce[1] = i.motion.bounce.y, r.bounce[2] = i.motion.bounce.z;
  r.period = i.motion.period, r.phase = i.motion.phase;
  r.mesh = i.mesh, r.mask = i.mask;
  return r;
}

Instance instance_of(const InstanceRecord& r) {
  Instance i;
  std::copy(r.matrix, r.matrix + 16, i.world_from_object.m.begin());
  i.color = {r.color[0], r.color[1], r.color[2]};
  i.mirror = r.mirror;
  i.motion.spin_axis = {r.spin_axis[0], r.spin_axis[1], r.spin_axis[2]};
  i.motion.spin_deg_per_s = r.spin_deg_per_s;
  i.motion.bounce = {r.bounce[0], r.bounce[1], r.bounce[2]};
  i.motion.period = r.period, i.motion.phase = r.phase;
  i.mesh = r.mesh, i.mask = r.mask;
  return i;
}

/// The payload checksum: XXH3-64 (xxHash), at memory speed.
uint64_t checksum(const char* p, size_t n) { return XXH3_64bits(p, n); }

/// A file's bytes: mapped read-only when it is a regular file (the page cache's pages, no
/// copy), else (a pipe) read whole.
class FileBytes {
 public:
  explicit FileBytes(const std::string& path) {
    check_readable(path);
    const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);
    struct stat st {};
    if (fd >= 0 && ::fstat(fd, &st) == 0 && S_ISREG(st.st_mode) && st.st_size > 0) {
      void* m = ::mmap(nullptr, size_t(st.st_size), PROT_READ, MAP_PRIVATE | MAP_POPULATE, fd, 0);
      if (m != MAP_FAILED) map_ = m, size_ = size_t(st.st_size);
    }
    if (fd >= 0) ::close(fd);
    if (!map_) copy_ = read_file(path);  // a pipe, or an empty or unmappable file: read_file says why
  }
  ~FileBytes() {
    if (map_) ::munmap(map_, size_);
  }
  FileBytes(const FileBytes&) = delete;
  FileBytes& operator=(const FileBytes&) = delete;
  const char* data() const { return map_ ? static_cast<const char*>(map_) : copy_.data(); }
  size_t size() const { return map_ ? size_ : copy_.size(); }

 private:
  void* map_ = nullptr;
  size_t size_ = 0;
  std::string copy_;
};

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
  for (size_t i = 0; i < s.instances.size(); ++i)  // only where set: other scenes keep their hashes
    if (s.instances[i].mask != ~0u) j["instances"][i]["mask"] = s.instances[i].mask;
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
  if (j.contains("instances")) throw json::other_error::create(501, "instances belong in the instances section", &j);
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

/// Reads the sections in order from the file's bytes, each copied once, into its array (no
/// zero-fill first; huge pages where the kernel offers them: core/big_array.h).
class Reader {
 public:
  Reader(const char* data, size_t size, size_t offset, const std::string& path)
      : d_(data), size_(size), p_(offset), path_(path) {}
  template <typename T, typename A = std::allocator<T>>
  std::vector<T, A> section(Tag tag, const char* what) {
    auto [bytes, n] = records<T>(tag, what);
    return records_from_bytes<T, A>(bytes, n);
  }
  /// A section of T records in place: its bytes and the number of records.
  template <typename T>
  std::pair<const char*, size_t> records(Tag tag, const char* what) {
    auto [bytes, n] = raw(tag, what);
    if (n % sizeof(T) != 0) throw Error(path_, std::string("corrupt file: section '") + what + "' has a bad size");
    return {bytes, n / sizeof(T)};
  }
  std::pair<const char*, size_t> raw(Tag tag, const char* what) {
    if (size_ - p_ < 16) throw Error(path_, std::string("truncated file: section '") + what + "' missing");
    uint32_t head[2];
    uint64_t n;
    std::memcpy(head, d_ + p_, 8);
    std::memcpy(&n, d_ + p_ + 8, 8);
    p_ += 16;
    if (head[0] != tag) throw Error(path_, std::string("corrupt file: expected section '") + what + "'");
    if (n > size_ - p_) throw Error(path_, std::string("truncated file: section '") + what + "' cut short");
    const char* at = d_ + p_;
    p_ += size_t(n);
    return {at, size_t(n)};
  }

 private:
  const char* d_;
  size_t size_, p_;
  const std::string& path_;
};

}  // namespace

void reseal_clrt(std::string& bytes) {
  if (bytes.size() < sizeof(Header)) return;
  Header h;
  std::memcpy(&h, bytes.data(), sizeof h);
  h.payload_bytes = bytes.size() - sizeof h;
  h.checksum = checksum(bytes.data() + sizeof h, bytes.size() - sizeof h);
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
  uint64_t h = XXH3_64bits(text.data(), text.size());
  auto add = [&h](const auto& v) { h = XXH3_64bits_withSeed(v.data(), v.size() * sizeof v[0], h); };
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
  json sj = scene_to_json(s);
  sj.erase("instances");  // the instances section holds them
  // the quality each BLAS was built at, for rebuilds of deforming meshes and for info
  for (size_t m = 0; m < s.meshes.size(); ++m) sj["meshes"][m]["quality"] = quality_name(world.blas(m).quality());
  const std::string j = sj.dump();
  std::vector<InstanceRecord> records;
  records.reserve(s.instances.size());
  for (const Instance& i : s.instances) records.push_back(instance_record(i));
  // Each section (16 bytes of tag and size, then its bytes) goes to the file from where it
  // lies, into the checksum as it goes; the header follows with the count, size and checksum.
  // Assembling the 184 MB of the 871k dragon first cost 9-271 ms of fresh memory and a copy.
  std::unique_ptr<XXH3_state_t, XXH_errorcode (*)(XXH3_state_t*)> hash(XXH3_createState(), XXH3_freeState);
  if (!hash || XXH3_64bits_reset(hash.get()) != XXH_OK) throw Error(path, "cannot write: out of memory");
  uint32_t count = 0;
  uint64_t payload = 0;
  write_file_atomic_pieces(
      path, sizeof(Header),
      [&](const std::function<void(const void*, size_t)>& put) {
        auto section = [&](Tag tag, const void* data, size_t bytes) {
          uint32_t head[2] = {tag, 0};
          uint64_t n = bytes;
          char prefix[16];
          std::memcpy(prefix, head, 8);
          std::memcpy(prefix + 8, &n, 8);
          put(prefix, 16);
          put(data, bytes);
          XXH3_64bits_update(hash.get(), prefix, 16);
          XXH3_64bits_update(hash.get(), data, bytes);
          count++, payload += 16 + bytes;
        };
        auto array = [&](Tag tag, const auto& v) { section(tag, v.data(), v.size() * sizeof v[0]); };
        section(scene_json, j.data(), j.size());
        array(instances, records);
        for (size_t m = 0; m < s.meshes.size(); ++m) {
          const Mesh& mesh = s.meshes[m];
          const Blas& b = world.blases()[m];
          array(positions, mesh.positions), array(indices, mesh.indices), array(normals, mesh.corner_normals);
          array(uvs, mesh.corner_uvs), array(nodes, b.nodes()), array(triangles, b.triangles());
          array(wide_nodes, b.wide().nodes), array(packets, b.wide().packets);
        }
      },
      [&] {
        Header h{};
        std::memcpy(h.magic, kMagic, 8);
        h.format_version = kFormatVersion;
        h.layout_version = kLayoutVersion;
        h.byte_order = kByteOrderMark;
        h.node_size = sizeof(RtNode);
        h.triangle_size = sizeof(RtTriangle);
        h.instance_size = sizeof(RtInstance);
        h.section_count = count;
        h.payload_bytes = payload;
        h.checksum = XXH3_64bits_digest(hash.get());
        return std::string(reinterpret_cast<const char*>(&h), sizeof h);
      });
}

namespace {

/// A file's scene and its BLASes, each array copied once from the file and validated: into
/// the BLAS's own arrays for one mesh, into `flat` (back to back, the BLASes held) for several.
struct Sections {
  SceneDesc scene;
  std::vector<Blas> blases;
  FlatBlasArrays flat;
};


/// The sections after the header (at offset).
Sections read_sections(const char* data, size_t size, size_t offset, const std::string& path) {
  Reader r(data, size, offset, path);
  SceneDesc scene;
  try {
    const auto [text, length] = r.raw(scene_json, "scene");
    scene = scene_from_json(parse_json(std::string(text, length), path));
  } catch (const json::exception& e) {
    throw Error(path, std::string("corrupt scene section: ") + e.what());
  }
  // The records are read in place into the instances (no copy of the section first).
  const auto [records, count] = r.records<InstanceRecord>(instances, "instances");
  if (count > kMaxInstances)
    throw Error(path, "instances: too many instances (limit " + std::to_string(kMaxInstances) + ")");
  reserve_to_fill(scene.instances, count);
  const UnalignedRecords<InstanceRecord> first(records);
  for (size_t i = 0; i < count; ++i) scene.instances.push_back(instance_of(first[std::ptrdiff_t(i)]));
  // From here on the scene is this file's: errors at load and later (per-frame transforms)
  // name it, not the scene or mesh file it was built from.
  scene.path = path;
  check_scene(scene, path);
  // Each mesh's four BVH sections, in place in the file, until they are copied out.
  struct Bvh {
    std::pair<const char*, size_t> nodes, tris, wide_nodes, packets;
  };
  std::vector<Bvh> bvh(scene.meshes.size());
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
    bvh[m].nodes = r.records<RtNode>(nodes, "BLAS nodes");
    bvh[m].tris = r.records<RtTriangle>(triangles, "BLAS triangles");
    bvh[m].wide_nodes = r.records<RtWideNode>(wide_nodes, "wide BVH nodes");
    bvh[m].packets = r.records<RtTriPacket>(packets, "triangle packets");
  }
  Sections out;
  auto quality = [&](size_t m) {
    return scene.mesh_quality[m].empty() ? BuildQuality::medium : parse_quality(scene.mesh_quality[m], path);
  };
  if (scene.meshes.size() == 1) {  // one mesh: the BLAS's own arrays are the world's flattened ones
    const Bvh& b = bvh[0];
    WideTree wide;
    wide.nodes = records_from_bytes<RtWideNode, BigVector<RtWideNode>::allocator_type>(b.wide_nodes.first, b.wide_nodes.second);
    wide.packets = records_from_bytes<RtTriPacket, BigVector<RtTriPacket>::allocator_type>(b.packets.first, b.packets.second);
    out.blases.push_back(Blas::from_arrays(records_from_bytes<RtNode, BigVector<RtNode>::allocator_type>(b.nodes.first, b.nodes.second),
                                           records_from_bytes<RtTriangle, BigVector<RtTriangle>::allocator_type>(b.tris.first, b.tris.second),
                                           std::move(wide), scene.meshes[0].triangle_count(), path, quality(0)));
  } else if (scene.meshes.size() > 1) {
    // Several meshes: every array read once, into place in the world's flattened arrays (the
    // World makes their indices absolute there), each mesh's slice validated as a BLAS's own.
    Blas::Sizes total;
    for (const Bvh& b : bvh)
      total.nodes += b.nodes.second, total.tris += b.tris.second, total.wide_nodes += b.wide_nodes.second,
          total.packets += b.packets.second;
    FlatBlasArrays& f = out.flat;
    reserve_to_fill(f.nodes, total.nodes), reserve_to_fill(f.tris, total.tris);
    reserve_to_fill(f.wide_nodes, total.wide_nodes), reserve_to_fill(f.packets, total.packets);
    for (size_t m = 0; m < bvh.size(); ++m) {
      const Blas::Sizes at{f.nodes.size(), f.tris.size(), f.wide_nodes.size(), f.packets.size()};
      append_records(f.nodes, bvh[m].nodes.first, bvh[m].nodes.second);
      append_records(f.tris, bvh[m].tris.first, bvh[m].tris.second);
      append_records(f.wide_nodes, bvh[m].wide_nodes.first, bvh[m].wide_nodes.second);
      append_records(f.packets, bvh[m].packets.first, bvh[m].packets.second);
      const Blas::Sizes z{bvh[m].nodes.second, bvh[m].tris.second, bvh[m].wide_nodes.second, bvh[m].packets.second};
      const Span<RtNode> nodes_m(f.nodes.data() + at.nodes, z.nodes);
      Blas::validate(nodes_m, Span<RtTriangle>(f.tris.data() + at.tris, z.tris),
                     Span<RtWideNode>(f.wide_nodes.data() + at.wide_nodes, z.wide_nodes),
                     Span<RtTriPacket>(f.packets.data() + at.packets, z.packets), scene.meshes[m].triangle_count(), path);
      out.blases.push_back(Blas::held(z, tree_stats(nodes_m), quality(m), z.nodes ? node_box(nodes_m[0]) : Aabb{}));
    }
  }
  out.scene = std::move(scene);
  return out;
}

}  // namespace

std::unique_ptr<World> load_world(const std::string& path, const WorldOptions& options) {
  const FileBytes file(path);
  const char* data = file.data();
  const size_t size = file.size();
  Header h;
  if (size < sizeof h) throw Error(path, "not a .clrt file (too short for the header)");
  std::memcpy(&h, data, sizeof h);
  if (std::memcmp(h.magic, kMagic, 8) != 0) throw Error(path, "not a .clrt file (bad magic)");
  if (h.byte_order != kByteOrderMark) throw Error(path, "written on a machine of the other byte order");
  if (h.format_version != kFormatVersion)
    throw Error(path, "format version " + std::to_string(h.format_version) + ", this clrt reads " +
                          std::to_string(kFormatVersion) + "; rebuild it with clrt build");
  if (h.layout_version != kLayoutVersion || h.node_size != sizeof(RtNode) || h.triangle_size != sizeof(RtTriangle) ||
      h.instance_size != sizeof(RtInstance))
    throw Error(path, "layout version " + std::to_string(h.layout_version) + " differs from this clrt's " +
                          std::to_string(kLayoutVersion) + "; rebuild it with clrt build");
  if (h.payload_bytes != size - sizeof h)
    throw Error(path, "truncated or padded file (" + std::to_string(size - sizeof h) + " payload bytes, header says " +
                          std::to_string(h.payload_bytes) + ")");
  // The checksum runs on a second thread while the sections are copied and validated (which
  // refuse a forged file by themselves); a mismatch is the error either way, and the world is
  // made only from an intact file.
  std::future<bool> intact =
      std::async(std::launch::async, [&] { return checksum(data + sizeof h, size - sizeof h) == h.checksum; });
  const Error corrupt(path, "corrupt file (checksum mismatch)");
  Sections s;
  try {
    s = read_sections(data, size, sizeof h, path);
  } catch (...) {
    if (!intact.get()) throw corrupt;
    throw;
  }
  if (!intact.get()) throw corrupt;
  if (s.scene.meshes.size() > 1)
    return std::make_unique<World>(std::move(s.scene), std::move(s.blases), std::move(s.flat), options);
  return std::make_unique<World>(std::move(s.scene), std::move(s.blases), options);
}

}  // namespace clrt
