#pragma once
/// Scenes: meshes, placed instances, camera, lights, animation. Loaded from the JSON scene
/// format (docs/formats.md) or from a bare .obj file.
#include <array>
#include <memory>
#include <string>
#include <vector>

#include <clrt/names.h>

#include "core/big_array.h"
#include "core/mat4.h"
#include "mesh.h"

namespace clrt {

/// Pinhole camera; fov_y in degrees.
struct Camera {
  Vec3d eye{0, 0, 5}, target{0, 0, 0}, up{0, 1, 0};
  double fov_y = 45;
};

/// Point light (position) or directional light (direction it shines towards).
struct Light {
  enum class Type { point, directional } type = Type::point;
  Vec3d position{0, 0, 0};
  Vec3d direction{0, -1, 0};
  Vec3d intensity{1, 1, 1};
};

/// Per-instance motion, evaluated at time t seconds: a spin about an axis through the
/// object origin (degrees per second) applied first, then a bounce: an offset
/// |sin(pi t / period)| * bounce added to the translation.
struct Motion {
  Vec3d spin_axis{0, 1, 0};
  double spin_deg_per_s = 0;
  Vec3d bounce{0, 0, 0};
  double period = 1;  ///< seconds of one bounce
  double phase = 0;   ///< seconds added to t for this instance
  bool active() const { return spin_deg_per_s != 0 || bounce.x != 0 || bounce.y != 0 || bounce.z != 0; }
};

/// A keyframed animation channel (glTF): increasing key times in seconds and `width` values
/// per key (3: translation or scale; 4: rotation quaternion x y z w). Before the first key and
/// after the last the end value holds; between keys STEP keeps the earlier value, LINEAR
/// interpolates (rotations by slerp along the shorter arc).
struct KeyTrack {
  std::vector<double> times, values;
  int width = 3;
  bool step = false;
  bool empty() const { return times.empty(); }
  /// The value at time t into out[0 .. width).
  void sample(double t, double* out) const;
};

/// The local transform of one node of an instance's node chain: a fixed matrix, or T R S whose
/// parts are rest values or keyframed tracks.
struct NodeTransform {
  Mat4 fixed;
  bool animated = false;  ///< false: `fixed` is the transform
  Vec3d translation{0, 0, 0}, scale{1, 1, 1};
  std::array<double, 4> rotation{0, 0, 0, 1};  ///< quaternion x y z w
  /// Translation, rotation and scale tracks (empty ones keep the rest value), shared by every
  /// instance below the node; null when not animated.
  std::shared_ptr<const std::array<KeyTrack, 3>> keys;
  /// T R S at time t (or `fixed`).
  Mat4 at(double t) const;
};

/// A placed mesh. world_from_object = T R S (or the given matrix); the inverse is derived.
struct Instance {
  uint32_t mesh = 0;
  Mat4 world_from_object;
  Vec3d color{0.8, 0.8, 0.8};
  double mirror = 0;
  /// Visibility mask: a ray sees the instance when their masks share a bit (all ones: every ray).
  uint32_t mask = ~0u;
  Motion motion;
  /// Keyframed node chain (glTF animation), root first, or null: when set, the transform at t
  /// is the product of its nodes' transforms at t, composed in double, and `motion` is unused.
  std::shared_ptr<const std::vector<NodeTransform>> node_chain;
  /// Transform at time t (seconds): world_from_object with the motion (or node chain) applied.
  Mat4 world_from_object_at(double t) const;
};

/// Largest accepted condition number of an instance's 3x3 part: past it, float
/// object-space rays lose more than about half their significant digits.
constexpr double kMaxCondition = 1e7;
/// Largest accepted shape condition (Mat4::shape_condition): the float object-space ray of
/// such an instance is off by about shape condition x float epsilon in world space (measured
/// by the robustness suite), so 1e4 keeps hits to about 1e-3 relative in the worst direction.
/// Axis-aligned scales of any ratio up to kMaxCondition have shape condition 1.
constexpr double kMaxShapeCondition = 1e4;

/// Limits on scene files. Past them a file is refused while it is parsed, before it fills
/// memory: an instance costs about 750 bytes from JSON to TLAS, so 4M instances take about
/// 3 GB and half a minute; every JSON array is held to the instance limit. Each light is one
/// shadow ray per shading point.
constexpr size_t kMaxMeshes = 65536;
constexpr size_t kMaxInstances = size_t(1) << 22;
constexpr size_t kMaxLights = 1024;
constexpr size_t kMaxJsonDepth = 64;  ///< nesting of JSON arrays and objects

/// A loaded scene: meshes, their placed instances, camera, lights, sky and animation rate.
struct SceneDesc {
  std::string path;                         ///< file the scene came from
  std::vector<Mesh> meshes;                 ///< unique meshes, one BLAS each
  std::vector<std::string> frame_patterns;  ///< per mesh: printf pattern of per-frame OBJ files or ""
  /// Per mesh: the scene file's build "quality" (fast, medium, high) or "" for the command's.
  std::vector<std::string> mesh_quality;
  InstanceVector<Instance> instances;
  Camera camera;
  std::vector<Light> lights;
  Vec3d sky_top{0.55, 0.7, 0.95}, sky_bottom{0.95, 0.95, 0.95};
  double fps = 24;
  /// What the loader left out, in one line ("" when nothing): glTF features clrt ignores.
  std::string load_note;
  /// Cameras the file defines (--camera picks one of 0 .. camera_count-1); camera is the one chosen.
  size_t camera_count = 1;
  /// Triangles over all instances (a mesh counts once per instance).
  size_t instanced_triangle_count() const;
  /// Triangles over the unique meshes.
  size_t unique_triangle_count() const;
  /// Whether any instance moves or any mesh has per-frame files.
  bool animated() const;
  /// World-space box of all instances at time 0.
  Aabb world_bounds() const;
};

/// Which camera of a file to use (-1: the first; a glTF file's N-th camera in a depth-first walk;
/// other scenes have camera 0 only), and what the errors call the choice: "camera" for the
/// library ("camera 2: the scene has 2 perspective cameras"), the command line's "--camera".
struct CameraChoice {
  CameraChoice(int index = -1, std::string argument = "camera") : index(index), argument(std::move(argument)) {}
  int index;
  std::string argument;
  /// "camera 2", "--camera 2": the choice as the errors name it.
  std::string named(int i) const { return argument + " " + std::to_string(i); }
};

/// Loads a JSON scene, a bare .obj (one identity instance, a framing camera, one light) or a
/// glTF file (.gltf, .glb; see gltf.h), by its suffix in any case, with the camera `camera`
/// picks. A glTF load_note is printed to stderr. Throws Error naming the file and the
/// offending key.
SceneDesc load_scene(const std::string& path, const CameraChoice& camera = {});

/// Parses scene JSON text as if read from `path`, whose directory resolves mesh paths. Throws
/// Error("path: key: what") on unknown or duplicate keys, wrong types, missing or bad mesh
/// files, unknown mesh names, non-finite or out-of-range numbers, singular transforms and
/// sizes past the limits above; JSON syntax errors give line and column. Exposed for tests.
SceneDesc parse_scene(const std::string& text, const std::string& path);

/// Sets instance i's transform (checked by check_transform); its motion or node chain stops.
/// Throws Error("path: instances[i]", ...) for a bad index or transform, leaving the scene as it was.
void set_instance_transform(SceneDesc& scene, size_t i, const Mat4& world_from_object);
/// Replaces mesh m's positions: the same count, all finite. Throws Error("path: meshes[m]", ...)
/// otherwise, leaving the scene as it was.
void set_mesh_positions(SceneDesc& scene, size_t m, std::vector<Vec3> positions);

/// Checks an instance transform: finite, last row 0 0 0 1, condition number below
/// kMaxCondition, and it and its inverse representable in float (the tracers' precision).
/// Throws Error(where, ...) otherwise.
void check_transform(const Mat4& m, const std::string& where);

/// The value checks parse_scene makes once it has read a value, shared with the .clrt loader
/// (whose scene section is JSON that may have been edited). Each throws
/// Error(file, key + ": " + what), key being the value's place in the scene ("camera",
/// "lights[2]", "instances[0].mirror"), so both name their own file.
/// An RGB triple (colour, intensity, sky): finite and not negative.
void check_rgb(const Vec3d& v, const std::string& file, const std::string& key);
/// An instance's mirror weight: in 0..1.
void check_mirror(double mirror, const std::string& file, const std::string& key);
/// An instance's 32-bit mask as a scene file (JSON, glTF extras) gives it: `text` for a string
/// (parse_mask of clrt/names.h: decimal or "0x00ff"), `number` for a number (0 .. 4294967295,
/// whole), neither for a value of another type, which is refused; `where` names the value.
uint32_t parse_mask_value(const std::string* text, const double* number, const std::string& where);
/// Camera (key "camera"): finite, fov_y in (0, 180), eye != target, up not along the view.
void check_camera(const Camera& c, const std::string& file);
/// A light: finite; a directional light's direction non-zero; intensity as check_rgb.
void check_light(const Light& l, const std::string& file, const std::string& key);
/// An instance's motion: finite, spin axis non-zero, period positive.
void check_motion(const Motion& m, const std::string& file, const std::string& key);
/// Frames per second (key "fps"): finite and positive.
void check_fps(double fps, const std::string& file);

/// Camera looking at the bounds from the front, a little above.
Camera frame_bounds(const Aabb& b);

/// The light a scene without lights gets (a bare .obj, a glTF file without lights): a point
/// light above, right and in front of the bounds.
Light default_light(const Aabb& b);

}  // namespace clrt
