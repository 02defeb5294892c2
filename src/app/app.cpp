#include "app.h"

#include <clrt/names.h>

#include <algorithm>
#include <cstdio>
#include <set>


namespace clrt {

void SceneArgs::add(CLI::App* cmd) {
  cmd->add_option("scene", scene, "scene file (.json), mesh (.obj), glTF (.gltf, .glb) or built scene (.clrt)")->required();
  cmd->add_option("--camera", camera,
                  "camera N of a glTF file: its N-th perspective camera in a depth-first walk of the scene's nodes "
                  "(default: the first; without cameras the bounds are framed)")
      ->check(CLI::Range(0, 1 << 20));
  cmd->add_option("--tlas", tlas, "TLAS builder: sah or ploc")->capture_default_str()->check(CLI::IsMember(tlas_builder_names()));
  cmd->add_option("--quality", quality,
                  "BLAS build quality fast|medium|high (default: a mesh's \"quality\" in the scene file, else " +
                      std::string(quality_name(default_quality)) + ")")
      ->check(CLI::IsMember(quality_names()));
  cmd->add_flag("--verbose,-v", verbose, "print build details");
}

void SceneArgs::announce_quality(const Scene& scene) const {
  SceneInfo info = scene.info();
  std::string levels;
  for (const MeshInfo& m : info.meshes) {
    const std::string q = quality_name(m.quality);
    if (levels.find(q) == std::string::npos) levels += (levels.empty() ? "" : ", ") + q;
  }
  if (levels.empty()) return;
  bool from_file = std::any_of(info.meshes.begin(), info.meshes.end(), [](const MeshInfo& m) { return m.quality_given; });
  const std::string why = !quality.empty() ? "--quality"
                          : from_file      ? "the meshes' \"quality\" in the scene file, else " + default_reason
                                           : default_reason;
  std::printf("BLAS build quality: %s (%s)\n", levels.c_str(), why.c_str());
}

SceneOptions SceneArgs::options() const {
  SceneOptions o;
  o.tlas = parse_tlas_builder(tlas, "--tlas");
  if (!quality.empty()) o.quality = parse_quality(quality, "--quality");
  o.default_quality = default_quality;
  o.camera = camera;
  o.camera_argument = "--camera";
  return o;
}

Scene SceneArgs::load() const {
  SceneOptions o = options();
  Timer t;
  Scene s = Scene::load(scene, o);
  if (ends_with(scene, ".clrt")) {
    if (verbose) std::printf("loaded prebuilt %s in %.1f ms (no BLAS build)\n", scene.c_str(), t.ms());
    return s;
  }
  announce_quality(s);
  if (verbose) {
    SceneInfo info = s.info();
    std::printf("loaded %s in %.1f ms, BLAS build %.1f ms, TLAS %.3f ms\n", scene.c_str(), t.ms() - info.blas_build_ms,
                info.blas_build_ms, info.tlas_build_ms);
  }
  return s;
}

std::vector<std::string> with_choice(std::vector<std::string> names, const char* extra) {
  names.push_back(extra);
  return names;
}

void print_clock_note(const std::string& note) {
  static std::set<std::string> printed;
  if (note.empty() || !printed.insert(note).second) return;
  std::printf("note: %s\n", note.c_str());
}

void DeviceArgs::add(CLI::App* cmd) {
  cmd->add_option("--device", device,
                  "host, cl (the best OpenCL device, never a simulator), cl:P:D (any, see clrt devices) or auto "
                  "(a discrete GPU, else an integrated GPU with enough compute units, else host)")
      ->capture_default_str()
      ->check(CLI::Validator(
          [](std::string& s) {
            // The form only: whether cl:P:D names a device is found out when it is opened.
            try {
              parse_device_spec(s);
              return std::string();
            } catch (const Error&) {
              return "'" + s + "' is not " + device_spec_forms();
            }
          },
          "host|cl|cl:P:D|auto"));
  cmd->add_option("--threads", threads, "host tracer threads (0 = all cores)");
  cmd->add_option("--layout", layout, "BVH layout binary|wide|compressed|auto (binary: the reference tree; wide: 8-wide nodes and 4-triangle packets; compressed: the wide nodes with 8-bit child boxes; auto: wide, measured faster)")
      ->capture_default_str()
      ->check(CLI::IsMember(with_choice(layout_names(), "auto")));
  cmd->add_option("--packets", packets, "host tracer, wide layout: auto (packets of 16 rays on AVX-512 CPUs, else 8, for batches found coherent, such as camera rays and shadow rays toward one light), on or off (single rays); the same hits in every mode")
      ->capture_default_str()
      ->check(CLI::IsMember(packets_names()));
}

Layout DeviceArgs::resolved_layout() const { return layout == "auto" ? Layout::wide : parse_layout(layout, "--layout"); }

Device DeviceArgs::make(bool announce) const {
  DeviceOptions o;
  o.threads = threads;
  if (layout != "auto") o.layout = parse_layout(layout, "--layout");
  o.packets = parse_packets(packets, "--packets");
  Device d(device, o);
  if (announce) {
    std::printf("device: %s (%s)\n", d.name().c_str(), d.why().c_str());
    const bool dual = parse_device_spec(device, "--device").kind == DeviceSpec::Kind::host_double;
    std::printf("layout: %s (%s)\n", layout_name(d.layout()),
                dual ? "the double-precision walk's" : layout == "auto" ? default_layout_reason() : "as asked");
  }
  return d;
}

}  // namespace clrt
