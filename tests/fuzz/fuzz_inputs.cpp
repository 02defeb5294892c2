// libFuzzer target for clrt's input paths: the scene JSON parser, the OBJ loader, the .clrt
// loader and the glTF loader (text or GLB, told apart by the GLB magic). The first byte picks
// the path (modulo 5); the rest is the file. Every input must either load or
// throw clrt::Error; anything else (a crash, a sanitizer report, another exception) is a bug.
// A .clrt file is tried as it is (header and checksum checks) and resealed (payload size and
// checksum recomputed), so that mutations reach the sections behind the checksum.
#include <cstdint>
#include <cstdio>
#include <string>
#include <unistd.h>

#include "world/clrt_file.h"
#include "core/error.h"
#include "core/file_util.h"
#include "scene/gltf.h"
#include "scene/scene.h"

namespace {

std::string temp_file(const char* ext) {
  static std::string dir = [] {
    char tmpl[] = "/tmp/clrt_fuzz_XXXXXX";
    return std::string(mkdtemp(tmpl));
  }();
  return dir + "/input" + ext;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  std::string body(reinterpret_cast<const char*>(data) + 1, size - 1);
  try {
    switch (data[0] % 5) {
      case 0:
        clrt::parse_scene(body, "fuzz.json");
        break;
      case 1: {
        std::string path = temp_file(".obj");
        clrt::write_file_atomic(path, body);
        clrt::load_obj(path, "fuzz");
        break;
      }
      case 4:
        clrt::parse_gltf(body, temp_file(".gltf"));
        break;
      default: {
        if (data[0] % 5 == 3) clrt::reseal_clrt(body);
        std::string path = temp_file(".clrt");
        clrt::write_file_atomic(path, body);
        clrt::load_world(path);
        break;
      }
    }
  } catch (const clrt::Error&) {
  }
  return 0;
}
