#pragma once
/// The state behind the public Scene and Device (include/clrt/clrt.h), for the library's own
/// code: the command line and the benchmark reach the built World and the Tracer through it.
#include <clrt/clrt.h>

#include <memory>
#include <string>

#include "world/world.h"
#include "render/render.h"
#include "trace/tracer.h"

namespace clrt {

struct Scene::Impl {
  SceneOptions options;
  /// The scene while it is being built in memory (before the first update, or after a
  /// structural change); empty once `world` holds it.
  SceneDesc desc;
  std::unique_ptr<World> world;
  bool camera_set = false;          ///< set_camera was called (else a built-in-memory scene frames its bounds)
  size_t auto_lights = 0;           ///< lights the build added (the default light), last in world's list
  bool rebuild = true;              ///< desc must be built into a new world
  bool changed = false;             ///< transforms or vertices set since the last update
  bool time_set = false;            ///< set_time since the last update
  double time = 0;
  /// Bumped each time `world` is replaced, so devices know their copy of the buffers is stale
  /// even when the new world lies where the old one did; unique across scenes.
  uint64_t generation = 0;

  WorldOptions world_options() const;
  /// The built world; throws Error when the scene has changes update() has not applied.
  const World& built(const char* what) const;
  /// Moves the built world's scene back into desc for a structural change (add_mesh, ...).
  SceneDesc& editable();
  /// A name for messages: the file, or "scene".
  std::string where() const;
  /// Checks a light and adds it (the lights a build added do not count).
  void add_light(const Light& l);
  /// Whether shading edits (camera, lights, sky, materials) go to the built world, which takes
  /// them without any BVH work, rather than to the description of a scene still to be built.
  bool shading_in_world() const;
};

struct Device::Impl {
  std::string why;  ///< why this device (Device::why)
  Layout layout = Layout::wide;
  std::unique_ptr<Tracer> tracer;
  std::unique_ptr<Renderer> renderer;
  /// What the tracer was last given: (scene state, generation, versions).
  const Scene::Impl* scene = nullptr;
  uint64_t generation = 0, blas_version = ~0ull, tlas_version = ~0ull;
  std::vector<RtHit> hits;
  std::vector<uint8_t> flags;
  /// Gives the tracer the scene's buffers when they are not the ones it has; returns the world.
  const World& bind(const Scene& scene, const char* what);
  /// The closest hits of `count` rays (checked non-null) into `hits`, the tracer's records.
  void trace_closest(const Scene& scene, const Ray* rays, size_t count);
};

}  // namespace clrt
