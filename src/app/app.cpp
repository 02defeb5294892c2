#include "app.h"

#include <cstdio>

#include "core/timer.h"
#include "bvh/serialize.h"
#include "core/error.h"
#include "core/file_util.h"
#include "trace/cl_tracer.h"
#include "trace/host_tracer.h"
#include "trace/runner_choice.h"

namespace clrt {

void SceneArgs::add(CLI::App* cmd) {
  cmd->add_option("scene", scene, "scene file (.json), mesh (.obj), glTF (.gltf, .glb) or built scene (.clrt)")->required();
  cmd->add_option("--camera", camera,
                  "camera N of a glTF file: its N-th perspective camera in a depth-first walk of the scene's nodes "
                  "(default: the first; without cameras the bounds are framed)")
      ->check(CLI::Range(0, 1 << 20));
  cmd->add_option("--tlas", tlas, "TLAS builder: sah or ploc")->capture_default_str();
  cmd->add_option("--quality", quality,
                  "BLAS build quality fast|medium|high (default: a mesh's \"quality\" in the scene file, else " +
                      std::string(quality_name(default_quality)) + ")");
  cmd->add_flag("--verbose,-v", verbose, "print build details");
}

void SceneArgs::announce_quality(const World& world, const WorldOptions& options) const {
  std::string levels;
  bool from_file = false;
  for (size_t m = 0; m < world.blases().size(); ++m) {
    const std::string q = quality_name(world.blases()[m].quality());
    if (levels.find(q) == std::string::npos) levels += (levels.empty() ? "" : ", ") + q;
    from_file = from_file || (m < world.scene().mesh_quality.size() && !world.scene().mesh_quality[m].empty());
  }
  if (levels.empty()) return;
  const std::string why = options.quality_override ? "--quality"
                          : from_file             ? "the meshes' \"quality\" in the scene file, else " + default_reason
                                                  : default_reason;
  std::printf("BLAS build quality: %s (%s)\n", levels.c_str(), why.c_str());
}

std::unique_ptr<World> SceneArgs::load() const {
  WorldOptions options;
  options.tlas_builder = parse_tlas_builder(tlas);
  options.blas.quality = quality.empty() ? default_quality : parse_quality(quality, "--quality");
  options.quality_override = !quality.empty();
  Timer t;
  if (ends_with(scene, ".clrt")) {
    if (camera > 0) throw Error(scene, "--camera " + std::to_string(camera) + ": a .clrt file holds one camera (--camera 0)");
    auto world = load_world(scene, options);
    if (verbose) std::printf("loaded prebuilt %s in %.1f ms (no BLAS build)\n", scene.c_str(), t.ms());
    return world;
  }
  Scene s = load_scene(scene, camera);
  double load_ms = t.ms();
  auto world = std::make_unique<World>(std::move(s), options);
  announce_quality(*world, options);
  if (verbose)
    std::printf("loaded %s in %.1f ms, BLAS build %.1f ms, TLAS %.3f ms\n", scene.c_str(), load_ms,
                world->blas_build_ms(), world->tlas().stats.build_ms);
  return world;
}

Scene SceneArgs::load_scene_only() const { return load_scene(scene, camera); }

void DeviceArgs::add(CLI::App* cmd) {
  cmd->add_option("--device", device,
                  "host, cl (the best OpenCL device, never a simulator), cl:P:D (any, see clrt devices) or auto "
                  "(a discrete GPU, else an integrated GPU with enough compute units, else host)")
      ->capture_default_str();
  cmd->add_option("--threads", threads, "host tracer threads (0 = all cores)");
  cmd->add_option("--layout", layout, "BVH layout binary|wide|compressed|auto (binary: the reference tree; wide: 8-wide nodes and 4-triangle packets; compressed: the wide nodes with 8-bit child boxes; auto: wide, measured faster)")
      ->capture_default_str();
}

Layout DeviceArgs::resolved_layout() const { return layout == "auto" ? Layout::wide : parse_layout(layout); }

std::unique_ptr<Tracer> DeviceArgs::make(bool occlusion, bool announce) const {
  std::unique_ptr<Tracer> t;
  std::string why;
  std::string layout_why = "as asked";
  Layout lay = resolved_layout();
  if (layout == "auto") layout_why = default_layout_reason();
  if (device == "host") {
    why = "as asked";
  } else if (device == "auto") {
    std::vector<ClDeviceInfo> devices = list_cl_devices();
    RunnerChoice choice = choose_runner(devices);
    why = choice.why;
    if (!choice.host())
      t = std::make_unique<ClTracer>(std::make_shared<ClContext>(devices[size_t(choice.index)].spec()), occlusion,
                                     "trace.cl", std::vector<std::string>{}, lay);
  } else if (device == "cl" || device.rfind("cl:", 0) == 0) {
    auto context = std::make_shared<ClContext>(device);
    why = context->why();
    t = std::make_unique<ClTracer>(context, occlusion, "trace.cl", std::vector<std::string>{}, lay);
  } else {
    throw Error("--device", "'" + device + "' is not host, cl, cl:P:D or auto");
  }
  if (!t) t = std::make_unique<HostTracer>(Precision::single, threads, lay);
  if (announce) {
    std::printf("device: %s (%s)\n", t->name().c_str(), why.c_str());
    std::printf("layout: %s (%s)\n", layout_name(lay), layout_why.c_str());
  }
  return t;
}

}  // namespace clrt
