// The public Scene (include/clrt/clrt.h) over the internal SceneDesc and World.
#include <atomic>
#include <cmath>

#include "api_impl.h"
#include "world/clrt_file.h"
#include "core/file_util.h"
#include "render/shade_buffers.h"
#include "trace/cl_tracer.h"

namespace clrt {

namespace {

uint64_t next_generation() {
  static std::atomic<uint64_t> counter{0};
  return ++counter;
}

Vec3d vec(const Double3& a) { return {a[0], a[1], a[2]}; }

Mat4 mat(const Matrix4& m) {
  Mat4 r;
  r.m = m;
  return r;
}

void check_finite(const float* values, size_t count, const std::string& where, const char* what) {
  for (size_t i = 0; i < count; ++i)
    if (!std::isfinite(values[i]))
      throw Error(where, std::string(what) + " value " + std::to_string(i) + " is not finite");
}

void check_finite3(const Double3& v, const std::string& where, const char* what) {
  for (double x : v)
    if (!std::isfinite(x)) throw Error(where, std::string(what) + " is not finite");
}

/// The internal mesh of the caller's arrays: per-vertex normals and uvs become per-corner.
Mesh mesh_from_arrays(const MeshArrays& a, const std::string& where) {
  if (a.triangle_count == 0 || !a.indices) throw Error(where, "no triangles");
  if (a.vertex_count == 0 || !a.positions) throw Error(where, "no vertices");
  if (a.vertex_count >= RT_INVALID || a.triangle_count >= RT_INVALID / 3)
    throw Error(where, "too many vertices or triangles for 32-bit indices");
  check_finite(a.positions, 3 * a.vertex_count, where, "position");
  if (a.normals) check_finite(a.normals, 3 * a.vertex_count, where, "normal");
  if (a.uvs) check_finite(a.uvs, 2 * a.vertex_count, where, "uv");
  if (!a.texture.empty()) {
    if (!a.uvs) throw Error(where, "a texture needs uvs");
    check_readable(a.texture, Pipes::refused);
  }
  Mesh m;
  m.name = a.name.empty() ? where : a.name;
  m.positions.resize(a.vertex_count);
  for (size_t v = 0; v < a.vertex_count; ++v)
    m.positions[v] = Vec3{a.positions[3 * v], a.positions[3 * v + 1], a.positions[3 * v + 2]};
  m.indices.assign(a.indices, a.indices + 3 * a.triangle_count);
  for (size_t i = 0; i < m.indices.size(); ++i)
    if (m.indices[i] >= a.vertex_count)
      throw Error(where, "triangle " + std::to_string(i / 3) + " has vertex index " + std::to_string(m.indices[i]) +
                             ", past the " + std::to_string(a.vertex_count) + " vertices");
  if (a.normals) {
    m.corner_normals.resize(m.indices.size());
    for (size_t c = 0; c < m.indices.size(); ++c) {
      const float* n = a.normals + 3 * size_t(m.indices[c]);
      m.corner_normals[c] = Vec3{n[0], n[1], n[2]};
    }
  }
  if (a.uvs) {
    m.corner_uvs.resize(2 * m.indices.size());
    for (size_t c = 0; c < m.indices.size(); ++c) {
      m.corner_uvs[2 * c] = a.uvs[2 * size_t(m.indices[c])];
      m.corner_uvs[2 * c + 1] = a.uvs[2 * size_t(m.indices[c]) + 1];
    }
  }
  m.diffuse_texture = a.texture;
  return m;
}

}  // namespace

Matrix4 identity_matrix() { return Mat4::identity().m; }

WorldOptions Scene::Impl::world_options() const {
  WorldOptions o;
  o.tlas_builder = options.tlas;
  o.blas.quality = options.quality.value_or(options.default_quality);
  o.quality_override = options.quality.has_value();
  o.rebuild_threshold = options.rebuild_threshold;
  return o;
}

std::string Scene::Impl::where() const {
  const std::string& path = current().path;
  return path.empty() ? "scene" : path;
}

const World& Scene::Impl::built(const char* what) const {
  if (!world || changed || time_set)
    throw Error(where(), std::string(what) + ": the scene has changes not yet applied; call update() first");
  return *world;
}

void Scene::Impl::frame_and_light() {
  const SceneDesc& s = current();
  const bool light = s.lights.size() == auto_lights;  // none of the caller's
  if (s.instances.empty() || (camera_set && !light)) return;
  const Aabb b = s.world_bounds();
  if (world) {
    // Shading edits: no BVH work.
    if (!camera_set) world->set_camera(frame_bounds(b));
    if (light) world->set_lights({default_light(b)});
  } else {
    if (!camera_set) desc.camera = frame_bounds(b);
    if (light) desc.lights.assign(1, default_light(b));
  }
  if (light) auto_lights = 1;
}

Scene::Scene(const SceneOptions& options) : impl_(std::make_unique<Impl>()) {
  if (!(options.rebuild_threshold >= 1) || !std::isfinite(options.rebuild_threshold))
    throw Error("SceneOptions.rebuild_threshold", "must be a finite number of at least 1");
  impl_->options = options;
}

Scene Scene::load(const std::string& path, const SceneOptions& options) {
  Scene s(options);
  Impl& im = *s.impl_;
  const CameraChoice camera(options.camera, options.camera_argument);
  if (ends_with(path, ".clrt")) {
    if (camera.index > 0)
      throw Error(path, camera.named(camera.index) + ": a .clrt file holds one camera (" + camera.named(0) + ")");
    im.world = load_world(path, im.world_options());
  } else {
    im.world = std::make_unique<World>(load_scene(path, camera), im.world_options());
  }
  im.camera_set = true;
  im.generation = next_generation();
  return s;
}

Scene::~Scene() = default;
Scene::Scene(Scene&&) noexcept = default;
Scene& Scene::operator=(Scene&&) noexcept = default;

uint32_t Scene::add_mesh(const MeshArrays& mesh, std::optional<BuildQuality> quality) {
  // Checked before the scene is opened for editing: a refused call leaves a built scene built.
  const size_t count = mesh_count();
  if (count >= kMaxMeshes) throw Error(impl_->where(), "more than " + std::to_string(kMaxMeshes) + " meshes");
  Mesh m = mesh_from_arrays(mesh, impl_->where() + ": meshes[" + std::to_string(count) + "]");
  const std::string q = quality ? quality_name(*quality) : "";
  Impl& im = *impl_;
  if (im.world) {
    // Built: the next update() builds this mesh's BLAS alone.
    im.changed = im.added = true;
    return uint32_t(im.world->add_mesh(std::move(m), q));
  }
  im.desc.meshes.push_back(std::move(m));
  im.desc.frame_patterns.emplace_back();
  im.desc.mesh_quality.push_back(q);
  return uint32_t(count);
}

uint32_t Scene::add_instance(uint32_t mesh, const Matrix4& world_from_object, const Material& material,
                             uint32_t mask) {
  const std::string where = impl_->where() + ": instances[" + std::to_string(instance_count()) + "]";
  if (mesh >= mesh_count())
    throw Error(where, "mesh " + std::to_string(mesh) + " does not exist (the scene has " +
                           std::to_string(mesh_count()) + ")");
  if (instance_count() >= kMaxInstances)
    throw Error(where, "more than " + std::to_string(kMaxInstances) + " instances");
  Instance inst;
  inst.mesh = mesh;
  inst.world_from_object = mat(world_from_object);
  check_transform(inst.world_from_object, where);
  inst.color = vec(material.color);
  check_rgb(inst.color, where, "color");
  check_mirror(material.mirror, where, "mirror");
  inst.mirror = material.mirror;
  inst.mask = mask;
  Impl& im = *impl_;
  if (im.world) {
    // Built: the next update() places it and rebuilds the TLAS.
    im.changed = im.added = true;
    return uint32_t(im.world->add_instance(inst));
  }
  im.desc.instances.push_back(inst);
  return uint32_t(im.desc.instances.size() - 1);
}

void Scene::set_camera(const Double3& eye, const Double3& target, const Double3& up, double fov_y) {
  Camera c{vec(eye), vec(target), vec(up), fov_y};
  check_camera(c, impl_->where());
  if (impl_->world)
    impl_->world->set_camera(c);
  else
    impl_->desc.camera = c;
  impl_->camera_set = true;
}

CameraView Scene::camera() const {
  const Camera& c = impl_->current().camera;
  CameraView v;
  v.eye = {c.eye.x, c.eye.y, c.eye.z}, v.target = {c.target.x, c.target.y, c.target.z};
  v.up = {c.up.x, c.up.y, c.up.z}, v.fov_y = c.fov_y;
  return v;
}

void Scene::add_point_light(const Double3& position, const Double3& intensity) {
  Light l;
  l.type = Light::Type::point;
  l.position = vec(position);
  l.intensity = vec(intensity);
  check_finite3(position, impl_->where(), "light position");
  impl_->add_light(l);
}

void Scene::add_directional_light(const Double3& direction, const Double3& intensity) {
  Light l;
  l.type = Light::Type::directional;
  l.direction = vec(direction);
  l.intensity = vec(intensity);
  impl_->add_light(l);
}

void Scene::Impl::add_light(const Light& l) {
  const size_t count = current().lights.size() - auto_lights;
  if (count >= kMaxLights) throw Error(where(), "more than " + std::to_string(kMaxLights) + " lights");
  check_light(l, where(), "lights[" + std::to_string(count) + "]");
  if (!world) {
    desc.lights.push_back(l);
    return;
  }
  // The light a build added stands in for the caller's; the first one of theirs replaces it.
  std::vector<Light> lights = world->scene().lights;
  lights.resize(count);
  lights.push_back(l);
  world->set_lights(std::move(lights));
  auto_lights = 0;
}

void Scene::set_sky(const Double3& top, const Double3& bottom) {
  check_rgb(vec(top), impl_->where(), "sky top");
  check_rgb(vec(bottom), impl_->where(), "sky bottom");
  if (impl_->world)
    impl_->world->set_sky(vec(top), vec(bottom));
  else
    impl_->desc.sky_top = vec(top), impl_->desc.sky_bottom = vec(bottom);
}

void Scene::set_material(uint32_t instance, const Material& material) {
  Impl& im = *impl_;
  const std::string where = im.where() + ": instances[" + std::to_string(instance) + "]";
  if (instance >= instance_count())
    throw Error(where, "does not exist (the scene has " + std::to_string(instance_count()) + ")");
  check_rgb(vec(material.color), where, "color");
  check_mirror(material.mirror, where, "mirror");
  if (im.world) {
    im.world->set_material(instance, vec(material.color), material.mirror);
  } else {
    im.desc.instances[instance].color = vec(material.color);
    im.desc.instances[instance].mirror = material.mirror;
  }
}

void Scene::set_mask(uint32_t instance, uint32_t mask) {
  Impl& im = *impl_;
  if (instance >= instance_count())
    throw Error(im.where() + ": instances[" + std::to_string(instance) + "]",
                "does not exist (the scene has " + std::to_string(instance_count()) + ")");
  if (im.world)
    im.world->set_mask(instance, mask);
  else
    im.desc.instances[instance].mask = mask;
}

uint32_t Scene::mask(uint32_t instance) const {
  const Impl& im = *impl_;
  if (instance >= instance_count())
    throw Error(im.where() + ": instances[" + std::to_string(instance) + "]",
                "does not exist (the scene has " + std::to_string(instance_count()) + ")");
  return im.world ? im.world->scene().instances[instance].mask : im.desc.instances[instance].mask;
}

void Scene::set_transform(uint32_t instance, const Matrix4& world_from_object) {
  Impl& im = *impl_;
  if (im.world) {
    im.world->set_transform(instance, mat(world_from_object));
    im.changed = true;
  } else {
    set_instance_transform(im.desc, instance, mat(world_from_object));
  }
}

void Scene::set_vertices(uint32_t mesh, const float* positions, size_t vertex_count) {
  Impl& im = *impl_;
  if (!positions) throw Error(im.where() + ": meshes[" + std::to_string(mesh) + "]", "no positions given");
  std::vector<Vec3> p(vertex_count);
  for (size_t v = 0; v < vertex_count; ++v) p[v] = Vec3{positions[3 * v], positions[3 * v + 1], positions[3 * v + 2]};
  if (im.world) {
    im.world->set_positions(mesh, std::move(p));
    im.changed = true;
  } else {
    set_mesh_positions(im.desc, mesh, std::move(p));
  }
}

void Scene::set_time(double seconds) {
  if (!std::isfinite(seconds)) throw Error(impl_->where(), "set_time: the time is not finite");
  impl_->time = seconds;
  impl_->time_set = true;
}

FrameTimings Scene::update() {
  Impl& im = *impl_;
  FrameTimings ft;
  if (!im.world) {
    im.frame_and_light();
    SceneDesc d = std::move(im.desc);
    im.desc = SceneDesc{};
    im.world = std::make_unique<World>(std::move(d), im.world_options());
    im.generation = next_generation();
    ft.tlas_ms = im.world->tlas().build_ms;
    ft.rebuilds = im.world->scene().meshes.size();
    ft.rebuild_ms = im.world->blas_build_ms();
    if (im.time_set && im.time != 0) ft = im.world->set_time(im.time);
    im.changed = im.added = im.time_set = false;
    return ft;
  }
  if (im.added) im.frame_and_light();  // the new bounds, as a fresh build frames them
  if (im.time_set) {
    ft = im.world->set_time(im.time);
  } else if (im.changed) {
    ft = im.world->update();
  }
  im.changed = im.added = im.time_set = false;
  return ft;
}

bool Scene::pending() const { return !impl_->world || impl_->changed || impl_->time_set; }

size_t Scene::mesh_count() const { return impl_->current().meshes.size(); }

size_t Scene::instance_count() const { return impl_->current().instances.size(); }

double Scene::time() const { return impl_->world ? impl_->world->time() : 0; }

double Scene::fps() const { return impl_->current().fps; }

bool Scene::animated() const { return impl_->current().animated(); }

SceneInfo Scene::info() const {
  const World& w = impl_->built("info");
  const SceneDesc& s = w.scene();
  SceneInfo r;
  r.path = s.path;
  for (size_t i = 0; i < s.meshes.size(); ++i) {
    const Mesh& m = s.meshes[i];
    const Blas& b = w.blas(i);
    MeshInfo mi;
    mi.name = m.name, mi.file = m.file;
    mi.triangles = m.triangle_count(), mi.vertices = m.positions.size();
    mi.references = b.sizes().tris;
    mi.quality = b.quality();
    mi.quality_given = i < s.mesh_quality.size() && !s.mesh_quality[i].empty();
    mi.nodes = b.stats().nodes, mi.leaves = b.stats().leaves, mi.max_leaf = b.stats().max_leaf_size;
    mi.depth = b.stats().depth, mi.sah_cost = b.stats().sah_cost, mi.build_ms = b.stats().build_ms;
    mi.normals = !m.corner_normals.empty(), mi.uvs = !m.corner_uvs.empty();
    r.meshes.push_back(mi);
  }
  for (const std::string& p : s.frame_patterns) r.deforming_meshes += !p.empty();
  {
    // Each instance's box at the current time (its transform as placed, motion included).
    Aabb b;
    for (size_t i = 0; i < s.instances.size(); ++i)
      if (const Blas& blas = w.blas(s.instances[i].mesh); !blas.empty())
        b.grow(instance_world_box(w.world_from_object(i), blas.bounds()));
    if (!b.empty()) r.bounds_min = {b.min.x, b.min.y, b.min.z}, r.bounds_max = {b.max.x, b.max.y, b.max.z};
  }
  r.instances = s.instances.size(), r.lights = s.lights.size(), r.cameras = s.camera_count;
  r.unique_triangles = s.unique_triangle_count(), r.instanced_triangles = s.instanced_triangle_count();
  const BuildStats ts = tlas_stats(w.tlas());
  r.tlas = !w.tlas().nodes.empty();
  r.tlas_nodes = ts.nodes, r.tlas_leaves = ts.leaves, r.tlas_max_leaf = ts.max_leaf_size, r.tlas_depth = ts.depth;
  r.tlas_sah_cost = ts.sah_cost, r.tlas_build_ms = ts.build_ms, r.blas_build_ms = w.blas_build_ms();
  const SceneBuffers& sb = w.buffers();
  for (Layout l : {Layout::binary, Layout::wide, Layout::compressed}) r.memory_bytes[size_t(l)] = sb.memory_bytes(l);
  r.node_bytes = sb.nodes.size() * sizeof(RtNode), r.triangle_bytes = sb.tris.size() * sizeof(RtTriangle);
  r.tlas_bytes = sb.tlas.size() * sizeof(RtNode), r.instance_bytes = sb.instances.size() * sizeof(RtInstance);
  r.kernel_variant = choose_variant(sb, !s.lights.empty(), Layout::wide).describe();
  r.shading = shade_features(w).describe();
  r.load_note = s.load_note;
  return r;
}

void Scene::save(const std::string& path) const { save_world(impl_->built("save"), path); }

std::string Scene::hash() const { return scene_hash(impl_->built("hash").scene()); }

}  // namespace clrt
