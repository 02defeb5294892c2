// The public ray, hit and occlusion file functions and camera rays (include/clrt/clrt.h).
#include <cstring>

#include "api_impl.h"
#include "core/file_util.h"
#include "trace/ray_io.h"

namespace clrt {

namespace {

template <typename Record>
std::vector<Record> read_records(const std::string& path, const char* what) {
  std::string data = read_record_file(path, sizeof(Record), what);
  std::vector<Record> out(data.size() / sizeof(Record));
  if (!out.empty()) std::memcpy(out.data(), data.data(), data.size());
  return out;
}
}  // namespace

std::vector<Ray> read_ray_file(const std::string& path) { return read_records<Ray>(path, "ray"); }

void write_ray_file(const std::string& path, const Ray* rays, size_t count) {
  require_little_endian(path);
  write_file_atomic(path, rays, count * sizeof(Ray));
}

std::vector<Hit> read_hit_file(const std::string& path) { return read_records<Hit>(path, "hit"); }

void write_hit_file(const std::string& path, const Hit* hits, size_t count) {
  require_little_endian(path);
  write_file_atomic(path, hits, count * sizeof(Hit));
}

void write_occlusion_file(const std::string& path, const uint8_t* occluded, size_t count) {
  write_file_atomic(path, occluded, count);
}

namespace {
std::vector<Ray> public_rays(const std::vector<RtRay>& rays) {
  std::vector<Ray> out(rays.size());
  if (!out.empty()) std::memcpy(out.data(), rays.data(), rays.size() * sizeof(Ray));
  return out;
}
}  // namespace

std::vector<Ray> camera_rays(const Scene& scene, int width, int height) {
  return public_rays(camera_rays(scene.impl().built("camera_rays").scene(), width, height));
}

std::vector<Ray> camera_rays(const std::string& scene_path, int width, int height, const SceneOptions& options) {
  // A .clrt file holds a built world with its scene inside; other files need no build for this.
  if (ends_with(scene_path, ".clrt")) return camera_rays(Scene::load(scene_path, options), width, height);
  return public_rays(camera_rays(load_scene(scene_path, {options.camera, options.camera_argument}), width, height));
}

}  // namespace clrt
