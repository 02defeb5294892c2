// glTF scenes: files exported by assimp from the scanned and committed OBJ meshes trace and
// render as their OBJ sources do; a small hand-written glTF gives the documented transforms,
// instancing, materials, camera, lights and animation; every kind of bad file is refused with
// one line naming the file and the glTF path.
#include <doctest/doctest.h>

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "world/world.h"
#include "cli_util.h"
#include "core/error.h"
#include "core/file_util.h"
#include "oracle.h"
#include "render/render.h"
#include "scene/gltf.h"
#include "trace/host_tracer.h"

using namespace clrt;
using clrt::test::TempDir;
using nlohmann::json;

namespace {

std::string base64(const std::string& bytes) {
  static const char* k = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  for (size_t i = 0; i < bytes.size(); i += 3) {
    uint32_t v = uint32_t(uint8_t(bytes[i])) << 16;
    if (i + 1 < bytes.size()) v |= uint32_t(uint8_t(bytes[i + 1])) << 8;
    if (i + 2 < bytes.size()) v |= uint32_t(uint8_t(bytes[i + 2]));
    out += k[v >> 18 & 63];
    out += k[v >> 12 & 63];
    out += i + 1 < bytes.size() ? k[v >> 6 & 63] : '=';
    out += i + 2 < bytes.size() ? k[v & 63] : '=';
  }
  return out;
}

template <class T>
void append(std::string& buf, std::initializer_list<T> values) {
  for (T v : values) buf.append(reinterpret_cast<const char*>(&v), sizeof v);
}

/// The minimal scene the tests corrupt: a unit square (4 vertices, 6 uint16 indices) drawn by
/// two nodes under a translated root (instancing), a camera node, a point light, a material,
/// and a translation track (2 keys) on the first mesh node. Buffer layout in bytes: positions
/// 0..48, indices 48..60, key times 60..68, translations 68..92.
struct Minimal {
  std::string bin;
  json doc;
  Minimal() {
    append<float>(bin, {0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0});
    append<uint16_t>(bin, {0, 1, 2, 2, 1, 3});
    append<float>(bin, {0, 1});
    append<float>(bin, {0, 2, 0, 0, 4, 0});
    doc = json::parse(R"({
      "asset": {"version": "2.0"},
      "scene": 0,
      "scenes": [{"nodes": [0, 3]}],
      "nodes": [
        {"children": [1, 2], "translation": [1, 0, 0]},
        {"mesh": 0, "translation": [0, 2, 0], "rotation": [0, 0, 0.7071067811865476, 0.7071067811865476], "scale": [2, 2, 2]},
        {"mesh": 0, "matrix": [1,0,0,0, 0,1,0,0, 0,0,1,0, 5,6,7,1]},
        {"camera": 0, "translation": [0, 1, 10], "extensions": {"KHR_lights_punctual": {"light": 0}}}
      ],
      "cameras": [{"type": "perspective", "perspective": {"yfov": 0.8, "znear": 0.1}}],
      "extensionsUsed": ["KHR_lights_punctual"],
      "extensions": {"KHR_lights_punctual": {"lights": [{"type": "point", "color": [1, 0.5, 0.25], "intensity": 20}]}},
      "meshes": [{"name": "square", "primitives": [{"attributes": {"POSITION": 0}, "indices": 1, "material": 0}]}],
      "materials": [{"pbrMetallicRoughness": {"baseColorFactor": [0.5, 0.25, 1, 1], "metallicFactor": 0.5, "roughnessFactor": 0.5}}],
      "accessors": [
        {"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3", "min": [0,0,0], "max": [1,1,0]},
        {"bufferView": 1, "componentType": 5123, "count": 6, "type": "SCALAR"},
        {"bufferView": 2, "componentType": 5126, "count": 2, "type": "SCALAR", "min": [0], "max": [1]},
        {"bufferView": 3, "componentType": 5126, "count": 2, "type": "VEC3"}
      ],
      "bufferViews": [
        {"buffer": 0, "byteOffset": 0, "byteLength": 48},
        {"buffer": 0, "byteOffset": 48, "byteLength": 12},
        {"buffer": 0, "byteOffset": 60, "byteLength": 8},
        {"buffer": 0, "byteOffset": 68, "byteLength": 24}
      ],
      "buffers": [{"byteLength": 92}],
      "animations": [{"channels": [{"sampler": 0, "target": {"node": 1, "path": "translation"}}],
                      "samplers": [{"input": 2, "output": 3, "interpolation": "LINEAR"}]}]
    })");
  }
  /// The .gltf text, buffer embedded as a base64 data URI.
  std::string gltf() const {
    json d = doc;
    d["buffers"][0]["uri"] = "data:application/octet-stream;base64," + base64(bin);
    return d.dump();
  }
  /// The .glb bytes: header, JSON chunk (space-padded), BIN chunk (zero-padded).
  std::string glb() const {
    std::string j = doc.dump(), b = bin;
    while (j.size() % 4) j += ' ';
    while (b.size() % 4) b += '\0';
    std::string out;
    append<uint32_t>(out, {0x46546C67u, 2u, uint32_t(12 + 8 + j.size() + 8 + b.size())});
    append<uint32_t>(out, {uint32_t(j.size()), 0x4E4F534Au});
    out += j;
    append<uint32_t>(out, {uint32_t(b.size()), 0x004E4942u});
    return out + b;
  }
  void set_float(size_t offset, float v) { std::memcpy(&bin[offset], &v, 4); }
  void set_u16(size_t offset, uint16_t v) { std::memcpy(&bin[offset], &v, 2); }
};

/// Expects parse_gltf of `data` (as file `name`) to throw exactly "name: what".
void expect_refused(const std::string& label, const std::string& data, const std::string& name,
                    const std::string& what, int camera = -1) {
  std::string msg;
  try {
    parse_gltf(data, name, camera);
  } catch (const Error& e) {
    msg = e.what();
  } catch (const std::exception& e) {
    FAIL_CHECK(label << ": threw a non-clrt exception: " << e.what());
    return;
  }
  CHECK_MESSAGE(msg == name + ": " + what,
                label << ": got \"" << msg << "\", expected \"" << name << ": " << what << "\"");
}

void check_matrix(const std::string& label, const Mat4& got, const Mat4& want, double tol = 1e-12) {
  for (int i = 0; i < 16; ++i)
    CHECK_MESSAGE(std::fabs(got.m[i] - want.m[i]) <= tol, label << ": entry (" << i / 4 << ", " << i % 4
                                                                << ") is " << got.m[i] << ", expected "
                                                                << want.m[i]);
}

/// Runs an exporter command line and requires it to succeed.
void export_with(const std::string& cmd) {
  REQUIRE_MESSAGE(std::system((cmd + " >/dev/null 2>&1").c_str()) == 0, "failed: " << cmd);
}

}  // namespace

TEST_CASE("gltf: nodes, instancing, material, camera and light of a hand-written file") {
  Minimal m;
  if (std::getenv("CLRT_UPDATE_FUZZ_SEEDS")) {
    // The fuzzer's glTF seeds (scripts/sanitize_and_fuzz.sh): byte 4 selects the glTF loader.
    std::string seeds = std::string(CLRT_SOURCE_DIR) + "/tests/fuzz/seeds/";
    for (const auto& [name, data] :
         {std::pair<std::string, std::string>{"gltf_minimal", m.gltf()}, {"gltf_minimal_glb", m.glb()}}) {
      std::ofstream out(seeds + name, std::ios::binary);
      out << '\x04' << data;
    }
  }
  for (const char* kind : {"gltf", "glb"}) {
    INFO(kind);
    SceneDesc s = parse_gltf(std::string(kind) == "gltf" ? m.gltf() : m.glb(), std::string("min.") + kind);
    // One BLAS for the mesh, two instances of it (nodes 1 and 2).
    REQUIRE(s.meshes.size() == 1);
    REQUIRE(s.instances.size() == 2);
    CHECK(s.meshes[0].triangle_count() == 2);
    CHECK(s.meshes[0].indices == std::vector<uint32_t>{0, 1, 2, 2, 1, 3});
    Mat4 root = Mat4::translate({1, 0, 0});
    check_matrix("node 1", s.instances[0].world_from_object,
                 root * Mat4::translate({0, 2, 0}) * Mat4::rotate({0, 0, 1}, 90) * Mat4::scale({2, 2, 2}));
    check_matrix("node 2 (column-major matrix)", s.instances[1].world_from_object,
                 root * Mat4::translate({5, 6, 7}));
    CHECK(s.instances[0].mesh == 0);
    CHECK(s.instances[1].mesh == 0);
    CHECK(s.instances[0].color.x == 0.5);
    CHECK(s.instances[0].color.y == 0.25);
    CHECK(s.instances[0].color.z == 1.0);
    CHECK(s.instances[0].mirror == 0.25);  // metallic 0.5 * (1 - roughness 0.5)
    CHECK(s.camera.eye.x == 0);
    CHECK(s.camera.eye.y == 1);
    CHECK(s.camera.eye.z == 10);
    CHECK(s.camera.target.z == 9);
    CHECK(s.camera.fov_y == doctest::Approx(0.8 * 180 / M_PI).epsilon(1e-15));
    REQUIRE(s.lights.size() == 1);
    CHECK(s.lights[0].type == Light::Type::point);
    CHECK(s.lights[0].position.z == 10);
    CHECK(s.lights[0].intensity.x == 20);
    CHECK(s.lights[0].intensity.y == 10);
    CHECK(s.lights[0].intensity.z == 5);
    CHECK(s.animated());
    CHECK(s.load_note.empty());
  }
}

TEST_CASE("gltf: node animation, LINEAR, STEP and slerp, drives World::set_time") {
  Minimal m;
  SceneDesc s = parse_gltf(m.gltf(), "anim.gltf");
  World world(s);
  Mat4 rest = Mat4::rotate({0, 0, 1}, 90) * Mat4::scale({2, 2, 2});
  for (double t : {0.0, 0.25, 0.5, 1.0, 3.0}) {
    world.set_time(t);
    double y = 2 + 2 * std::min(t, 1.0);  // keys (0, 2, 0) at 0 s and (0, 4, 0) at 1 s, held after
    check_matrix("linear at t=" + std::to_string(t), world.world_from_object(0),
                 Mat4::translate({1, 0, 0}) * Mat4::translate({0, y, 0}) * rest);
    check_matrix("unanimated node at t=" + std::to_string(t), world.world_from_object(1),
                 Mat4::translate({1, 0, 0}) * Mat4::translate({5, 6, 7}));
  }
  m.doc["animations"][0]["samplers"][0]["interpolation"] = "STEP";
  World step(parse_gltf(m.gltf(), "step.gltf"));
  step.set_time(0.75);
  check_matrix("step at t=0.75", step.world_from_object(0), Mat4::translate({1, 2, 0}) * rest);
  step.set_time(1.0);
  check_matrix("step at t=1", step.world_from_object(0), Mat4::translate({1, 4, 0}) * rest);
  // Rotation keys: identity, then 90 degrees about z; the slerp at a quarter is 22.5 degrees.
  Minimal r;
  r.bin.resize(68);
  r.set_float(60, 0), r.set_float(64, 1);
  append<float>(r.bin, {0, 0, 0, 1, 0, 0, float(std::sqrt(0.5)), float(std::sqrt(0.5))});
  r.doc["bufferViews"][3]["byteLength"] = 32;
  r.doc["buffers"][0]["byteLength"] = 100;
  r.doc["accessors"][3]["type"] = "VEC4";
  r.doc["animations"][0]["channels"][0]["target"]["path"] = "rotation";
  World rot(parse_gltf(r.gltf(), "rot.gltf"));
  rot.set_time(0.25);
  check_matrix("slerp at t=0.25", rot.world_from_object(0),
               Mat4::translate({1, 2, 0}) * Mat4::rotate({0, 0, 1}, 22.5) * Mat4::scale({2, 2, 2}), 1e-7);
}

TEST_CASE(
    "gltf: --camera picks a camera, without one the bounds are framed, and ignored features are named") {
  Minimal m;
  m.doc["nodes"].push_back(json::parse(R"({"camera": 0, "translation": [0, 0, -4]})"));
  m.doc["nodes"][0]["children"].push_back(4);
  // Depth-first: node 4 (under node 0) comes before node 3 (the second root).
  CHECK(parse_gltf(m.gltf(), "c.gltf", 0).camera.eye.z == -4);
  CHECK(parse_gltf(m.gltf(), "c.gltf", 1).camera.eye.z == 10);
  CHECK(parse_gltf(m.gltf(), "c.gltf").camera_count == 2);
  expect_refused("--camera 2", m.gltf(), "c.gltf", "camera 2: the scene has 2 perspective cameras (0 .. 1)",
                 2);
  Minimal bare;
  bare.doc["nodes"][3].erase("camera");
  bare.doc["nodes"][3].erase("extensions");
  SceneDesc s = parse_gltf(bare.gltf(), "bare.gltf", 0);
  expect_refused("--camera 1 without cameras", bare.gltf(), "bare.gltf",
                 "camera 1: the scene has no perspective camera (camera 0 frames the bounds)", 1);
  Camera framed = frame_bounds(s.world_bounds());
  CHECK(s.camera.eye.x == framed.eye.x);
  CHECK(s.camera.eye.z == framed.eye.z);
  REQUIRE(s.lights.size() == 1);  // the default light, as for a bare .obj
  CHECK(s.lights[0].position.x == default_light(s.world_bounds()).position.x);
  Minimal extra;
  extra.doc["skins"] = json::parse(R"([{"joints": [1], "inverseBindMatrices": 0}])");
  extra.doc["nodes"][1]["skin"] = 0;
  extra.doc["meshes"][0]["primitives"][0]["targets"] = json::parse(R"([{"POSITION": 0}, {"POSITION": 0}])");
  extra.doc["meshes"][0]["primitives"].push_back(
      json::parse(R"({"attributes": {"POSITION": 0}, "mode": 1})"));
  extra.doc["extensions"]["KHR_lights_punctual"]["lights"][0]["type"] = "spot";
  extra.doc["extensions"]["KHR_lights_punctual"]["lights"][0]["spot"] = json::object();
  extra.doc["extensionsUsed"].push_back("KHR_texture_transform");
  SceneDesc e = parse_gltf(extra.gltf(), "extra.gltf");
  CHECK(
      e.load_note ==
      "extra.gltf: ignored: extension KHR_texture_transform (1), morph targets (2), non-triangle primitives "
      "(points, lines, strips, fans) (1), skins (1), spot light cones (lit as point lights) (1)");
}

TEST_CASE("gltf: bad files are refused naming the file and the glTF path") {
  struct Case {
    const char* label;
    std::function<void(Minimal&)> corrupt;
    std::string what;
  };
  const std::vector<Case> cases = {
      {"index past the vertex count", [](Minimal& m) { m.set_u16(48 + 2 * 4, 9); },
       "meshes[0].primitives[0].indices: index 9 past the vertex count 4"},
      {"accessor past its view", [](Minimal& m) { m.doc["accessors"][0]["count"] = 5; },
       "meshes[0].primitives[0].attributes.POSITION (accessors[0]): 5 elements from byteOffset 0 need 60 "
       "bytes of "
       "bufferViews[0], which has 48"},
      {"accessor offset past its view", [](Minimal& m) { m.doc["accessors"][1]["byteOffset"] = 4; },
       "meshes[0].primitives[0].indices (accessors[1]): 6 elements from byteOffset 4 need 16 bytes of "
       "bufferViews[1], "
       "which has 12"},
      {"view past its buffer", [](Minimal& m) { m.doc["bufferViews"][1]["byteLength"] = 100; },
       "bufferViews[1]: bytes 48 + 100 lie past the end of buffers[0] (92 bytes)"},
      {"stride smaller than the element", [](Minimal& m) { m.doc["bufferViews"][0]["byteStride"] = 4; },
       "bufferViews[0]: byteStride 4 is smaller than the element of 12 bytes of accessors[0]"},
      {"count that overflows", [](Minimal& m) { m.doc["accessors"][0]["count"] = 4294967297ull; },
       "meshes[0].primitives[0].attributes.POSITION (accessors[0]): count 4294967297 is past 2^32"},
      {"offset that overflows",
       [](Minimal& m) { m.doc["accessors"][0]["byteOffset"] = 18446744073709551612ull; },
       "meshes[0].primitives[0].attributes.POSITION (accessors[0]): 4 elements from byteOffset "
       "18446744073709551612 "
       "need more than 2^64 bytes of bufferViews[0], which has 48"},
      {"largest stride and count",
       [](Minimal& m) {
         m.doc["bufferViews"][0]["byteStride"] = 252;
         m.doc["accessors"][0]["count"] = 4294967295ull;
       },
       "meshes[0].primitives[0].attributes.POSITION (accessors[0]): 4294967295 elements from byteOffset 0 "
       "need "
       "1082331758100 bytes of bufferViews[0], which has 48"},
      {"zeros past the file size",
       [](Minimal& m) {
         m.doc["accessors"][0].erase("bufferView");
         m.doc["accessors"][0]["count"] = 4000000000ull;
       },
       "meshes[0].primitives[0].attributes.POSITION (accessors[0]): count 4000000000 without a bufferView is "
       "more "
       "elements than the file has bytes"},
      {"unknown accessor", [](Minimal& m) { m.doc["meshes"][0]["primitives"][0]["indices"] = 7; },
       "primitive indices accessor out of bounds"},  // TinyGLTF's own check
      {"indices not triangles", [](Minimal& m) { m.doc["accessors"][1]["count"] = 5; },
       "meshes[0].primitives[0].indices: 5 corners is not a whole number of triangles"},
      {"NaN position", [](Minimal& m) { m.set_float(4 * 4, std::nanf("")); },
       "meshes[0].primitives[0].attributes.POSITION: element 1 of accessors[0] is not finite"},
      {"infinite key value", [](Minimal& m) { m.set_float(68 + 4 * 4, INFINITY); },
       "animations[0].samplers[0].output: element 1 of accessors[3] is not finite"},
      {"non-increasing key times", [](Minimal& m) { m.set_float(64, 0); },
       "animations[0].samplers[0].input: key times must increase (key 1)"},
      {"positions not float", [](Minimal& m) { m.doc["accessors"][0]["componentType"] = 5123; },
       "meshes[0].primitives[0].attributes.POSITION (accessors[0]): has components of type UNSIGNED_SHORT, "
       "expected FLOAT"},
      {"positions not VEC3", [](Minimal& m) { m.doc["accessors"][0]["type"] = "VEC2"; },
       "meshes[0].primitives[0].attributes.POSITION (accessors[0]): is VEC2, expected VEC3"},
      {"node cycle", [](Minimal& m) { m.doc["nodes"][1]["children"] = json::array({0}); },
       "nodes[0]: is its own ancestor (the node graph has a cycle)"},
      {"node with two parents", [](Minimal& m) { m.doc["nodes"][2]["children"] = json::array({1}); },
       "nodes[1]: has more than one parent (glTF nodes form trees)"},
      {"unknown child", [](Minimal& m) { m.doc["nodes"][0]["children"][1] = 40; },
       "nodes[0].children[1]: node 40 does not exist (the file has 4)"},
      {"singular node",
       [](Minimal& m) {
         m.doc["nodes"][1]["scale"] = json::array({0, 1, 1});
       },
       "nodes[1]: transform is singular or nearly so (condition number inf, limit 1e7)"},
      {"zero quaternion",
       [](Minimal& m) {
         m.doc["nodes"][1]["rotation"] = json::array({0, 0, 0, 0});
       },
       "nodes[1].rotation: is not a rotation (zero quaternion)"},
      {"required extension",
       [](Minimal& m) { m.doc["extensionsRequired"] = json::array({"KHR_draco_mesh_compression"}); },
       "extensionsRequired: KHR_draco_mesh_compression is not supported by clrt"},
      {"sparse accessor",
       [](Minimal& m) {
         m.doc["accessors"][0]["sparse"] = json::parse(
             R"({"count": 1, "indices": {"bufferView": 1, "componentType": 5123}, "values": {"bufferView": 0}})");
       },
       "accessors[0]: sparse accessors are not supported"},
      {"unknown material", [](Minimal& m) { m.doc["meshes"][0]["primitives"][0]["material"] = 3; },
       "meshes[0].primitives[0].material: material 3 does not exist (the file has 1)"},
      {"metallic out of range",
       [](Minimal& m) { m.doc["materials"][0]["pbrMetallicRoughness"]["metallicFactor"] = 2; },
       "materials[0].pbrMetallicRoughness.metallicFactor: must be in 0..1"},
      {"negative colour",
       [](Minimal& m) { m.doc["materials"][0]["pbrMetallicRoughness"]["baseColorFactor"][1] = -1; },
       "materials[0].pbrMetallicRoughness.baseColorFactor: must not be negative"},
      {"bad camera", [](Minimal& m) { m.doc["cameras"][0]["perspective"]["yfov"] = 4; },
       "cameras[0].perspective.yfov: must be in (0, pi)"},
      {"unknown light",
       [](Minimal& m) { m.doc["nodes"][3]["extensions"]["KHR_lights_punctual"]["light"] = 2; },
       "nodes[3].extensions.KHR_lights_punctual.light: light 2 does not exist (the file has 1)"},
      {"animated matrix node",
       [](Minimal& m) { m.doc["animations"][0]["channels"][0]["target"]["node"] = 2; },
       "nodes[2]: is animated but has a matrix (glTF animates TRS nodes only)"},
      {"missing texture image",
       [](Minimal& m) {
         m.doc["images"] = json::parse(R"([{"uri": "missing.png"}])");
         m.doc["textures"] = json::parse(R"([{"source": 0}])");
         m.doc["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"] = json::parse(R"({"index": 0})");
         m.doc["accessors"].push_back(
             json::parse(R"({"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC2"})"));
         m.doc["meshes"][0]["primitives"][0]["attributes"]["TEXCOORD_0"] = 4;
       },
       "images[0].uri: missing.png: No such file or directory"},
  };
  for (const Case& c : cases) {
    Minimal m;
    c.corrupt(m);
    expect_refused(std::string(c.label) + " (.gltf)", m.gltf(), "bad.gltf", c.what);
    expect_refused(std::string(c.label) + " (.glb)", m.glb(), "bad.glb", c.what);
  }
  Minimal m;
  std::string glb = m.glb();
  expect_refused("truncated GLB", glb.substr(0, glb.size() - 10), "t.glb",
                 "GLB header says " + std::to_string(glb.size()) + " bytes, the file has " +
                     std::to_string(glb.size() - 10) + " (truncated?)");
  expect_refused("GLB shorter than its header", glb.substr(0, 16), "t.glb",
                 "GLB file of 16 bytes is shorter than its 20-byte header (truncated?)");
  std::string bad_chunk = glb;
  uint32_t huge = 1u << 30;
  std::memcpy(&bad_chunk[12], &huge, 4);
  expect_refused("bad chunk length", bad_chunk, "c.glb",
                 "GLB chunk 0: length 1073741824 runs past the end of the file (" +
                     std::to_string(glb.size() - 20) + " bytes left)");
  Minimal short_buffer;
  short_buffer.bin.resize(88);  // buffers[0].byteLength says 92
  // TinyGLTF's messages; a data URI in one is shortened.
  expect_refused(
      "buffer shorter than its byteLength (.gltf)", short_buffer.gltf(), "s.gltf",
      "Failed to decode 'uri' : data:application/octet-stream;base64,AAAAAAAAAAAAAAAA... in Buffer");
  expect_refused(
      "buffer shorter than its byteLength (.glb)", short_buffer.glb(), "s.glb",
      "Invalid `byteLength'. Must be equal or less than binary size: `byteLength' = 92, binary size = 88");
  json missing = json::parse(m.gltf());
  missing["buffers"][0]["uri"] = "missing.bin";
  TempDir dir;
  std::string missing_path = dir.write("missing_buffer.gltf", missing.dump());
  std::string msg;
  try {
    load_gltf(missing_path);
  } catch (const Error& e) {
    msg = e.what();
  }
  CHECK_MESSAGE(msg.rfind(missing_path + ": ", 0) == 0, msg);
  CHECK_MESSAGE(msg.find("missing.bin") != std::string::npos, msg);
  CHECK_MESSAGE(msg.find('\n') == std::string::npos, msg);
}

TEST_CASE("gltf: a malformed field clrt reads is refused by its JSON path, never dropped") {
  // TinyGLTF reads a value of the wrong type as if it were absent (a mesh without primitives, a
  // node without its mesh, an accessor without its view) or wraps it; each is refused here, in
  // both .gltf and .glb. `corrupt` edits the file's JSON (in .gltf, with the buffer's uri).
  struct Case {
    const char* label;
    std::function<void(json&)> corrupt;
    std::string what;
  };
  // The square textured by an image in bufferViews[4] (bytes of the buffer, not an image: the
  // cases below are refused before it is read), for the image and texture cases.
  auto textured = [](json& d) {
    d["images"] = json::parse(R"([{"bufferView": 4, "mimeType": "image/png"}])");
    d["textures"] = json::parse(R"([{"source": 0}])");
    d["bufferViews"].push_back(json::parse(R"({"buffer": 0, "byteOffset": 0, "byteLength": 48})"));
    d["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"] = json::parse(R"({"index": 0})");
  };
  const std::string kIndex = " is not an index (0 to 2147483647)";
  const std::vector<Case> cases = {
      {"primitives an object",
       [](json& d) { d["meshes"][0]["primitives"] = d["meshes"][0]["primitives"][0]; },
       "meshes[0].primitives: not an array"},
      {"primitives missing", [](json& d) { d["meshes"][0].erase("primitives"); },
       "meshes[0].primitives: is missing"},
      {"primitives empty", [](json& d) { d["meshes"][0]["primitives"] = json::array(); },
       "meshes[0].primitives: is empty"},
      {"primitive not an object", [](json& d) { d["meshes"][0]["primitives"][0] = 5; },
       "meshes[0].primitives[0]: not an object"},
      {"attributes not an object",
       [](json& d) { d["meshes"][0]["primitives"][0]["attributes"] = json::array({0}); },
       "meshes[0].primitives[0].attributes: not an object"},
      {"attributes missing", [](json& d) { d["meshes"][0]["primitives"][0].erase("attributes"); },
       "meshes[0].primitives[0].attributes: is missing"},
      {"POSITION a string", [](json& d) { d["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = "0"; },
       "meshes[0].primitives[0].attributes.POSITION: not an integer"},
      {"indices a fraction", [](json& d) { d["meshes"][0]["primitives"][0]["indices"] = 1.0; },
       "meshes[0].primitives[0].indices: not an integer"},
      {"material negative", [](json& d) { d["meshes"][0]["primitives"][0]["material"] = -1; },
       "meshes[0].primitives[0].material: -1" + kIndex},
      {"mode a string", [](json& d) { d["meshes"][0]["primitives"][0]["mode"] = "TRIANGLES"; },
       "meshes[0].primitives[0].mode: not an integer"},
      {"meshes an object", [](json& d) { d["meshes"] = d["meshes"][0]; }, "meshes: not an array"},
      {"mesh not an object", [](json& d) { d["meshes"][0] = json::array(); }, "meshes[0]: not an object"},
      {"node mesh a string", [](json& d) { d["nodes"][1]["mesh"] = "0"; }, "nodes[1].mesh: not an integer"},
      {"node mesh past 2^32 (TinyGLTF wraps it to 0)", [](json& d) { d["nodes"][2]["mesh"] = 4294967296ull; },
       "nodes[2].mesh: 4294967296" + kIndex},
      {"children an object",
       [](json& d) {
         d["nodes"][0]["children"] = json{{"a", 1}};
       },
       "nodes[0].children: not an array"},
      {"child a string", [](json& d) { d["nodes"][0]["children"][1] = "2"; },
       "nodes[0].children[1]: not an integer"},
      {"translation with a string", [](json& d) { d["nodes"][1]["translation"][1] = "2"; },
       "nodes[1].translation[1]: not a number"},
      {"scale of two numbers",
       [](json& d) {
         d["nodes"][1]["scale"] = json::array({2, 2});
       },
       "nodes[1].scale: must have 3 numbers"},
      {"rotation an object", [](json& d) { d["nodes"][1]["rotation"] = json::object(); },
       "nodes[1].rotation: not an array"},
      {"matrix and TRS (TinyGLTF drops the TRS)",
       [](json& d) {
         d["nodes"][2]["translation"] = json::array({1, 2, 3});
       },
       "nodes[2]: has both a matrix and translation, rotation or scale"},
      {"node camera a string", [](json& d) { d["nodes"][3]["camera"] = "0"; },
       "nodes[3].camera: not an integer"},
      {"node extensions an array", [](json& d) { d["nodes"][3]["extensions"] = json::array(); },
       "nodes[3].extensions: not an object"},
      {"nodes an object", [](json& d) { d["nodes"] = d["nodes"][0]; }, "nodes: not an array"},
      {"scene nodes a string", [](json& d) { d["scenes"][0]["nodes"] = "0, 3"; },
       "scenes[0].nodes: not an array"},
      {"scene a string", [](json& d) { d["scene"] = "0"; }, "scene: not an integer"},
      {"scenes an object", [](json& d) { d["scenes"] = d["scenes"][0]; }, "scenes: not an array"},
      {"accessor bufferView a string", [](json& d) { d["accessors"][0]["bufferView"] = "0"; },
       "accessors[0].bufferView: not an integer"},
      {"accessor byteOffset negative", [](json& d) { d["accessors"][1]["byteOffset"] = -4; },
       "accessors[1].byteOffset: -4 is negative"},
      {"accessor count missing", [](json& d) { d["accessors"][1].erase("count"); },
       "accessors[1].count: is missing"},
      {"accessor count a fraction", [](json& d) { d["accessors"][1]["count"] = 6.5; },
       "accessors[1].count: not an integer"},
      {"accessor componentType unknown", [](json& d) { d["accessors"][0]["componentType"] = 7; },
       "accessors[0].componentType: 7 is not one of 5120, 5121, 5122, 5123, 5125, 5126"},
      {"accessor type unknown", [](json& d) { d["accessors"][0]["type"] = "VEC5"; },
       "accessors[0].type: 'VEC5' is not SCALAR, VEC2, VEC3, VEC4, MAT2, MAT3 or MAT4"},
      {"accessor type missing", [](json& d) { d["accessors"][0].erase("type"); },
       "accessors[0].type: is missing"},
      {"accessor normalized a string", [](json& d) { d["accessors"][0]["normalized"] = "false"; },
       "accessors[0].normalized: not a boolean"},
      {"accessors an object", [](json& d) { d["accessors"] = d["accessors"][0]; }, "accessors: not an array"},
      {"view buffer a string", [](json& d) { d["bufferViews"][0]["buffer"] = "0"; },
       "bufferViews[0].buffer: not an integer"},
      {"view byteOffset a fraction", [](json& d) { d["bufferViews"][1]["byteOffset"] = 48.0; },
       "bufferViews[1].byteOffset: not an integer"},
      {"view byteLength missing", [](json& d) { d["bufferViews"][0].erase("byteLength"); },
       "bufferViews[0].byteLength: is missing"},
      {"view byteStride not a multiple of 4", [](json& d) { d["bufferViews"][0]["byteStride"] = 6; },
       "bufferViews[0].byteStride: 6 is not a multiple of 4 from 4 to 252"},
      {"view not an object", [](json& d) { d["bufferViews"][3] = "68..92"; },
       "bufferViews[3]: not an object"},
      {"bufferViews an object", [](json& d) { d["bufferViews"] = d["bufferViews"][0]; },
       "bufferViews: not an array"},
      {"buffer byteLength a string", [](json& d) { d["buffers"][0]["byteLength"] = "92"; },
       "buffers[0].byteLength: not an integer"},
      {"buffers an object", [](json& d) { d["buffers"] = d["buffers"][0]; }, "buffers: not an array"},
      {"buffer uri a number", [](json& d) { d["buffers"][0]["uri"] = 5; }, "buffers[0].uri: not a string"},
      {"material pbr an array", [](json& d) { d["materials"][0]["pbrMetallicRoughness"] = json::array(); },
       "materials[0].pbrMetallicRoughness: not an object"},
      {"metallic a string",
       [](json& d) { d["materials"][0]["pbrMetallicRoughness"]["metallicFactor"] = "0.5"; },
       "materials[0].pbrMetallicRoughness.metallicFactor: not a number"},
      {"base colour of 3 numbers",
       [](json& d) {
         d["materials"][0]["pbrMetallicRoughness"]["baseColorFactor"] = json::array({1, 1, 1});
       },
       "materials[0].pbrMetallicRoughness.baseColorFactor: must have 4 numbers"},
      {"base colour texture index a string",
       [&](json& d) {
         textured(d);
         d["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"]["index"] = "0";
       },
       "materials[0].pbrMetallicRoughness.baseColorTexture.index: not an integer"},
      {"base colour texture a number",
       [](json& d) { d["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"] = 0; },
       "materials[0].pbrMetallicRoughness.baseColorTexture: not an object"},
      {"materials an object", [](json& d) { d["materials"] = d["materials"][0]; }, "materials: not an array"},
      {"texture source a string",
       [&](json& d) {
         textured(d);
         d["textures"][0]["source"] = "0";
       },
       "textures[0].source: not an integer"},
      {"image bufferView a string",
       [&](json& d) {
         textured(d);
         d["images"][0]["bufferView"] = "4";
       },
       "images[0].bufferView: not an integer"},
      {"image uri a number",
       [&](json& d) {
         textured(d);
         d["images"][0] = json{{"uri", 5}};
       },
       "images[0].uri: not a string"},
      {"image without data",
       [&](json& d) {
         textured(d);
         d["images"][0].erase("bufferView");
       },
       "images[0]: has neither a uri nor a bufferView"},
      {"images an object",
       [&](json& d) {
         textured(d);
         d["images"] = d["images"][0];
       },
       "images: not an array"},
      {"camera yfov a string", [](json& d) { d["cameras"][0]["perspective"]["yfov"] = "0.8"; },
       "cameras[0].perspective.yfov: not a number"},
      {"camera without its perspective", [](json& d) { d["cameras"][0].erase("perspective"); },
       "cameras[0].perspective: is missing"},
      {"camera type unknown", [](json& d) { d["cameras"][0]["type"] = "fisheye"; },
       "cameras[0].type: 'fisheye' is not perspective or orthographic"},
      {"channel target node a string",
       [](json& d) { d["animations"][0]["channels"][0]["target"]["node"] = "1"; },
       "animations[0].channels[0].target.node: not an integer"},
      {"channel without sampler", [](json& d) { d["animations"][0]["channels"][0].erase("sampler"); },
       "animations[0].channels[0].sampler: is missing"},
      {"channels an object",
       [](json& d) { d["animations"][0]["channels"] = d["animations"][0]["channels"][0]; },
       "animations[0].channels: not an array"},
      {"sampler input a string", [](json& d) { d["animations"][0]["samplers"][0]["input"] = "2"; },
       "animations[0].samplers[0].input: not an integer"},
      {"lights an object",
       [](json& d) {
         json& l = d["extensions"]["KHR_lights_punctual"]["lights"];
         l = l[0];
       },
       "extensions.KHR_lights_punctual.lights: not an array"},
      {"light intensity a string",
       [](json& d) { d["extensions"]["KHR_lights_punctual"]["lights"][0]["intensity"] = "20"; },
       "extensions.KHR_lights_punctual.lights[0].intensity: not a number"},
      {"extensions an array", [](json& d) { d["extensions"] = json::array(); }, "extensions: not an object"},
      {"extensionsRequired a string", [](json& d) { d["extensionsRequired"] = "KHR_draco_mesh_compression"; },
       "extensionsRequired: not an array"},
      {"extensionsRequired with a number", [](json& d) { d["extensionsRequired"] = json::array({5}); },
       "extensionsRequired[0]: not a string"},
  };
  for (const Case& c : cases) {
    Minimal m;
    json text = json::parse(m.gltf());
    c.corrupt(text);
    expect_refused(std::string(c.label) + " (.gltf)", text.dump(), "bad.gltf", c.what);
    c.corrupt(m.doc);
    expect_refused(std::string(c.label) + " (.glb)", m.glb(), "bad.glb", c.what);
  }
  // Without a uri TinyGLTF gives a buffer the GLB's BIN chunk: only buffers[0] may have none.
  Minimal two;
  two.doc["buffers"].push_back(json{{"byteLength", 4}});
  expect_refused("second GLB buffer without uri", two.glb(), "two.glb",
                 "buffers[1].uri: is missing (only the first buffer of a GLB file is its BIN chunk)");
  json no_uri = Minimal().doc;
  expect_refused("glTF buffer without uri", no_uri.dump(), "no_uri.gltf",
                 "buffers[0].uri: is missing (only a GLB file has a buffer without one)");
  if (std::getenv("CLRT_UPDATE_FUZZ_SEEDS")) {
    // GLB seeds beside the corpus's .gltf ones (scripts/sanitize_and_fuzz.sh).
    Minimal object;
    object.doc["meshes"][0]["primitives"] = object.doc["meshes"][0]["primitives"][0];
    std::string seeds = std::string(CLRT_SOURCE_DIR) + "/tests/fuzz/seeds/";
    for (const auto& [name, data] :
         {std::pair<std::string, std::string>{"gltf_primitives_object_glb", object.glb()},
          {"gltf_second_buffer_glb", two.glb()}}) {
      std::ofstream out(seeds + name, std::ios::binary);
      out << '\x04' << data;
    }
  }
}

TEST_CASE("gltf: a bad value in a field clrt does not read loads, with the same load note") {
  Minimal plain;
  plain.doc["extensionsUsed"].push_back("KHR_texture_transform");
  std::string note = parse_gltf(plain.gltf(), "odd.gltf").load_note;
  CHECK(note == "odd.gltf: ignored: extension KHR_texture_transform (1)");
  Minimal odd = plain;
  odd.doc["meshes"][0]["name"] = 5;
  odd.doc["nodes"][0]["name"] = json::array();
  odd.doc["accessors"][0]["min"] = "zero";
  odd.doc["bufferViews"][0]["target"] = "ARRAY_BUFFER";
  odd.doc["asset"]["generator"] = 7;
  odd.doc["materials"][0]["doubleSided"] = "yes";
  odd.doc["samplers"] = json::parse(R"([{"magFilter": "linear"}])");
  for (const char* kind : {"gltf", "glb"}) {
    INFO(kind);
    SceneDesc s = parse_gltf(std::string(kind) == "gltf" ? odd.gltf() : odd.glb(), "odd.gltf");
    CHECK(s.instances.size() == 2);
    CHECK(s.meshes[0].triangle_count() == 2);
    CHECK(s.load_note == note);
  }
}

TEST_CASE("gltf: a file that declares meshes and draws no triangle is refused") {
  Minimal lines;
  lines.doc["meshes"][0]["primitives"][0]["mode"] = 1;
  Minimal strips = lines;
  strips.doc["meshes"][0]["primitives"].push_back(
      json::parse(R"({"attributes": {"POSITION": 0}, "indices": 1, "mode": 5})"));
  const std::string no_triangles =
      "meshes: no triangles in the file's 1 mesh (clrt draws triangle lists; points, lines, strips and fans "
      "are left out)";
  Minimal unplaced;
  unplaced.doc["scenes"][0]["nodes"] = json::array({3});
  Minimal no_scene = unplaced;
  no_scene.doc.erase("scenes");
  no_scene.doc.erase("scene");
  no_scene.doc["nodes"][0].erase("children");
  no_scene.doc["nodes"][1].erase("mesh");
  no_scene.doc["nodes"][2].erase("mesh");
  for (const char* kind : {"gltf", "glb"}) {
    INFO(kind);
    bool glb = std::string(kind) == "glb";
    std::string name = std::string("empty.") + kind;
    expect_refused("lines only", glb ? lines.glb() : lines.gltf(), name, no_triangles);
    expect_refused("lines and strips", glb ? strips.glb() : strips.gltf(), name, no_triangles);
    expect_refused("a mesh no node of the scene draws", glb ? unplaced.glb() : unplaced.gltf(), name,
                   "scenes[0]: no node draws a mesh with triangles (the file has 1 mesh)");
    expect_refused("a mesh no node draws, without scenes", glb ? no_scene.glb() : no_scene.gltf(), name,
                   "nodes: no node draws a mesh with triangles (the file has 1 mesh)");
  }
  // A file without meshes (a camera rig, say) still loads, empty.
  Minimal rig;
  rig.doc.erase("meshes");
  rig.doc["nodes"][1].erase("mesh");
  rig.doc["nodes"][2].erase("mesh");
  CHECK(parse_gltf(rig.gltf(), "rig.gltf").instances.empty());
}

TEST_CASE("gltf: assimp and gltfpack exports of the OBJ meshes trace and render as their sources" * doctest::test_suite("opencl")) {
  // Two other implementations write the glTF: assimp (.gltf and .glb) and meshoptimizer's
  // gltfpack (.glb, -noq: float attributes; it reorders triangles and vertices for the GPU's
  // caches). The OBJ source, loaded by the OBJ path, is the oracle. Sources: two scanned meshes
  // and the committed textured box and ground.
  const std::string assets = CLRT_ASSET_DIR;
  // Second: whether the OBJ has only triangles. assimp triangulates the box's quads itself, so
  // a ray may meet the other triangle of a planar quad there.
  const std::vector<std::pair<std::string, bool>> sources = {{test::cached_mesh("bunny.obj"), true},
                                                             {test::cached_mesh("armadillo.obj"), true},
                                                             {assets + "/textured_box.obj", false},
                                                             {assets + "/ground.obj", true}};
  TempDir dir("clrt_gltf");
  std::filesystem::copy_file(assets + "/checker.png", dir.path() + "/checker.png");
  for (const auto& [obj_path, triangles_only] : sources) {
    std::string stem = std::filesystem::path(obj_path).stem();
    SceneDesc obj = load_scene(obj_path);
    World obj_world(obj);
    std::vector<RtRay> rays = camera_rays(obj, 320, 180);
    HostTracer host;
    host.set_scene(obj_world.buffers());
    std::vector<RtHit> want;
    host.closest(rays, want);
    RenderOptions ro;
    ro.width = 160, ro.height = 90;
    RenderStats st;
    for (const char* exporter : {"assimp.gltf", "assimp.glb", "gltfpack.glb"}) {
      std::string tool = exporter, out = dir.path() + "/" + stem + "_" + tool;
      INFO(out);
      bool assimp = tool.rfind("assimp", 0) == 0;
      if (assimp)
        export_with("assimp export " + test::quote(obj_path) + " " + test::quote(out) + " -f " +
                    (ends_with(tool, ".gltf") ? "gltf2" : "glb2"));
      else
        export_with("gltfpack -noq -i " + test::quote(obj_path) + " -o " + test::quote(out));
      SceneDesc g = load_gltf(out);
      // assimp writes the specular-glossiness extension beside the metallic-roughness values.
      CHECK(g.load_note ==
            (assimp ? out + ": ignored: extension KHR_materials_pbrSpecularGlossiness (1)" : ""));
      CHECK(g.unique_triangle_count() == obj.unique_triangle_count());
      CHECK(g.instanced_triangle_count() == obj.instanced_triangle_count());
      World g_world(g);
      host.set_scene(g_world.buffers());
      std::vector<RtHit> got;
      host.closest(rays, got);
      size_t differ = 0, hits = 0, not_identical = 0;
      double max_rel = 0;
      for (size_t i = 0; i < rays.size(); ++i) {
        bool a = want[i].instance_id != RT_INVALID, b = got[i].instance_id != RT_INVALID;
        hits += a;
        not_identical += std::memcmp(&want[i], &got[i], sizeof(RtHit)) != 0;
        if (a != b) {
          ++differ;
          continue;
        }
        if (a) max_rel = std::max(max_rel, double(std::fabs(got[i].t - want[i].t)) / double(want[i].t));
      }
      // Materials aside (clrt gives OBJ instances colour 0.8; assimp writes its own factors), the
      // images must agree: the OBJ scene rendered with the glTF's colours is the reference.
      SceneDesc obj_coloured = obj;
      for (Instance& i : obj_coloured.instances)
        i.color = g.instances[0].color, i.mirror = g.instances[0].mirror;
      World oc(obj_coloured);
      host.set_scene(oc.buffers());
      Image ref = render(oc, host, ro, st);
      host.set_scene(g_world.buffers());
      Image img = render(g_world, host, ro, st);
      double p = psnr(ref, img);
      MESSAGE(out << ": " << hits << " of " << rays.size() << " camera rays hit, " << differ
                  << " differ in hit/miss, " << not_identical << " in any bit, max relative t difference "
                  << max_rel << "; render PSNR " << p << " dB");
      CHECK(differ == 0);
      // assimp writes the OBJ's float vertices unchanged and keeps the triangle order: the same
      // triangles give bit-identical hits (t, u, v, ids). Another diagonal of a planar quad, or
      // gltfpack's reordering (another BVH, so another of two triangles at a shared edge) may
      // round t differently in its last bits: 4 float ulps.
      if (triangles_only && assimp) CHECK(not_identical == 0);
      CHECK(max_rel <= 4 * 1.2e-7);
      // Identical up to those rounding differences (an 8-bit step off in one channel value of
      // the 160x90 image is 88 dB).
      CHECK(p >= 80);
    }
  }
}

TEST_CASE("gltf: the command line refuses bad glTF in one line, exit 1, writing nothing") {
  TempDir dir("clrt_gltf_cli");
  const float ray[8] = {0.5f, 0.5f, 5, 0, 0, 0, -1, 1e30f};
  std::string rays = dir.write("rays.bin", std::string(reinterpret_cast<const char*>(ray), sizeof ray));
  std::vector<std::pair<std::string, std::string>> files;  // path, what the line must say
  Minimal index;
  index.set_u16(48 + 2 * 4, 9);
  files.emplace_back(dir.write("index.gltf", index.gltf()),
                     "meshes[0].primitives[0].indices: index 9 past the vertex count 4");
  Minimal cycle;
  cycle.doc["nodes"][1]["children"] = json::array({0});
  files.emplace_back(dir.write("cycle.glb", cycle.glb()), "nodes[0]: is its own ancestor");
  std::string glb = Minimal().glb();
  files.emplace_back(dir.write("truncated.glb", glb.substr(0, glb.size() / 2)), "(truncated?)");
  json missing = json::parse(Minimal().gltf());
  missing["buffers"][0]["uri"] = "missing.bin";
  files.emplace_back(dir.write("missing.gltf", missing.dump()), "missing.bin");
  for (const auto& file : files) {
    // (Named copies: clang 14 cannot capture structured bindings in doctest's message lambdas.)
    const std::string& path = file.first;
    const std::string& what = file.second;
    std::string png = dir.path() + "/out.png", hits = dir.path() + "/hits.bin",
                out_rays = dir.path() + "/r.bin";
    test::check_refused(test::run(dir, {"info", path}), path, {what});
    test::check_refused(
        test::run(dir, {"render", path, "-o", png, "--width", "8", "--height", "8", "--device", "host"}),
        path, {what});
    test::check_refused(test::run(dir, {"trace", path, "--rays", rays, "--hits", hits, "--device", "host"}),
                        path, {what});
    test::check_refused(test::run(dir, {"rays", path, "-o", out_rays}), path, {what});
    test::check_refused(test::run(dir, {"build", path, "-o", dir.path() + "/s.clrt"}), path, {what});
    for (const char* out : {"out.png", "hits.bin", "r.bin", "s.clrt"})
      CHECK_MESSAGE(!std::filesystem::exists(dir.path() + "/" + out), path << " left " << out << " behind");
  }
}

TEST_CASE("gltf: render --camera and --frames on a glTF scene, and .clrt refuses what it cannot hold") {
  TempDir dir("clrt_gltf_cli");
  Minimal m;
  m.doc["nodes"].push_back(json::parse(R"({"camera": 0, "translation": [0.5, 2.5, 6]})"));
  m.doc["scenes"][0]["nodes"].push_back(4);
  std::string scene = dir.write("anim.gltf", m.gltf());
  // Camera 1 (node 4) sees the squares from another place than camera 0: other rays.
  test::Result r0 =
      test::run(dir, {"rays", scene, "-o", dir.path() + "/c0.bin", "--width", "4", "--height", "4"});
  test::Result r1 = test::run(
      dir, {"rays", scene, "--camera", "1", "-o", dir.path() + "/c1.bin", "--width", "4", "--height", "4"});
  REQUIRE_MESSAGE(r0.status == 0, r0.err);
  REQUIRE_MESSAGE(r1.status == 0, r1.err);
  std::string c0 = test::slurp(dir.path() + "/c0.bin"), c1 = test::slurp(dir.path() + "/c1.bin");
  float origin[3];
  std::memcpy(origin, c1.data(), sizeof origin);
  CHECK(c0 != c1);
  CHECK(origin[0] == 0.5f);
  CHECK(origin[1] == 2.5f);
  CHECK(origin[2] == 6.0f);
  test::check_refused(test::run(dir, {"rays", scene, "--camera", "2", "-o", dir.path() + "/c2.bin"}), scene,
                      {"--camera 2: the scene has 2 perspective cameras (0 .. 1)"});
  // The animation moves node 1's square up by 2 over the first second: frames 0 and 24 differ.
  test::Result f = test::run(dir, {"render", scene, "--frames", "0:25", "-o", dir.path() + "/f_%02d.png",
                                   "--width", "32", "--height", "24", "--device", "host"});
  REQUIRE_MESSAGE(f.status == 0, f.err);
  CHECK(test::slurp(dir.path() + "/f_00.png") != test::slurp(dir.path() + "/f_24.png"));
  CHECK(test::slurp(dir.path() + "/f_24.png") != test::slurp(dir.path() + "/f_23.png"));
  test::check_refused(test::run(dir, {"build", scene, "-o", dir.path() + "/a.clrt"}), scene,
                      {"glTF node animation cannot be stored in a .clrt file"});
  CHECK(!std::filesystem::exists(dir.path() + "/a.clrt"));
  // Without the animation it builds, and the .clrt gives the glTF's camera rays.
  m.doc.erase("animations");
  std::string still = dir.write("still.gltf", m.gltf());
  test::Result b = test::run(dir, {"build", still, "-o", dir.path() + "/s.clrt"});
  REQUIRE_MESSAGE(b.status == 0, b.err);
  test::Result rs = test::run(
      dir, {"rays", dir.path() + "/s.clrt", "-o", dir.path() + "/s.bin", "--width", "4", "--height", "4"});
  REQUIRE_MESSAGE(rs.status == 0, rs.err);
  CHECK(test::slurp(dir.path() + "/s.bin") == c0);
}

TEST_CASE("gltf: an embedded base colour texture (data URI, GLB bufferView) renders as the same image file" * doctest::test_suite("opencl")) {
  const std::string png = test::slurp(std::string(CLRT_ASSET_DIR) + "/checker.png");
  TempDir dir("clrt_gltf_tex");
  dir.write("checker.png", png);
  // The square with texture coordinates (reusing the positions' x, y as u, v through a stride).
  auto textured = [](Minimal& m, const json& image) {
    m.doc["images"] = json::array({image});
    m.doc["textures"] = json::parse(R"([{"source": 0, "sampler": 0}])");
    m.doc["samplers"] = json::parse(R"([{"wrapS": 10497, "wrapT": 10497}])");
    m.doc["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"] = json::parse(R"({"index": 0})");
    m.doc["materials"][0]["pbrMetallicRoughness"]["metallicFactor"] = 0;
    m.doc["bufferViews"].push_back(
        json::parse(R"({"buffer": 0, "byteOffset": 0, "byteLength": 48, "byteStride": 12})"));
    m.doc["accessors"].push_back(
        json::parse(R"({"bufferView": 4, "componentType": 5126, "count": 4, "type": "VEC2"})"));
    m.doc["meshes"][0]["primitives"][0]["attributes"]["TEXCOORD_0"] = 4;
    m.doc.erase("animations");
  };
  Minimal file, uri, view;
  textured(file, json{{"uri", "checker.png"}});
  textured(uri, json{{"uri", "data:image/png;base64," + base64(png)}});
  textured(view, json{{"bufferView", 5}, {"mimeType", "image/png"}});
  view.doc["bufferViews"].push_back(json{{"buffer", 0}, {"byteOffset", 92}, {"byteLength", png.size()}});
  view.bin += png;
  view.doc["buffers"][0]["byteLength"] = view.bin.size();
  SceneDesc ref = load_gltf(dir.write("file.gltf", file.gltf()));
  CHECK(ref.meshes[0].diffuse_texture == dir.path() + "/checker.png");
  CHECK(!ref.meshes[0].texture_data);
  // u, v = x, y: glTF's v runs down the image, clrt's up, so the corners' v are flipped.
  CHECK(ref.meshes[0].corner_uvs[1] == 1.0f);
  CHECK(ref.meshes[0].corner_uvs[5] == 0.0f);
  RenderOptions ro;
  ro.width = 64, ro.height = 48;
  RenderStats st;
  HostTracer host;
  World ref_world(ref);
  Image want = render(ref_world, host, ro, st);
  Minimal plain;
  textured(plain, json{{"uri", "checker.png"}});
  plain.doc["materials"][0]["pbrMetallicRoughness"].erase("baseColorTexture");
  World plain_world(load_gltf(dir.write("plain.gltf", plain.gltf())));
  CHECK_MESSAGE(render(plain_world, host, ro, st).rgb != want.rgb,
                "the texture does not show in the reference render");
  for (const auto& entry :
       {std::pair<std::string, std::string>{"uri.gltf", uri.gltf()}, {"view.glb", view.glb()}}) {
    const std::string& name = entry.first;
    const std::string& data = entry.second;
    SceneDesc s = load_gltf(dir.write(name, data));
    REQUIRE(s.meshes[0].texture_data);
    CHECK(*s.meshes[0].texture_data == png);
    CHECK(s.meshes[0].diffuse_texture == dir.path() + "/" + name + "#images[0]");
    World w(s);
    Image got = render(w, host, ro, st);
    CHECK_MESSAGE(got.rgb == want.rgb,
                  name << ": differs from the render with the image file; PSNR " << psnr(got, want));
    test::check_refused(test::run(dir, {"build", dir.path() + "/" + name, "-o", dir.path() + "/t.clrt"}),
                        name, {"is embedded in the file; a .clrt file stores textures by path only"});
  }
  Minimal bad_view = view;
  bad_view.doc["bufferViews"][5]["byteLength"] = 100000;
  expect_refused("image view past its buffer", bad_view.glb(), "bad_view.glb",
                 "images[0]: bufferViews[5] lies past the end of buffers[0]");
  if (std::getenv("CLRT_UPDATE_FUZZ_SEEDS")) {
    std::ofstream out(std::string(CLRT_SOURCE_DIR) + "/tests/fuzz/seeds/gltf_image_view_glb",
                      std::ios::binary);
    out << '\x04' << view.glb();
  }
  Minimal bad_image;
  textured(bad_image, json{{"uri", "data:image/png;base64," + base64("not a png")}});
  std::string msg;
  try {
    parse_gltf(bad_image.gltf(), "bad_image.gltf");
  } catch (const Error& e) {
    msg = e.what();
  }
  CHECK(msg == "bad_image.gltf: images[0]: cannot read the image: unknown image type");
}
