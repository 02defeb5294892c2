#include "world.h"

#include <algorithm>
#include "bvh/index_limits.h"
#include "core/big_array.h"

#include <stb/stb_image.h>

#include <atomic>
#include <climits>
#include <cstdio>

#include "core/error.h"
#include "core/file_util.h"
#include "core/timer.h"

namespace clrt {

namespace {

/// A version number no other world's buffers have had in this process: a tracer that holds a
/// world's arrays tells them from a later world's that lies at the same address.
uint64_t next_buffer_version() {
  static std::atomic<uint64_t> counter{0};
  return ++counter;
}

}  // namespace

RtInstance make_instance(const Mat4& ofw, uint32_t instance_id, uint32_t node_offset,
                         uint32_t wide_root) {
  RtInstance r{};
  float* rows[3] = {&r.ofw0_x, &r.ofw1_x, &r.ofw2_x};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 4; ++j) rows[i][j] = float(ofw(i, j));
  r.instance_id = instance_id;
  r.node_offset = node_offset;
  r.wide_root = wide_root;
  r.flags = ofw.det3() < 0 ? RT_INSTANCE_MIRRORED : 0u;
  return r;
}

void SceneBuffers::ensure_compressed() const {
  if (quant_blas_version != blas_version || quant_nodes.size() != wide_nodes.size()) {
    quant_nodes.resize(wide_nodes.size());
    quantize_wide(wide_nodes.data(), 0, wide_nodes.size(), quant_nodes);
    quant_blas_version = blas_version;
  }
  if (quant_tlas_version != tlas_version || quant_tlas.size() != wide_tlas.size()) {
    quant_tlas.resize(wide_tlas.size());
    quantize_wide(wide_tlas.data(), 0, wide_tlas.size(), quant_tlas);
    quant_tlas_version = tlas_version;
  }
}

std::string frame_path(const std::string& pattern, int frame) {
  check_frame_pattern(pattern, pattern);
  char buf[4096];
  int n = std::snprintf(buf, sizeof buf, pattern.c_str(), frame);
  if (n < 0 || size_t(n) >= sizeof buf) throw Error(pattern, "bad frame pattern");
  return buf;
}

World::World(SceneDesc scene, const WorldOptions& options) : scene_(std::move(scene)), options_(options) {
  Timer timer;
  blas_.reserve(scene_.meshes.size());
  for (size_t m = 0; m < scene_.meshes.size(); ++m) blas_.push_back(Blas::build(scene_.meshes[m], build_options(m)));
  blas_build_ms_ = timer.ms();
  init();
}

World::World(SceneDesc scene, std::vector<Blas> blases, const WorldOptions& options)
    : scene_(std::move(scene)), options_(options), blas_(std::move(blases)) {
  if (blas_.size() != scene_.meshes.size()) throw Error(scene_.path, "one BLAS per mesh expected");
  init();
}

World::World(SceneDesc scene, std::vector<Blas> held, FlatBlasArrays arrays, const WorldOptions& options)
    : scene_(std::move(scene)), options_(options), blas_(std::move(held)) {
  if (blas_.size() != scene_.meshes.size() || blas_.size() < 2) throw Error(scene_.path, "internal: held BLASes of several meshes expected");
  Blas::Sizes total;
  for (const Blas& b : blas_) {
    if (!b.is_held()) throw Error(scene_.path, "internal: a BLAS with arrays of its own among held ones");
    const Blas::Sizes z = b.sizes();
    total.nodes += z.nodes, total.tris += z.tris, total.wide_nodes += z.wide_nodes, total.packets += z.packets;
  }
  if (total.nodes != arrays.nodes.size() || total.tris != arrays.tris.size() ||
      total.wide_nodes != arrays.wide_nodes.size() || total.packets != arrays.packets.size())
    throw Error(scene_.path, "internal: held BLASes and their arrays differ in size");
  // The flattened arrays as they are; lay_out makes their indices absolute in place.
  buffers_.nodes.own() = std::move(arrays.nodes);
  buffers_.tris.own() = std::move(arrays.tris);
  buffers_.wide_nodes.own() = std::move(arrays.wide_nodes);
  buffers_.packets.own() = std::move(arrays.packets);
  init();
}

BuildOptions World::build_options(size_t mesh) const {
  BuildOptions o = options_.blas;
  if (!options_.quality_override && mesh < scene_.mesh_quality.size() && !scene_.mesh_quality[mesh].empty())
    o.quality = parse_quality(scene_.mesh_quality[mesh], scene_.path);
  return o;
}

void World::init() {
  for (const Blas& b : blas_) rebuild_sah_.push_back(b.stats().sah_cost);
  mesh_frame_.assign(scene_.meshes.size(), -1);
  mesh_moved_.assign(scene_.meshes.size(), false);
  lay_out();
  if (scene_.instances.size() >= size_t(RT_INVALID))
    throw Error(scene_.path, "too many instances for 32-bit indices");
  buffers_.instance_count = uint32_t(scene_.instances.size());
  decode_textures(0);
  set_time(0);
}

void World::decode_textures(size_t first) {
  const size_t before = textures_.texels.size();
  for (size_t mi = first; mi < scene_.meshes.size(); ++mi) {
    const Mesh& m = scene_.meshes[mi];
    if (m.diffuse_texture.empty() || m.corner_uvs.empty()) continue;
    auto it = textures_.of_file.find(m.diffuse_texture);
    if (it == textures_.of_file.end()) {
      int w, h, n;
      // Read through read_file (regular files only, size-capped) rather than stbi_load's own
      // fopen, so a texture swapped for a device or FIFO since load_obj checked it is refused.
      std::string file = m.texture_data ? *m.texture_data
                                        : read_file(m.diffuse_texture, kMaxTextureBytes, Pipes::refused, "a texture");
      if (file.size() > size_t(INT_MAX)) throw Error(m.diffuse_texture, "is too large for a texture");
      unsigned char* px =
          stbi_load_from_memory(reinterpret_cast<const unsigned char*>(file.data()), int(file.size()), &w, &h, &n, 4);
      if (!px) throw Error(m.diffuse_texture, std::string("cannot load texture: ") + stbi_failure_reason());
      std::array<uint32_t, 3> rec{uint32_t(textures_.texels.size()), uint32_t(w), uint32_t(h)};
      for (int i = 0; i < w * h; ++i)
        textures_.texels.push_back(uint32_t(px[4 * i]) | uint32_t(px[4 * i + 1]) << 8 |
                                   uint32_t(px[4 * i + 2]) << 16 | uint32_t(px[4 * i + 3]) << 24);
      stbi_image_free(px);
      it = textures_.of_file.emplace(m.diffuse_texture, rec).first;
    }
    textures_.of_mesh[uint32_t(mi)] = it->second;
  }
  if (textures_.texels.size() != before || textures_.version == 0) textures_.version = next_buffer_version();
}

namespace {

/// A node, wide node or packet of a mesh's arrays with its indices moved by the mesh's offsets:
/// made absolute (offsets added) or, with the offsets negated, relative again (unsigned
/// arithmetic wraps, so 0u - offset subtracts).
void shift(RtNode& n, uint32_t node_offset, uint32_t tri_offset) {
  n.left_first += n.count > 0 ? tri_offset : node_offset;
}
void shift(RtWideNode& n, uint32_t wide_offset, uint32_t packet_offset) {
  for (int i = 0; i < RT_WIDTH; ++i)
    if (n.child[i] != RT_INVALID) n.child[i] += leaf_size(n.meta[i]) > 0 ? packet_offset : wide_offset;
}
void shift(RtTriPacket& p, uint32_t tri_offset) {
  for (int l = 0; l < RT_PACKET; ++l)
    if (p.tri_index[l] != RT_INVALID) p.tri_index[l] += tri_offset;
}

}  // namespace

void World::restore_blas(size_t m) const {
  if (!blas_[m].is_held()) return;
  const Blas::Sizes z = blas_[m].sizes();
  const uint32_t no = node_offset_[m], to = tri_offset_[m], wo = wide_offset_[m], po = packet_offset_[m];
  auto slice = [](const auto& flat, size_t at, size_t count) {
    using T = typename std::decay_t<decltype(flat)>::value_type;
    BigVector<T> v;
    reserve_to_fill(v, count);
    v.insert(v.end(), flat.data() + at, flat.data() + at + count);
    return v;
  };
  BigVector<RtNode> nodes = slice(buffers_.nodes, no, z.nodes);
  for (RtNode& n : nodes) shift(n, 0u - no, 0u - to);
  WideTree wide;
  wide.nodes = slice(buffers_.wide_nodes, wo, z.wide_nodes);
  for (RtWideNode& n : wide.nodes) shift(n, 0u - wo, 0u - po);
  wide.packets = slice(buffers_.packets, po, z.packets);
  for (RtTriPacket& p : wide.packets) shift(p, 0u - to);
  blas_[m].restore(std::move(nodes), slice(buffers_.tris, to, z.tris), std::move(wide));
}

const std::vector<Blas>& World::blases() const {
  for (size_t m = 0; m < blas_.size(); ++m) restore_blas(m);
  return blas_;
}

void World::lay_out(size_t first) {
  size_t m = scene_.meshes.size();
  // A world of one mesh traced its BLAS's own arrays (flatten_mesh borrows them): meshes added
  // to it have no flattened copy to append to, so all are laid out again.
  if (first == 1) first = 0;
  // Held BLASes before any layout: the third constructor's arrays, already in place.
  const bool adopt = node_offset_.empty() && m > 1 && blas_[0].is_held();
  // The meshes laid out again are copied from their BLASes' arrays: held ones get them back
  // first, from where they are now.
  for (size_t i = first; i < std::min(m, node_offset_.size()); ++i) restore_blas(i);
  size_t nodes = 0, tris = 0, wide = 0, packets = 0;
  if (first > 0) {
    const Blas::Sizes z = blas_[first - 1].sizes();
    nodes = node_offset_[first - 1] + z.nodes, tris = tri_offset_[first - 1] + z.tris;
    wide = wide_offset_[first - 1] + z.wide_nodes, packets = packet_offset_[first - 1] + z.packets;
  }
  node_offset_.resize(first), tri_offset_.resize(first), wide_offset_.resize(first), packet_offset_.resize(first);
  if (first == 0) buffers_.shared_refs = false;
  for (size_t i = first; i < m; ++i) {
    const Blas::Sizes z = blas_[i].sizes();
    if (z.tris > scene_.meshes[i].triangle_count()) buffers_.shared_refs = true;
    node_offset_.push_back(uint32_t(nodes));
    tri_offset_.push_back(uint32_t(tris));
    wide_offset_.push_back(uint32_t(wide));
    packet_offset_.push_back(uint32_t(packets));
    nodes += z.nodes;
    tris += z.tris;
    wide += z.wide_nodes;
    packets += z.packets;
    // Wide nodes and packets are fewer than binary nodes and triangles, so the same limits hold.
    if (nodes > kMaxSceneNodes || tris > kMaxSceneTriangles)
      throw Error(scene_.path, "scene exceeds 32-bit node or triangle indices");
  }
  if (m == 1) {  // offsets zero: the BLAS's arrays are the flattened ones
    flatten_mesh(0);
    return;
  }
  if (adopt) {  // the held BLASes' arrays, read into place: their indices made absolute there
    for (size_t i = 0; i < m; ++i) {
      const Blas::Sizes z = blas_[i].sizes();
      const uint32_t no = node_offset_[i], to = tri_offset_[i], wo = wide_offset_[i], po = packet_offset_[i];
      BigVector<RtNode>& fn = buffers_.nodes.own();
      for (size_t k = no; k < no + z.nodes; ++k) shift(fn[k], no, to);
      BigVector<RtWideNode>& fw = buffers_.wide_nodes.own();
      for (size_t k = wo; k < wo + z.wide_nodes; ++k) shift(fw[k], wo, po);
      BigVector<RtTriPacket>& fp = buffers_.packets.own();
      for (size_t k = po; k < po + z.packets; ++k) shift(fp[k], to);
    }
    buffers_.blas_version = next_buffer_version();
    return;
  }
  // The meshes before `first` keep their place; each later one is appended once, its indices
  // made absolute as it is copied (no zero-fill pass, huge pages where offered).
  auto keep = [&](auto& flat, size_t before, size_t total) {
    auto& v = flat.own();
    v.resize(std::min(v.size(), before));
    reserve_to_fill(v, total);
  };
  const bool all = first == m;
  keep(buffers_.nodes, all ? nodes : node_offset_[first], nodes);
  keep(buffers_.tris, all ? tris : tri_offset_[first], tris);
  keep(buffers_.wide_nodes, all ? wide : wide_offset_[first], wide);
  keep(buffers_.packets, all ? packets : packet_offset_[first], packets);
  for (size_t i = first; i < m; ++i) flatten_mesh(i, true);
}

namespace {

/// Writes src into dst at `at` (or appends it, at == dst.size()), each element through
/// adjust; with nothing to adjust (zero offsets: a scene's first mesh) as one block copy.
template <typename T, typename F>
void put_flat(BigVector<T>& dst, size_t at, const BigVector<T>& src, bool identity, F&& adjust) {
  if (at == dst.size()) {
    if (identity) {
      dst.insert(dst.end(), src.begin(), src.end());
      return;
    }
    for (const T& x : src) {
      dst.push_back(x);
      adjust(dst.back());
    }
    return;
  }
  for (size_t k = 0; k < src.size(); ++k) {
    dst[at + k] = src[k];
    adjust(dst[at + k]);
  }
}

}  // namespace

void World::flatten_mesh(size_t mesh, bool append) {
  const Blas& b = blas_[mesh];
  if (scene_.meshes.size() == 1) {  // one mesh: borrowed (again: a rebuild brings new arrays)
    buffers_.nodes.borrow(b.nodes());
    buffers_.tris.borrow(b.triangles());
    buffers_.wide_nodes.borrow(b.wide().nodes);
    buffers_.packets.borrow(b.wide().packets);
    buffers_.blas_version = next_buffer_version();
    return;
  }
  const uint32_t no = node_offset_[mesh], to = tri_offset_[mesh];
  const uint32_t wo = wide_offset_[mesh], po = packet_offset_[mesh];
  if (append && (buffers_.nodes.size() != no || buffers_.tris.size() != to || buffers_.wide_nodes.size() != wo ||
                 buffers_.packets.size() != po))
    throw Error(scene_.path, "internal: mesh arrays appended out of order");
  put_flat(buffers_.nodes.own(), no, b.nodes(), no == 0 && to == 0, [&](RtNode& n) { shift(n, no, to); });
  put_flat(buffers_.tris.own(), to, b.triangles(), true, [](RtTriangle&) {});
  put_flat(buffers_.wide_nodes.own(), wo, b.wide().nodes, wo == 0 && po == 0, [&](RtWideNode& n) { shift(n, wo, po); });
  put_flat(buffers_.packets.own(), po, b.wide().packets, to == 0, [&](RtTriPacket& p) { shift(p, to); });
  buffers_.blas_version = next_buffer_version();
}

void World::update_instances(double t) {
  size_t n = scene_.instances.size();
  auto place = [&](size_t i) {
    const Instance& inst = scene_.instances[i];
    Mat4 m = inst.world_from_object_at(t);
    if (inst.motion.active() || inst.node_chain) check_transform(m, scene_.path + ": instances[" + std::to_string(i) + "] at t=" + std::to_string(t));
    world_from_object_[i] = m;
    object_from_world_[i] = m.inverse();
  };
  const size_t placed = all_instances_ ? 0 : world_from_object_.size();  // instances added since are placed too
  reserve_to_fill(world_from_object_, n);
  reserve_to_fill(object_from_world_, n);
  world_from_object_.resize(n);
  object_from_world_.resize(n);
  for (size_t i = placed; i < n; ++i) place(i);
  if (placed > 0)
    for (size_t i : moved_instances_) place(i);
  all_instances_ = false;
  moved_instances_.clear();
}

void World::set_transform(size_t i, const Mat4& world_from_object) {
  set_instance_transform(scene_, i, world_from_object);
  moved_instances_.push_back(i);
}

void World::set_positions(size_t m, std::vector<Vec3> positions) {
  set_mesh_positions(scene_, m, std::move(positions));
  mesh_moved_[m] = true;
}

size_t World::add_mesh(Mesh mesh, const std::string& quality) {
  scene_.meshes.push_back(std::move(mesh));
  scene_.frame_patterns.emplace_back();
  scene_.mesh_quality.resize(scene_.meshes.size() - 1);  // a scene file may leave the list short
  scene_.mesh_quality.push_back(quality);
  mesh_frame_.push_back(-1);
  mesh_moved_.push_back(false);
  return scene_.meshes.size() - 1;
}

size_t World::add_instance(const Instance& instance) {
  if (scene_.instances.size() + 1 >= size_t(RT_INVALID))
    throw Error(scene_.path, "too many instances for 32-bit indices");
  scene_.instances.push_back(instance);
  buffers_.instance_count = uint32_t(scene_.instances.size());
  return scene_.instances.size() - 1;
}

void World::set_camera(const Camera& camera) { scene_.camera = camera; }

void World::set_lights(std::vector<Light> lights) {
  scene_.lights = std::move(lights);
  lights_version_++;
}

void World::set_sky(const Vec3d& top, const Vec3d& bottom) {
  scene_.sky_top = top, scene_.sky_bottom = bottom;
}

void World::set_material(size_t instance, const Vec3d& color, double mirror) {
  if (instance >= scene_.instances.size())
    throw Error(scene_.path + ": instances[" + std::to_string(instance) + "]",
                "does not exist (the scene has " + std::to_string(scene_.instances.size()) + ")");
  scene_.instances[instance].color = color;
  scene_.instances[instance].mirror = mirror;
  materials_version_++;
}

void World::set_mask(size_t instance, uint32_t mask) {
  if (instance >= scene_.instances.size())
    throw Error(scene_.path + ": instances[" + std::to_string(instance) + "]",
                "does not exist (the scene has " + std::to_string(scene_.instances.size()) + ")");
  scene_.instances[instance].mask = mask;
  if (buffers_.masks.empty()) return;  // not built yet: the first update() lays the masks out
  if (buffers_.single) {
    buffers_.masks[0] = mask;
  } else {
    for (size_t slot = 0; slot < tlas_.order.size(); ++slot)
      if (tlas_.order[slot] == instance) buffers_.masks[slot] = mask;
  }
  buffers_.note_masks();
  buffers_.tlas_version = next_buffer_version();  // devices upload the instances and masks again
}

FrameTimings World::set_time(double t) {
  time_ = t;
  all_instances_ = true;
  for (size_t m = 0; m < scene_.meshes.size(); ++m) {
    const std::string& pattern = scene_.frame_patterns[m];
    if (pattern.empty()) continue;
    int frame = int(t * scene_.fps + 1e-9);
    if (frame == mesh_frame_[m]) continue;
    Mesh next = load_obj(frame_path(pattern, frame), scene_.meshes[m].name);
    if (next.indices != scene_.meshes[m].indices)
      throw Error(next.file, "frame topology differs from the mesh's first frame");
    scene_.meshes[m].positions = std::move(next.positions);
    scene_.meshes[m].corner_normals = std::move(next.corner_normals);
    mesh_moved_[m] = true;
    mesh_frame_[m] = frame;
  }
  return update();
}

FrameTimings World::update() {
  const double t = time_;
  FrameTimings ft;
  // Added meshes: their BLASes, and their arrays after the others'.
  const size_t added = blas_.size();
  for (size_t m = added; m < scene_.meshes.size(); ++m) {
    Timer timer;
    blas_.push_back(Blas::build(scene_.meshes[m], build_options(m)));
    rebuild_sah_.push_back(blas_[m].stats().sah_cost);
    mesh_moved_[m] = false;
    ft.rebuilds++;
    ft.rebuild_ms += timer.ms();
  }
  if (added < blas_.size()) {
    lay_out(added);
    decode_textures(added);
  }
  bool resized = false;
  for (size_t m = 0; m < scene_.meshes.size(); ++m) {
    if (!mesh_moved_[m]) continue;
    mesh_moved_[m] = false;
    restore_blas(m);  // a held BLAS refits arrays of its own (its slice is where it was: lay_out comes after)
    Timer timer;
    blas_[m].refit(scene_.meshes[m]);
    ft.refit_ms += timer.ms();
    ft.refits++;
    if (blas_[m].stats().sah_cost > options_.rebuild_threshold * rebuild_sah_[m]) {
      timer.reset();
      Blas rebuilt = Blas::build(scene_.meshes[m], build_options(m));
      // Trees of another size (spatial splits make the triangle slots vary, and so may
      // triangles that lost their area) move the arrays of the meshes after this one (lay_out
      // below); the shading attributes follow the slots' primitive ids on the version bump.
      const Blas::Sizes was = blas_[m].sizes(), now = rebuilt.sizes();
      resized = resized || now.nodes != was.nodes || now.tris != was.tris || now.wide_nodes != was.wide_nodes ||
                now.packets != was.packets;
      blas_[m] = std::move(rebuilt);
      rebuild_sah_[m] = blas_[m].stats().sah_cost;
      ft.rebuilds++;
      ft.rebuild_ms += timer.ms();
    }
    if (!resized) flatten_mesh(m);
  }
  if (resized) lay_out();
  update_instances(t);
  Timer timer;
  size_t n = scene_.instances.size();
  const Mat4 identity;
  buffers_.single = n == 1 && scene_.meshes.size() == 1 && world_from_object_[0].is_identity() &&
                    !blas_[0].empty();
  buffers_.instances.clear();
  if (buffers_.single) {
    tlas_ = Tlas{};
    buffers_.tlas.clear();
    buffers_.wide_tlas.clear();
    buffers_.instances.push_back(make_instance(identity, 0, 0, 0));
    buffers_.masks.assign(1, scene_.instances[0].mask);
    buffers_.ofw_rows.clear();  // one identity instance: its rays are not moved
  } else {
    // Boxes and instance records in scene order (sequential reads), then the records
    // gathered in TLAS leaf order.
    std::vector<Aabb>& boxes = frame_boxes_;
    InstanceVector<RtInstance>& records = frame_records_;
    boxes.clear(), records.clear();
    reserve_to_fill(boxes, n);
    reserve_to_fill(records, n);
    for (size_t i = 0; i < n; ++i) {
      const uint32_t mesh = scene_.instances[i].mesh;
      const Blas& b = blas_[mesh];
      if (b.empty()) {
        boxes.emplace_back();
        records.emplace_back();
        continue;
      }
      // a BLAS has its wide root; its flattened copy has the same boxes (a held BLAS, only it)
      boxes.push_back(instance_world_box(world_from_object_[i], buffers_.wide_nodes[wide_offset_[mesh]]));
      records.push_back(
          make_instance(object_from_world_[i], uint32_t(i), node_offset_[mesh], wide_offset_[mesh]));
    }
    tlas_ = build_tlas(boxes, options_.tlas_builder);
    buffers_.tlas = tlas_.nodes;
    Timer collapse;
    collapse_tlas(tlas_.nodes, buffers_.wide_tlas);
    ft.tlas_collapse_ms = collapse.ms();
    buffers_.masks.clear();
    buffers_.ofw_rows.clear();
    reserve_to_fill(buffers_.instances, tlas_.order.size());
    reserve_to_fill(buffers_.masks, tlas_.order.size());
    reserve_to_fill(buffers_.ofw_rows, 12 * tlas_.order.size());
    for (uint32_t i : tlas_.order) {
      buffers_.instances.push_back(records[i]);
      buffers_.masks.push_back(scene_.instances[i].mask);
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 4; ++c) buffers_.ofw_rows.push_back(object_from_world_[i](r, c));
    }
  }
  buffers_.note_masks();
  buffers_.tlas_version = next_buffer_version();
  ft.tlas_ms = timer.ms();
  return ft;
}

}  // namespace clrt
