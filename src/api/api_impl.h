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
  /// The scene built in memory until its first update(); empty for good once `world` exists.
  SceneDesc desc;
  /// The scene and its BVHs: from the first update() (or the load) on, every edit goes here,
  /// and the scene description is never copied out of it.
  std::unique_ptr<World> world;
  bool camera_set = false;          ///< set_camera was called (else a built-in-memory scene frames its bounds)
  size_t auto_lights = 0;           ///< lights the build added (the default light), last in world's list
  bool changed = false;             ///< transforms, vertices, meshes or instances since the last update
  bool added = false;               ///< meshes or instances added since the last update
  bool time_set = false;            ///< set_time since the last update
  double time = 0;
  /// Set when `world` is made, so devices know their copy of the buffers belongs to another
  /// world even when the new one lies where an old one did; unique across scenes.
  uint64_t generation = 0;

  WorldOptions world_options() const;
  /// The built world; throws Error when the scene has changes update() has not applied.
  const World& built(const char* what) const;
  /// The scene as it stands: the world's, or the description before the first update.
  const SceneDesc& current() const { return world ? world->scene() : desc; }
  /// A scene built in memory without a camera frames its bounds, and without lights gets the
  /// default light, as a bare .obj does: again after meshes or instances were added.
  void frame_and_light();
  /// A name for messages: the file, or "scene".
  std::string where() const;
  /// Checks a light and adds it (the lights a build added do not count).
  void add_light(const Light& l);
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
  void trace_closest(const Scene& scene, const Ray* rays, size_t count, const RayMasks& masks = {});
};

}  // namespace clrt
