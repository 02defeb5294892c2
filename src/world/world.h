#pragma once
/// The world: a scene with one BLAS per mesh, a TLAS over its instances at the current time,
/// and the flattened arrays (SceneBuffers) that both tracers read.
#include <algorithm>
#include <array>
#include <map>
#include <string>
#include <type_traits>
#include <vector>

#include "bvh/blas.h"
#include "scene/scene.h"
#include "bvh/tlas.h"

namespace clrt {

/// One of the flattened BLAS arrays: the meshes' arrays back to back, owned; or, in a world of
/// one mesh (offsets zero, nothing to adjust), that mesh's BLAS array itself, borrowed: the same
/// bytes, no second copy of a loaded or built tree. A borrowed array refers to the BLAS array's
/// storage, which moves with the Blas (a vector's move keeps it); the world borrows again
/// whenever the BLAS changes (World::lay_out, World::flatten_mesh).
template <typename T>
class FlatArray {
 public:
  using value_type = T;
  const T* data() const { return borrowed_ ? borrowed_ : own_.data(); }
  size_t size() const { return borrowed_ ? borrowed_size_ : own_.size(); }
  bool empty() const { return size() == 0; }
  const T& operator[](size_t i) const { return data()[i]; }
  const T* begin() const { return data(); }
  const T* end() const { return data() + size(); }
  bool borrowed() const { return borrowed_ != nullptr; }
  /// Reads v's elements in place from now on (v's storage must stay until the next borrow or own).
  void borrow(const BigVector<T>& v) {
    BigVector<T>().swap(own_);
    borrowed_ = v.empty() ? nullptr : v.data();
    borrowed_size_ = v.size();
  }
  /// The owned array, to fill; a borrow is forgotten (not read: its BLAS may have moved on).
  BigVector<T>& own() {
    borrowed_ = nullptr, borrowed_size_ = 0;
    return own_;
  }

 private:
  const T* borrowed_ = nullptr;
  size_t borrowed_size_ = 0;
  BigVector<T> own_;
};

/// Every array the tracers read, with absolute indices and no pointers.
struct SceneBuffers {
  FlatArray<RtNode> nodes;            ///< all BLAS nodes, mesh after mesh
  FlatArray<RtTriangle> tris;         ///< all BLAS triangles in leaf order
  BigVector<RtNode> tlas;           ///< TLAS nodes (empty when single or no instances)
  InstanceVector<RtInstance> instances;  ///< instances in TLAS leaf order
  /// Each instance's mask, by slot (the instances' order); has_masks: some mask is not all
  /// ones, so tracers test them (kernels with RT_MASKS).
  InstanceVector<uint32_t> masks;
  bool has_masks = false;
  /// Sets has_masks from masks (after they change).
  void note_masks() {
    has_masks = std::any_of(masks.begin(), masks.end(), [](uint32_t m) { return m != ~0u; });
  }
  /// Each instance's object_from_world rows in double, 12 a slot: what the double tracer
  /// moves its rays with (the instances hold them in float).
  InstanceVector<double> ofw_rows;
  /// Some BLAS references a triangle from more than one leaf (spatial splits): an all-hits
  /// query meets such a triangle twice and needs room to drop the twin (rt_list_add).
  bool shared_refs = false;
  FlatArray<RtWideNode> wide_nodes;  ///< all wide BLAS nodes, mesh after mesh (absolute indices)
  FlatArray<RtTriPacket> packets;    ///< all BLAS triangle packets (tri_index absolute)
  BigVector<RtWideNode> wide_tlas;   ///< the TLAS collapsed (empty when tlas is)
  /// wide_nodes and wide_tlas compressed (same indices), made on first use by a tracer of
  /// the compressed layout (ensure_compressed), so other scenes do not pay for them.
  mutable BigVector<RtQuantNode> quant_nodes, quant_tlas;
  mutable uint64_t quant_blas_version = ~0ull, quant_tlas_version = ~0ull;
  uint32_t instance_count = 0;        ///< instances in the scene (including unplaced empty ones)
  bool single = false;                ///< one identity instance of one mesh: no TLAS walk
  /// Set to a number unique in the process whenever nodes or tris change (refit, rebuild), and
  /// whenever the TLAS is rebuilt: a tracer keeps what it uploaded while they stay.
  uint64_t blas_version = 0;
  uint64_t tlas_version = 0;

  uint32_t tlas_root() const { return tlas.empty() ? RT_INVALID : 0u; }
  /// View for either precision's traversal (rt_float::RtSceneView, rt_double::RtSceneView).
  template <typename View>
  View view() const {
    View v;
    v.nodes = nodes.data();
    v.tris = tris.data();
    v.tlas = tlas.data();
    v.instances = instances.data();
    v.tlas_root = tlas_root();
    v.masks = has_masks ? masks.data() : nullptr;
    v.ray_mask = ~0u;
    v.ofw_rows = nullptr;
    return v;
  }
  /// Brings quant_nodes and quant_tlas up to date with the wide arrays (not thread-safe: call
  /// it where the scene is set, before tracing).
  void ensure_compressed() const;
  /// View of the wide arrays for rt_float::RtWideView, or of the compressed ones for
  /// rt_quant::RtWideView (after ensure_compressed).
  template <typename View>
  View wide_view() const {
    View v;
    if constexpr (std::is_same_v<decltype(v.nodes), const RtQuantNode*>) {
      v.nodes = quant_nodes.data();
      v.tlas = quant_tlas.data();
    } else {
      v.nodes = wide_nodes.data();
      v.tlas = wide_tlas.data();
    }
    v.packets = packets.data();
    v.instances = instances.data();
    v.tlas_root = tlas_root();
    v.masks = has_masks ? masks.data() : nullptr;
    v.ray_mask = ~0u;
    return v;
  }
  /// Bytes a layout's traversal reads (the triangle array counts for binary only: the wide
  /// walk reads packets, the triangles serve shading).
  size_t memory_bytes(Layout layout = Layout::binary) const {
    size_t inst = instances.size() * sizeof(RtInstance);
    if (layout == Layout::compressed)
      return wide_nodes.size() * sizeof(RtQuantNode) + packets.size() * sizeof(RtTriPacket) +
             wide_tlas.size() * sizeof(RtQuantNode) + inst;
    if (layout == Layout::wide)
      return wide_nodes.size() * sizeof(RtWideNode) + packets.size() * sizeof(RtTriPacket) +
             wide_tlas.size() * sizeof(RtWideNode) + inst;
    return nodes.size() * sizeof(RtNode) + tris.size() * sizeof(RtTriangle) + tlas.size() * sizeof(RtNode) + inst;
  }
};

/// The decoded textures of a world's meshes, which every renderer of it shares: RGBA8 sRGB
/// texels back to back and, per textured mesh, {first texel, width, height}. Decoded once, when
/// the world is built and when a mesh is added, each file once.
struct Textures {
  std::vector<uint32_t> texels;
  std::map<uint32_t, std::array<uint32_t, 3>> of_mesh;
  std::map<std::string, std::array<uint32_t, 3>> of_file;
  /// Unique in the process, set whenever texels change: a device keeps its copy while it stays.
  uint64_t version = 0;
};

/// Options for building a world.
struct WorldOptions {
  TlasBuilder tlas_builder = TlasBuilder::binned_sah;
  BuildOptions blas;
  /// blas.quality was asked for (--quality): it overrides the scene file's per-mesh quality.
  bool quality_override = false;
  /// A refit deforming mesh is rebuilt when its SAH cost exceeds the cost of its last
  /// rebuild by this factor.
  double rebuild_threshold = 1.3;
};

/// Every mesh's BLAS arrays back to back, each mesh's indices still its own (relative): what a
/// .clrt file of several meshes is read into, once, to become a world's flattened arrays.
struct FlatBlasArrays {
  BigVector<RtNode> nodes;
  BigVector<RtTriangle> tris;
  BigVector<RtWideNode> wide_nodes;
  BigVector<RtTriPacket> packets;
};

class World {
 public:
  explicit World(SceneDesc scene, const WorldOptions& options = {});
  /// A world over BLASes built before (one per mesh, e.g. from a .clrt file).
  World(SceneDesc scene, std::vector<Blas> blases, const WorldOptions& options = {});
  /// A world over held BLASes (Blas::held, one per mesh, in mesh order) and their arrays back
  /// to back, validated: the arrays become the flattened ones in place, their indices made
  /// absolute, with no copy; each BLAS gets its arrays back when it needs them (blases()).
  World(SceneDesc scene, std::vector<Blas> held, FlatBlasArrays arrays, const WorldOptions& options = {});

  /// Moves the world to time t seconds: instance motion, deforming meshes (frame
  /// floor(t * fps) of each "frames" sequence), then update().
  FrameTimings set_time(double t);
  /// Sets instance i's transform (checked as the scene file's are); its motion or node chain
  /// stops. Applied by the next update() or set_time().
  void set_transform(size_t i, const Mat4& world_from_object);
  /// Replaces mesh m's positions (the same count, finite); applied by the next update() or
  /// set_time().
  void set_positions(size_t m, std::vector<Vec3> positions);
  /// Adds a mesh (checked by the caller) with its own quality name ("" for the world's) and
  /// returns its index; the next update() builds its BLAS alone and appends its arrays.
  size_t add_mesh(Mesh mesh, const std::string& quality);
  /// Adds an instance (checked by the caller) and returns its index; the next update() places
  /// it and rebuilds the TLAS.
  size_t add_instance(const Instance& instance);
  /// Applies the changes: added meshes get their BLAS; meshes whose positions changed are
  /// refit, or rebuilt when their SAH cost passes rebuild_threshold times the cost of their
  /// last build; then the instances at time() and one TLAS rebuild.
  FrameTimings update();
  /// The time of the last set_time (0 after construction).
  double time() const { return time_; }

  /// Shading edits: the camera, the lights, the sky and an instance's material change what a
  /// render shows but no BVH, so they do no BVH work and need no update(). Renders read the
  /// camera and the sky afresh; the lights and the materials bump their versions, which a
  /// renderer keeps its arrays by. The values are checked by the caller (check_camera,
  /// check_light, check_rgb, check_mirror).
  void set_camera(const Camera& camera);
  void set_lights(std::vector<Light> lights);
  void set_sky(const Vec3d& top, const Vec3d& bottom);
  void set_material(size_t instance, const Vec3d& color, double mirror);
  /// Sets instance i's visibility mask, at once (no BVH work; devices upload the instances again).
  void set_mask(size_t instance, uint32_t mask);
  /// Bumped by set_lights.
  uint64_t lights_version() const { return lights_version_; }
  /// Bumped by set_material.
  uint64_t materials_version() const { return materials_version_; }

  const SceneDesc& scene() const { return scene_; }
  /// The BLAS build options of mesh m: the world's, with the scene file's per-mesh quality
  /// unless the world's quality was asked for.
  BuildOptions build_options(size_t mesh) const;
  const SceneBuffers& buffers() const { return buffers_; }
  /// Mesh m's BLAS: its sizes, statistics, quality and bounds, and its arrays unless the world
  /// holds them (Blas::is_held).
  const Blas& blas(size_t m) const { return blas_[m]; }
  /// Every BLAS with its arrays: a held one gets a copy of its slice of the flattened arrays,
  /// its indices made relative again (not thread-safe: call it where the scene is set).
  const std::vector<Blas>& blases() const;
  const Tlas& tlas() const { return tlas_; }
  /// world_from_object of instance i at the current time.
  const Mat4& world_from_object(size_t i) const { return world_from_object_[i]; }
  const Mat4& object_from_world(size_t i) const { return object_from_world_[i]; }
  double blas_build_ms() const { return blas_build_ms_; }
  /// The meshes' textures, decoded at the build (Error naming a file that cannot be decoded).
  const Textures& textures() const { return textures_; }

 private:
  double time_ = 0;
  void init();
  /// Places the arrays of meshes `first` onwards in the flattened buffers after the meshes
  /// before them (offsets, sizes) and fills them: all of them for 0.
  void lay_out(size_t first = 0);
  void flatten_mesh(size_t mesh, bool append = false);
  /// world_from_object and its inverse at time t: of every instance, or of the instances whose
  /// transform set_transform changed since the last update (none moves by itself between two
  /// set_time calls).
  void update_instances(double t);
  /// Decodes the textures of meshes `first` onwards (with stb_image) into textures_.
  void decode_textures(size_t first);

  /// Gives held BLAS m its arrays back from the flattened ones (at the current offsets).
  void restore_blas(size_t m) const;

  SceneDesc scene_;
  WorldOptions options_;
  /// One per mesh; mutable so that blases() can give a held BLAS its arrays back.
  mutable std::vector<Blas> blas_;
  std::vector<double> rebuild_sah_;   ///< SAH cost at each mesh's last full build
  std::vector<int> mesh_frame_;       ///< frame index each deforming mesh shows
  std::vector<bool> mesh_moved_;      ///< positions changed since the last update
  std::vector<size_t> moved_instances_;  ///< set_transform since the last update
  bool all_instances_ = true;            ///< every instance's transform is due (set_time)
  std::vector<uint32_t> node_offset_, tri_offset_, wide_offset_, packet_offset_;
  InstanceVector<Mat4> world_from_object_, object_from_world_;
  /// The instances' world boxes and records in scene order, made by each update: kept from
  /// frame to frame, so that a frame maps and touches no fresh memory for them.
  std::vector<Aabb> frame_boxes_;
  InstanceVector<RtInstance> frame_records_;
  Tlas tlas_;
  SceneBuffers buffers_;
  double blas_build_ms_ = 0;
  Textures textures_;
  uint64_t lights_version_ = 0, materials_version_ = 0;
};

/// Instance record for the device: float object_from_world and the BLAS roots of both layouts.
RtInstance make_instance(const Mat4& object_from_world, uint32_t instance_id,
                         uint32_t node_offset, uint32_t wide_root);


}  // namespace clrt
