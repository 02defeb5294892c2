#pragma once
/// clrt: an OpenCL ray tracer over instanced two-level BVHs, as a library.
///
///   clrt::Scene scene = clrt::Scene::load("scene.json");   // or built from arrays
///   clrt::Device device("auto");                             // host, auto, cl, cl:P:D
///   std::vector<clrt::Hit> hits = device.closest(scene, rays);
///
/// A Scene owns its meshes, one BVH per mesh (BLAS) and one over the placed instances (TLAS);
/// a Device traces batches of rays through it and renders it, on the host's threads or on an
/// OpenCL device. Everything under this header's folder is the public API; the rest of clrt
/// is internal and may change. Every failure throws clrt::Error with a one-line message.
#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "names.h"
#include "types.h"

namespace clrt {

/// A 4x4 matrix in row-major order: element (row r, column c) at [4 r + c]. Transforms map
/// column vectors, p_world = world_from_object * p_object; the last row must be 0 0 0 1.
using Matrix4 = std::array<double, 16>;
/// A point, direction or RGB triple.
using Double3 = std::array<double, 3>;

/// The identity matrix.
Matrix4 identity_matrix();

/// A triangle mesh given by the caller's arrays, copied by Scene::add_mesh.
struct MeshArrays {
  /// Empty: fill the fields.
  MeshArrays() = default;
  /// Positions (vertex_count x 3 floats) and triangles (triangle_count x 3 indices).
  MeshArrays(const float* positions, size_t vertex_count, const uint32_t* indices, size_t triangle_count)
      : positions(positions), vertex_count(vertex_count), indices(indices), triangle_count(triangle_count) {}

  const float* positions = nullptr;  ///< vertex_count x (x, y, z), object space
  size_t vertex_count = 0;
  const uint32_t* indices = nullptr;  ///< triangle_count x 3 vertex indices, counter-clockwise front
  size_t triangle_count = 0;
  const float* normals = nullptr;  ///< optional: vertex_count x 3 shading normals
  const float* uvs = nullptr;      ///< optional: vertex_count x 2 texture coordinates
  std::string texture;             ///< optional: path of a diffuse texture image (needs uvs)
  std::string name;                ///< for messages; "mesh N" when empty
};

/// A pinhole camera: what Scene::set_camera takes and Scene::camera returns (fov_y in degrees).
struct CameraView {
  Double3 eye{0, 0, 5}, target{0, 0, 0}, up{0, 1, 0};
  double fov_y = 45;
};

/// The look of an instance: diffuse colour (linear RGB, 0..1) and mirror weight (0..1).
struct Material {
  Double3 color{0.8, 0.8, 0.8};
  double mirror = 0;
};

/// How a scene is loaded and built.
struct SceneOptions {
  /// Every BLAS at this quality; unset: a mesh's "quality" (scene file, add_mesh), else
  /// default_quality.
  std::optional<BuildQuality> quality;
  BuildQuality default_quality = BuildQuality::medium;
  TlasBuilder tlas = TlasBuilder::binned_sah;
  /// A glTF file's camera N (depth-first over the nodes); -1: the first.
  int camera = -1;
  /// What errors call the camera choice ("camera 2: the scene has 2 perspective cameras"); the
  /// command line sets its flag, "--camera".
  std::string camera_argument = "camera";
  /// A deforming mesh is rebuilt (not refit) when its SAH cost passes this factor times the
  /// cost at its last build.
  double rebuild_threshold = 1.3;
};

/// Build figures of one mesh's BLAS.
struct MeshInfo {
  std::string name, file;
  size_t triangles = 0, vertices = 0;
  size_t references = 0;  ///< triangle references in the BVH (more than triangles after spatial splits)
  BuildQuality quality = BuildQuality::medium;
  /// The mesh asked for its own quality ("quality" in the scene file, add_mesh's argument); else
  /// it has SceneOptions::quality or default_quality.
  bool quality_given = false;
  size_t nodes = 0, leaves = 0, max_leaf = 0;
  int depth = 0;
  double sah_cost = 0, build_ms = 0;
  bool normals = false, uvs = false;
};

/// What a scene holds and what its build cost.
struct SceneInfo {
  std::string path;  ///< the file it was loaded from ("" for a scene built in memory)
  std::vector<MeshInfo> meshes;
  size_t instances = 0, lights = 0, cameras = 1;
  /// The box around every placed instance at the scene's current time (world space).
  Double3 bounds_min{0, 0, 0}, bounds_max{0, 0, 0};
  /// Meshes whose vertices change with time (per-frame mesh files): whether such a mesh's BLAS
  /// is refit or rebuilt at a frame depends on the frames before it, so a sequence that starts
  /// late first steps through the earlier frames (clrt render --frames A:B does).
  size_t deforming_meshes = 0;
  size_t unique_triangles = 0, instanced_triangles = 0;
  bool tlas = false;  ///< a TLAS is walked (false for one identity instance or none)
  size_t tlas_nodes = 0, tlas_leaves = 0, tlas_max_leaf = 0;
  int tlas_depth = 0;
  double tlas_sah_cost = 0, tlas_build_ms = 0, blas_build_ms = 0;
  /// Bytes the traversal reads in each layout (index: Layout).
  std::array<size_t, 3> memory_bytes{};
  /// Bytes of the binary arrays: BLAS nodes, triangles, TLAS nodes, instances.
  size_t node_bytes = 0, triangle_bytes = 0, tlas_bytes = 0, instance_bytes = 0;
  std::string kernel_variant;  ///< the trace kernels' switches for this scene
  std::string shading;         ///< what the renderer's shading arrays hold
  std::string load_note;       ///< what the loader left out ("" when nothing)
};

/// A scene: meshes, instances, camera, lights and their BVHs.
///
/// Loaded from a file (Scene::load) it is built at once. Built in memory (add_mesh,
/// add_instance, ...) it is built by the first update(). Afterwards set_transform,
/// set_vertices and set_time change it and update() applies the changes: deformed meshes are
/// refit, or rebuilt when their SAH cost has grown past SceneOptions::rebuild_threshold, and
/// the TLAS is rebuilt once. Tracing a scene with changes not yet applied is an error.
/// Instance transforms move the ray, not the mesh: hits report t along the world ray.
class Scene {
 public:
  /// An empty scene, to be built in memory.
  explicit Scene(const SceneOptions& options = {});
  /// Loads and builds a scene file (.json), a mesh (.obj), a glTF file (.gltf, .glb) or a
  /// built scene (.clrt, whose BVHs are read, not built).
  static Scene load(const std::string& path, const SceneOptions& options = {});
  ~Scene();
  /// Scenes move (a device that traced the moved-from scene sees a new one); they do not copy.
  Scene(Scene&&) noexcept;
  Scene& operator=(Scene&&) noexcept;

  /// Adds a mesh (its arrays are checked: indices in range, finite numbers) and returns its
  /// index. `quality` overrides the scene's for this mesh.
  uint32_t add_mesh(const MeshArrays& mesh, std::optional<BuildQuality> quality = {});
  /// Places mesh `mesh` with world_from_object (checked: finite, invertible, well
  /// conditioned) and returns the instance's index, the id hits report.
  uint32_t add_instance(uint32_t mesh, const Matrix4& world_from_object = identity_matrix(),
                        const Material& material = {}, uint32_t mask = ~0u);
  /// Gives an instance a visibility mask (RayMasks): at once, with no update() and no BVH
  /// work. A scene whose masks are all ones builds its kernels without the mask test.
  void set_mask(uint32_t instance, uint32_t mask);
  /// An instance's visibility mask.
  uint32_t mask(uint32_t instance) const;
  /// The pinhole camera renders use (fov_y in degrees). Without one, a scene built in memory
  /// frames its bounds, as a bare .obj does.
  void set_camera(const Double3& eye, const Double3& target, const Double3& up, double fov_y);
  /// The camera renders use now (for a scene built in memory without one: after update(),
  /// the one framing its bounds).
  CameraView camera() const;
  /// A point light at `position`, intensity as linear RGB. A scene built in memory without
  /// lights gets the light a bare .obj gets (above, right and in front of the bounds).
  void add_point_light(const Double3& position, const Double3& intensity);
  /// A directional light shining towards `direction`.
  void add_directional_light(const Double3& direction, const Double3& intensity);
  /// The sky's colours at the top and bottom of the view (linear RGB).
  void set_sky(const Double3& top, const Double3& bottom);
  /// Gives an instance another material (colour checked as linear RGB, mirror in [0, 1]).
  ///
  /// The camera, lights, sky and materials change no BVH: on a built scene they take effect at
  /// once, with no update() and no BVH work.
  void set_material(uint32_t instance, const Material& material);

  /// Sets an instance's transform from the next update() on (a file's motion for it stops).
  void set_transform(uint32_t instance, const Matrix4& world_from_object);
  /// Replaces a mesh's vertex positions (vertex_count x 3 floats, the same count) from the
  /// next update() on.
  void set_vertices(uint32_t mesh, const float* positions, size_t vertex_count);
  /// Moves the scene's own animation (instance motion, glTF node animation, per-frame mesh
  /// files) to t seconds at the next update().
  void set_time(double seconds);
  /// Builds the scene (the first time) or applies the changes since the last update.
  FrameTimings update();
  /// Whether there are changes update() has not applied yet.
  bool pending() const;

  /// Meshes in the scene (add_mesh's indices run below it).
  size_t mesh_count() const;
  /// Instances in the scene: the ids hits report run below it.
  size_t instance_count() const;
  /// The time of the last update (seconds).
  double time() const;
  /// Frames per second of the scene's animation (the scene file's fps).
  double fps() const;
  /// Whether the scene animates itself (motion, glTF animation, per-frame mesh files).
  bool animated() const;
  /// Counts, build figures and memory (after the scene is built).
  SceneInfo info() const;
  /// Writes the built scene as a .clrt file (scene and BVHs), atomically.
  void save(const std::string& path) const;
  /// A hash of what decides the scene's pixels (meshes, instances, camera, lights, sky, motion),
  /// as 16 hex digits: the tiles of a split render carry it, and stitching compares it.
  std::string hash() const;

  /// The internal state (src/api/api_impl.h), not part of the API.
  struct Impl;
  /// The internal state, for clrt's own code.
  Impl& impl() const { return *impl_; }

 private:
  std::unique_ptr<Impl> impl_;
};

/// An OpenCL device as `clrt devices` lists it.
struct DeviceInfo {
  std::string spec;  ///< "cl:P:D", what Device accepts
  std::string platform_name, name, type, version, c_version;
  unsigned compute_units = 0, clock_mhz = 0;
  uint64_t global_mem = 0, max_alloc = 0, local_mem = 0;
  size_t max_work_group = 0;
  bool fp64 = false, correctly_rounded_div = false, unified_memory = false;
  std::string rank;  ///< how --device auto ranks it: discrete GPU, integrated GPU, CPU, simulator
};

/// Every OpenCL device of every platform, as `clrt devices` lists them (empty when there is
/// no OpenCL platform).
std::vector<DeviceInfo> list_devices();
/// What Device("auto") picks and why: {"host" or "cl:P:D", reason}.
std::pair<std::string, std::string> auto_device();
/// What Device("cl") picks and why: {"cl:P:D", reason}, or {"", why none} when no device
/// qualifies (a simulator such as Oclgrind is never picked).
std::pair<std::string, std::string> cl_device();
/// The names of the OpenCL platforms that list no device (each one's ICD loaded, but it
/// offers nothing: Mesa's rusticl without RUSTICL_ENABLE, for example).
std::vector<std::string> platforms_without_devices();

/// Closest hits as separate arrays (structure of arrays, e.g. NumPy columns), each of the
/// batch's length; the same values as Hit's fields.
struct HitArrays {
  float* t = nullptr;
  float* u = nullptr;
  float* v = nullptr;
  uint32_t* instance = nullptr;
  uint32_t* primitive = nullptr;
};

/// Every hit of a batch's rays (Device::all).
struct AllHits {
  std::vector<uint64_t> first;   ///< rays + 1 offsets: ray i's hits are hits[first[i] .. first[i + 1])
  std::vector<Hit> hits;         ///< per ray nearest first; at one t: lower instance, then lower primitive
  std::vector<uint32_t> counts;  ///< each ray's hits in all (more than its list holds when max_hits cut it)
};

/// The directions Device::contains casts from each point.
constexpr int kContainsDirections = 5;

/// How a Device traces.
struct DeviceOptions {
  int threads = 0;  ///< host threads (0: all cores)
  /// The BVH layout; unset: wide (measured fastest, README "Performance").
  std::optional<Layout> layout;
  /// The host tracer's packet walk (types.h Packets); OpenCL devices trace single rays.
  Packets packets = Packets::automatic;
};

/// Where rays are traced: "host" (the host tracer on CPU threads), "cl" (the best OpenCL
/// device, never a simulator), "cl:P:D" (OpenCL platform P, device D, as list_devices names
/// them) or "auto" (a discrete GPU, else an integrated GPU with enough compute units, else
/// host). Host and OpenCL devices give the same hits, bit for bit.
///
/// A Device keeps what it can between calls (kernel programs, the scene's buffers while the
/// scene is unchanged, the renderer's arrays). One thread at a time.
class Device {
 public:
  /// Opens the device `spec` names (for OpenCL: context, queue); throws Error naming the spec
  /// when it is not one of the forms above or names no device.
  explicit Device(const std::string& spec = "auto", const DeviceOptions& options = {});
  ~Device();
  /// Devices move; they do not copy.
  Device(Device&&) noexcept;
  Device& operator=(Device&&) noexcept;

  /// e.g. "host float (2 threads)" or "cl:0:0 pthread-...".
  std::string name() const;
  /// Why this device ("as asked", or the ranking's reason for auto and cl).
  std::string why() const;
  /// The BVH layout it walks.
  Layout layout() const;

  /// The closest hit of each of `count` rays into hits[0 .. count).
  void closest(const Scene& scene, const Ray* rays, size_t count, Hit* hits, const RayMasks& masks = {});
  /// The same into separate arrays, written in one pass as the hits come back.
  void closest(const Scene& scene, const Ray* rays, size_t count, const HitArrays& hits,
               const RayMasks& masks = {});
  /// Any hit of each ray in [tmin, tmax]: occluded[i] = 1 when ray i hits something, else 0.
  void any(const Scene& scene, const Ray* rays, size_t count, uint8_t* occluded, const RayMasks& masks = {});
  /// Rays in double precision: "host:double" walks them in double (its t, u and v are double);
  /// the other devices round them to float rays and trace those.
  void closest(const Scene& scene, const RayD* rays, size_t count, HitD* hits, const RayMasks& masks = {});
  void any(const Scene& scene, const RayD* rays, size_t count, uint8_t* occluded, const RayMasks& masks = {});
  /// Every hit of each ray with tmin < t < tmax: out.counts[i] of them, the nearest
  /// min(counts[i], max_hits) in order into out.hits[out.first[i] .. out.first[i + 1]). A ray
  /// through an edge or vertex that two triangles share hits each of them: two hits at one t.
  /// Nothing is cut: a device short of room for a ray's hits makes room and traces it again.
  void all(const Scene& scene, const Ray* rays, size_t count, AllHits& out, size_t max_hits = SIZE_MAX,
           const RayMasks& masks = {});
  /// How many hits each ray has (all()'s counts, without the lists).
  void count(const Scene& scene, const Ray* rays, size_t count, uint32_t* counts, const RayMasks& masks = {});
  /// Whether each point (count x 3 floats, world space) lies inside a closed mesh of the scene:
  /// per instance, the parity of the hits along kContainsDirections fixed directions, and the
  /// majority of those votes (a ray through an edge, a crack or a missing triangle spoils one
  /// vote, not the answer). Points on a surface may go either way. masks: one per point.
  void contains(const Scene& scene, const float* points, size_t count, uint8_t* inside, const RayMasks& masks = {});
  /// closest() into a new vector.
  std::vector<Hit> closest(const Scene& scene, const std::vector<Ray>& rays);
  /// any() into a new vector.
  std::vector<uint8_t> any(const Scene& scene, const std::vector<Ray>& rays);
  /// Times of the last closest or any batch.
  TraceTimings timings() const;
  /// Gives the device the scene now (an OpenCL device builds its kernels and uploads the
  /// scene); otherwise the first trace does. Returns the upload time in ms.
  double prepare(const Scene& scene);
  /// The trace kernels' switches for the scene last traced ("" on the host).
  std::string kernel_variant() const;
  /// How the host tracer walked the last batch and why: "packets of 16 (coherent: 98% of 256
  /// sampled groups)", "single rays (...)"; "" on OpenCL devices and before the first batch.
  std::string walk() const;
  /// The last kernel program build, in ms (0 on the host or when it was reused).
  double compile_ms() const;

  /// Renders options.region() into rgb: 3 floats per pixel, linear RGB, rows top to bottom.
  RenderStats render(const Scene& scene, const RenderOptions& options, float* rgb);
  /// The same into a vector, replaced by the renderer's image (moved, not copied): nothing is
  /// allocated before the render's checks, so a render larger than the host memory is refused
  /// before it touches any of it (clrt render's path).
  RenderStats render(const Scene& scene, const RenderOptions& options, std::vector<float>& rgb);
  /// The same encoded as 8-bit sRGB (what a PNG of clrt render holds).
  RenderStats render_srgb8(const Scene& scene, const RenderOptions& options, uint8_t* rgb);

  /// The internal state (src/api/api_impl.h), not part of the API.
  struct Impl;
  /// The internal state, for clrt's own code.
  Impl& impl() const { return *impl_; }

 private:
  std::unique_ptr<Impl> impl_;
};

/// Camera rays of a scene, one through each pixel centre (row by row from the top left),
/// the rays of `clrt rays --kind camera` and of the benchmark.
std::vector<Ray> camera_rays(const Scene& scene, int width, int height);
/// The same for a scene file, read but not built (a .clrt file's built scene is read whole).
std::vector<Ray> camera_rays(const std::string& scene_path, int width, int height, const SceneOptions& options = {});

/// Runs body(begin, end) over [0, n) in chunks of 1024 on the library's own thread pool (the
/// one its builders, host tracer and renderer use; its threads start once and are kept), on up
/// to `threads` threads (0: one per hardware thread), the caller among them.
void parallel_for(size_t n, int threads, const std::function<void(size_t, size_t)>& body);

/// Ray files: back-to-back little-endian 32-byte Ray records. Errors name the file.
std::vector<Ray> read_ray_file(const std::string& path);
/// Writes a ray file atomically (all of it or nothing).
void write_ray_file(const std::string& path, const Ray* rays, size_t count);
/// Hit files: back-to-back little-endian 20-byte Hit records.
std::vector<Hit> read_hit_file(const std::string& path);
/// Writes a hit file atomically.
void write_hit_file(const std::string& path, const Hit* hits, size_t count);
/// Occlusion files: one byte per ray, 1 = occluded. Written atomically.
void write_occlusion_file(const std::string& path, const uint8_t* occluded, size_t count);

}  // namespace clrt
