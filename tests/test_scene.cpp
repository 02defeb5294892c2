// The scene format and the OBJ loader: valid scenes parse to the documented values, and every
// kind of bad input is refused with one line naming the file, the key or line, and the problem.
#include <doctest/doctest.h>
#include <stdlib.h>
#include <sys/stat.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <random>
#include <string>
#include <typeinfo>
#include <vector>

#include "core/error.h"
#include "core/file_util.h"
#include "cli_util.h"
#include "oracle.h"
#include "scene/scene.h"

using namespace clrt;
using clrt::test::TempDir;
using namespace std::string_literals;

namespace {

/// Four vertices of the unit square in z = 0; the OBJ snippets below add faces to them.
const std::string kSquare = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\n";
const std::string kTriangle = kSquare + "f 1 2 3\n";

/// Runs f and checks that it throws clrt::Error with a one-line message containing every part;
/// `label` names the input in the failure message.
void expect_error(const std::string& label, const std::function<void()>& f,
                  const std::vector<std::string>& parts) {
  std::string msg;
  try {
    f();
  } catch (const Error& e) {
    msg = e.what();
  } catch (const std::exception& e) {
    FAIL_CHECK(label << ": threw a " << std::string(typeid(e).name())
                     << " instead of clrt::Error: " << std::string(e.what()));
    return;
  }
  std::string wanted;
  for (const std::string& p : parts) wanted += " '" + p + "'";
  if (msg.empty()) {
    FAIL_CHECK(label << ": accepted; expected an error containing" << wanted);
    return;
  }
  for (const std::string& p : parts)
    CHECK_MESSAGE(msg.find(p) != std::string::npos,
                  label << ": error \"" << msg << "\" does not contain '" << p << "'");
  CHECK_MESSAGE(msg.find('\n') == std::string::npos, label << ": error is not one line: \"" << msg << "\"");
}

/// Scene text with one triangle mesh "tri" (tri.obj next to the scene) and the given members.
std::string with_tri(const std::string& members) {
  return R"({"meshes": [{"name": "tri", "file": "tri.obj"}], )" + members + "}";
}

void check_matrix(const std::string& label, const Mat4& got, const std::array<double, 16>& want) {
  for (int i = 0; i < 16; ++i)
    CHECK_MESSAGE(std::fabs(got.m[i] - want[i]) <= 1e-12, label << ": entry (" << i / 4 << ", " << i % 4
                                                                << ") is " << got.m[i] << ", expected "
                                                                << want[i]);
}

void check_vec(const std::string& label, const Vec3d& got, const Vec3d& want, double tol = 1e-12) {
  CHECK_MESSAGE(length(got - want) <= tol, label << ": (" << got.x << ", " << got.y << ", " << got.z
                                                 << "), expected (" << want.x << ", " << want.y << ", "
                                                 << want.z << ")");
}

}  // namespace

TEST_CASE("scene: instance transforms are T*R*S, or the matrix as given") {
  TempDir dir("clrt_test_scene");
  dir.write("tri.obj", kTriangle);
  std::string scene_path = dir.path() + "/scene.json";
  SceneDesc s = parse_scene(with_tri(R"("instances": [
      {"mesh": "tri", "translate": [1, 2, 3], "rotate": [0, 0, 1, 90], "scale": [2, 3, 4]},
      {"mesh": "tri", "rotate": [0, 2, 0, 90], "scale": 2},
      {"mesh": "tri", "matrix": [0, 1, 0, 5,  -1, 0, 0, 6,  0, 0, 2, 7,  0, 0, 0, 1]},
      {"mesh": "tri"}])"),
                        scene_path);
  REQUIRE(s.instances.size() == 4);
  // Rz(90) = [0 -1 0; 1 0 0; 0 0 1]; times diag(2, 3, 4); translation in the last column.
  check_matrix("instance 0 (T R S)", s.instances[0].world_from_object,
               {0, -3, 0, 1, 2, 0, 0, 2, 0, 0, 4, 3, 0, 0, 0, 1});
  check_vec("instance 0 applied to (1, 0, 0)", s.instances[0].world_from_object.point({1, 0, 0}), {1, 4, 3});
  // The axis is normalised: Ry(90) = [0 0 1; 0 1 0; -1 0 0], times the uniform scale 2.
  check_matrix("instance 1 (R S, axis not unit)", s.instances[1].world_from_object,
               {0, 0, 2, 0, 0, 2, 0, 0, -2, 0, 0, 0, 0, 0, 0, 1});
  check_matrix("instance 2 (matrix, row-major)", s.instances[2].world_from_object,
               {0, 1, 0, 5, -1, 0, 0, 6, 0, 0, 2, 7, 0, 0, 0, 1});
  check_matrix("instance 3 (no transform)", s.instances[3].world_from_object,
               {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1});
  for (const Instance& i : s.instances) CHECK(i.mesh == 0);
}

TEST_CASE("scene: mesh paths are relative to the scene file and absolute ones are kept") {
  TempDir dir("clrt_test_scene");
  std::string mesh = dir.write("meshes/tri.obj", kTriangle);
  dir.write("other/abs.obj", kSquare + "f 1 2 3 4\n");
  std::string abs = dir.path() + "/other/abs.obj";
  std::string scene_path = dir.write("scenes/s.json", "");
  SceneDesc s = parse_scene(R"({"meshes": [{"name": "a", "file": "../meshes/tri.obj"},
                                       {"name": "b", "file": ")" +
                            abs + R"("}],
                            "instances": [{"mesh": "b"}, {"mesh": "a"}]})",
                        scene_path);
  REQUIRE(s.meshes.size() == 2);
  CHECK(s.path == scene_path);
  CHECK(s.meshes[0].file == dir.path() + "/scenes/../meshes/tri.obj");
  CHECK(s.meshes[0].name == "a");
  CHECK(s.meshes[0].triangle_count() == 1);
  CHECK(s.meshes[1].file == abs);
  CHECK_MESSAGE(s.meshes[1].triangle_count() == 2,
                "the quad of " << abs << " gives " << s.meshes[1].triangle_count() << " triangles");
  REQUIRE(s.instances.size() == 2);
  CHECK(s.instances[0].mesh == 1);
  CHECK(s.instances[1].mesh == 0);
}

TEST_CASE("scene: frame patterns resolve like mesh paths, with '%' in the directory kept literal") {
  TempDir dir("clrt_test_scene");
  dir.write("100%/tri.obj", kTriangle);
  std::string scene_path = dir.path() + "/100%/s.json";
  SceneDesc s = parse_scene(R"({"meshes": [{"name": "tri", "file": "tri.obj", "frames": "f_%03d.obj"}],
                            "instances": [{"mesh": "tri"}]})",
                        scene_path);
  REQUIRE(s.frame_patterns.size() == 1);
  char buf[4096];
  std::snprintf(buf, sizeof buf, s.frame_patterns[0].c_str(), 7);
  CHECK(std::string(buf) == dir.path() + "/100%/f_007.obj");
  CHECK(s.animated());
}

TEST_CASE("scene: defaults") {
  TempDir dir("clrt_test_scene");
  dir.write("tri.obj", kTriangle);
  SceneDesc s = parse_scene(with_tri(R"("instances": [{"mesh": "tri", "translate": [0, 0, -3]}])"),
                        dir.path() + "/s.json");
  REQUIRE(s.instances.size() == 1);
  const Instance& i = s.instances[0];
  check_vec("default color", i.color, {0.8, 0.8, 0.8});
  CHECK(i.mirror == 0);
  CHECK(!i.motion.active());
  CHECK(!s.animated());
  CHECK(s.lights.empty());
  CHECK(s.fps == 24);
  check_vec("default sky top", s.sky_top, {0.55, 0.7, 0.95});
  check_vec("default sky bottom", s.sky_bottom, {0.95, 0.95, 0.95});
  Camera framed = frame_bounds(s.world_bounds());
  check_vec("camera without 'camera' frames the bounds: eye", s.camera.eye, framed.eye);
  check_vec("camera without 'camera' frames the bounds: target", s.camera.target, framed.target);
  check_vec("framing target is the bounds' centre", s.camera.target, {0.5, 0.5, -3}, 1e-6);
  CHECK(s.camera.fov_y == 45);
  CHECK(s.frame_patterns == std::vector<std::string>{""});
}

TEST_CASE("scene: camera, lights, sky, colours and fps as given") {
  TempDir dir("clrt_test_scene");
  dir.write("tri.obj", kTriangle);
  SceneDesc s = parse_scene(with_tri(R"("instances": [{"mesh": "tri", "color": [0.1, 0.2, 0.3], "mirror": 0.5}],
      "camera": {"eye": [0, 1, 9], "target": [0, 1, 0], "up": [0, 1, 0], "fov_y": 30},
      "lights": [{"type": "point", "position": [1, 2, 3], "intensity": [10, 20, 30]},
                 {"type": "directional", "direction": [0, -2, 0]},
                 {"position": [4, 5, 6]}],
      "sky": {"top": [0, 0, 1], "bottom": [1, 1, 1]},
      "fps": 30)"),
                        dir.path() + "/s.json");
  check_vec("color", s.instances[0].color, {0.1, 0.2, 0.3});
  CHECK(s.instances[0].mirror == 0.5);
  check_vec("camera eye", s.camera.eye, {0, 1, 9});
  check_vec("camera target", s.camera.target, {0, 1, 0});
  CHECK(s.camera.fov_y == 30);
  REQUIRE(s.lights.size() == 3);
  CHECK(s.lights[0].type == Light::Type::point);
  check_vec("point light position", s.lights[0].position, {1, 2, 3});
  check_vec("point light intensity", s.lights[0].intensity, {10, 20, 30});
  CHECK(s.lights[1].type == Light::Type::directional);
  check_vec("directional light direction is normalised", s.lights[1].direction, {0, -1, 0});
  check_vec("default intensity", s.lights[1].intensity, {1, 1, 1});
  CHECK_MESSAGE(s.lights[2].type == Light::Type::point, "a light without 'type' is a point light");
  check_vec("sky top", s.sky_top, {0, 0, 1});
  CHECK(s.fps == 30);
}

TEST_CASE("scene: motion spins about the object origin, then bounces") {
  TempDir dir("clrt_test_scene");
  dir.write("tri.obj", kTriangle);
  SceneDesc s = parse_scene(with_tri(R"("instances": [{"mesh": "tri", "translate": [5, 0, 0],
      "motion": {"spin": [0, 1, 0, 90], "bounce": [0, 2, 0], "period": 2, "phase": 0.5}}])"),
                        dir.path() + "/s.json");
  REQUIRE(s.instances.size() == 1);
  const Instance& i = s.instances[0];
  CHECK(i.motion.active());
  CHECK(s.animated());
  // At t = 0.5 the instance's time is 1 s: spun 90 degrees about y, so (1, 0, 0) -> (0, 0, -1);
  // translated to (5, 0, -1); the bounce is at its height, |sin(pi * 1 / 2)| * (0, 2, 0).
  check_vec("motion at t = 0.5", i.world_from_object_at(0.5).point({1, 0, 0}), {5, 2, -1}, 1e-9);
  // At t = -0.5 the instance's time is 0: no spin, no bounce.
  check_vec("motion at t = -0.5", i.world_from_object_at(-0.5).point({1, 0, 0}), {6, 0, 0}, 1e-9);
}

TEST_CASE("scene: a bare .obj is one identity instance with a framing camera and one light") {
  TempDir dir("clrt_test_scene");
  for (const char* name : {"mesh.obj", "MESH.OBJ"}) {
    std::string path = dir.write(name, kSquare + "f 1 2 4 3\n");
    SceneDesc s = load_scene(path);
    INFO("scene from " << path);
    CHECK(s.path == path);
    REQUIRE(s.meshes.size() == 1);
    CHECK(s.meshes[0].triangle_count() == 2);
    REQUIRE(s.instances.size() == 1);
    CHECK(s.instances[0].world_from_object.is_identity());
    CHECK(s.lights.size() == 1);
    check_vec("camera target", s.camera.target, {0.5, 0.5, 0}, 1e-6);
    CHECK(s.camera.eye.z > 0.5);
  }
}

TEST_CASE("scene: bad scene JSON is refused naming the file and the key") {
  TempDir dir("clrt_test_scene");
  dir.write("tri.obj", kTriangle);
  dir.write("bad.obj", kSquare + "f 1 2 9\n");
  std::filesystem::create_directories(dir.path() + "/a_directory.obj");
  std::string scene_path = dir.path() + "/scene.json";
  const std::string inst = R"("instances": [{"mesh": "tri"}])";
  struct Case {
    const char* what;
    std::string json;
    std::vector<std::string> expect;
  };
  const std::vector<Case> cases = {
      {"unknown top-level key", with_tri(inst + R"(, "bogus": 1)"), {"unknown key 'bogus'"}},
      {"unknown mesh key",
       R"({"meshes": [{"name": "tri", "file": "tri.obj", "colour": 1}], )" + inst + "}",
       {"meshes[0]", "'colour'"}},
      {"unknown instance key",
       with_tri(R"("instances": [{"mesh": "tri", "transalte": [1, 2, 3]}])"),
       {"instances[0]", "'transalte'"}},
      {"unknown camera key", with_tri(inst + R"(, "camera": {"fov": 40})"), {"camera", "'fov'"}},
      {"unknown light key",
       with_tri(inst + R"(, "lights": [{"position": [0, 1, 0], "color": [1, 1, 1]}])"),
       {"lights[0]", "'color'"}},
      {"unknown sky key", with_tri(inst + R"(, "sky": {"middle": [1, 1, 1]})"), {"sky", "'middle'"}},
      {"unknown motion key",
       with_tri(R"("instances": [{"mesh": "tri", "motion": {"speed": 1}}])"),
       {"instances[0].motion", "'speed'"}},
      {"meshes not an array", R"({"meshes": {}, "instances": []})", {"meshes", "must be an array"}},
      {"instance not an object", with_tri(R"("instances": ["tri"])"), {"instances[0]", "must be an object"}},
      {"translate a string",
       with_tri(R"("instances": [{"mesh": "tri", "translate": "1 2 3"}])"),
       {"instances[0].translate", "array of 3"}},
      {"translate of 2",
       with_tri(R"("instances": [{"mesh": "tri", "translate": [1, 2]}])"),
       {"instances[0].translate", "array of 3"}},
      {"translate with null",
       with_tri(R"("instances": [{"mesh": "tri", "translate": [1, null, 2]}])"),
       {"instances[0].translate", "numbers"}},
      {"scale a string",
       with_tri(R"("instances": [{"mesh": "tri", "scale": "big"}])"),
       {"instances[0].scale"}},
      {"rotate of 3",
       with_tri(R"("instances": [{"mesh": "tri", "rotate": [0, 1, 0]}])"),
       {"instances[0].rotate", "array of 4"}},
      {"rotate about 0",
       with_tri(R"("instances": [{"mesh": "tri", "rotate": [0, 0, 0, 30]}])"),
       {"instances[0].rotate", "axis"}},
      {"matrix of 15",
       with_tri(R"("instances": [{"mesh": "tri", "matrix": [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0]}])"),
       {"instances[0].matrix", "16"}},
      {"matrix and translate",
       with_tri(R"("instances": [{"mesh": "tri", "translate": [1, 0, 0],
          "matrix": [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1]}])"),
       {"instances[0]", "either"}},
      {"matrix last row",
       with_tri(R"("instances": [{"mesh": "tri", "matrix": [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,1,1]}])"),
       {"instances[0].matrix", "last row"}},
      {"singular matrix",
       with_tri(R"("instances": [{"mesh": "tri", "matrix": [1,0,0,0, 0,1,0,0, 1,1,0,0, 0,0,0,1]}])"),
       {"instances[0].matrix", "singular"}},
      {"zero scale",
       with_tri(R"("instances": [{"mesh": "tri", "scale": 0}])"),
       {"instances[0].scale", "singular"}},
      {"ill-conditioned scale",
       with_tri(R"("instances": [{"mesh": "tri", "scale": [1, 1e-9, 1]}])"),
       {"instances[0].scale", "condition number"}},
      {"translate too large for float",
       with_tri(R"("instances": [{"mesh": "tri", "translate": [1e300, 0, 0]}])"),
       {"instances[0].translate", "single precision"}},
      {"non-finite number",
       with_tri("\n"
                R"("instances": [{"mesh": "tri", "translate": [0, 1e400, 0]}])"),
       {"instances[0].translate", "1e400", "line 2, column", "finite"}},
      {"negative overflow", with_tri(inst + R"(, "fps": -1e999)"), {"fps", "-1e999", "finite"}},
      {"mirror a bool",
       with_tri(R"("instances": [{"mesh": "tri", "mirror": true}])"),
       {"instances[0].mirror", "number"}},
      {"mirror out of range",
       with_tri(R"("instances": [{"mesh": "tri", "mirror": 2}])"),
       {"instances[0].mirror", "0..1"}},
      {"color of 2", with_tri(R"("instances": [{"mesh": "tri", "color": [1, 1]}])"), {"instances[0].color"}},
      {"negative color",
       with_tri(R"("instances": [{"mesh": "tri", "color": [1, -0.1, 1]}])"),
       {"instances[0].color", "negative"}},
      {"spin about 0",
       with_tri(R"("instances": [{"mesh": "tri", "motion": {"spin": [0, 0, 0, 10]}}])"),
       {"instances[0].motion", "spin"}},
      {"zero period",
       with_tri(R"("instances": [{"mesh": "tri", "motion": {"period": 0}}])"),
       {"instances[0].motion", "period"}},
      {"fov_y a string", with_tri(inst + R"(, "camera": {"fov_y": "wide"})"), {"camera.fov_y", "number"}},
      {"fov_y 180", with_tri(inst + R"(, "camera": {"fov_y": 180})"), {"camera", "fov_y"}},
      {"eye at target",
       with_tri(inst + R"(, "camera": {"eye": [1, 1, 1], "target": [1, 1, 1]})"),
       {"camera", "eye"}},
      {"up along the view",
       with_tri(inst + R"(, "camera": {"eye": [0, 5, 0], "target": [0, 0, 0], "up": [0, 1, 0]})"),
       {"camera", "up"}},
      {"light type a number", with_tri(inst + R"(, "lights": [{"type": 3}])"), {"lights[0].type", "string"}},
      {"spot light",
       with_tri(inst + R"(, "lights": [{"type": "spot", "position": [0, 1, 0]}])"),
       {"lights[0]", "type"}},
      {"point light without position",
       with_tri(inst + R"(, "lights": [{"type": "point"}])"),
       {"lights[0]", "position"}},
      {"directional light towards 0",
       with_tri(inst + R"(, "lights": [{"type": "directional", "direction": [0, 0, 0]}])"),
       {"lights[0]", "direction"}},
      {"negative intensity",
       with_tri(inst + R"(, "lights": [{"position": [0, 1, 0], "intensity": [-1, 1, 1]}])"),
       {"lights[0].intensity", "negative"}},
      {"negative sky", with_tri(inst + R"(, "sky": {"top": [0, -1, 0]})"), {"sky.top", "negative"}},
      {"fps a string", with_tri(inst + R"(, "fps": "24")"), {"fps", "number"}},
      {"fps 0", with_tri(inst + R"(, "fps": 0)"), {"fps"}},
      {"mesh name a number",
       R"({"meshes": [{"name": 7, "file": "tri.obj"}], "instances": []})",
       {"meshes[0].name", "string"}},
      {"no meshes", R"({"instances": []})", {"'meshes'"}},
      {"no instances", R"({"meshes": []})", {"'instances'"}},
      {"mesh without file", R"({"meshes": [{"name": "tri"}], "instances": []})", {"meshes[0]", "'file'"}},
      {"mesh file empty",
       R"({"meshes": [{"name": "tri", "file": ""}], "instances": []})",
       {"meshes[0].file", "empty"}},
      {"mesh file missing",
       R"({"meshes": [{"name": "tri", "file": "missing.obj"}], "instances": []})",
       {"meshes[0].file", "missing.obj", "No such file"}},
      {"mesh file a directory",
       R"({"meshes": [{"name": "tri", "file": "a_directory.obj"}], "instances": []})",
       {"meshes[0].file", "a_directory.obj", "directory"}},
      {"mesh file a bad OBJ",
       R"({"meshes": [{"name": "tri", "file": "bad.obj"}], "instances": []})",
       {"meshes[0].file", "bad.obj:5", "vertex 9"}},
      {"unknown mesh name",
       with_tri(R"("instances": [{"mesh": "teapot"}])"),
       {"instances[0].mesh", "unknown mesh 'teapot'"}},
      {"instance without mesh",
       with_tri(R"("instances": [{"translate": [1, 2, 3]}])"),
       {"instances[0]", "'mesh'"}},
      {"duplicate mesh name",
       R"({"meshes": [{"name": "tri", "file": "tri.obj"}, {"name": "tri", "file": "tri.obj"}],
          "instances": []})",
       {"meshes[1]", "duplicate mesh name 'tri'"}},
      {"duplicate key",
       with_tri(R"("instances": [{"mesh": "tri"}, {"mesh": "tri", "scale": 1, "scale": 2}])"),
       {"instances[1].scale", "duplicate key"}},
      {"frames with %s",
       R"({"meshes": [{"name": "tri", "file": "tri.obj", "frames": "f%s.obj"}], "instances": []})",
       {"meshes[0].frames", "f%s.obj"}},
      {"frames with two conversions",
       R"({"meshes": [{"name": "tri", "file": "tri.obj", "frames": "f%d_%d.obj"}], "instances": []})",
       {"meshes[0].frames"}},
      {"frames without a conversion",
       R"({"meshes": [{"name": "tri", "file": "tri.obj", "frames": "f.obj"}], "instances": []})",
       {"meshes[0].frames"}},
      {"syntax error",
       with_tri("\n\n"
                R"("instances": [{"mesh": "tri",}])"),
       {"parse error", "line 3, column"}},
      {"empty text", "", {"parse error", "line 1, column 1"}},
      {"top level an array", "[]", {"top level", "object"}},
      {"UTF-16 text", "\xFF\xFE{\0}\0"s, {"UTF-16"}},
      {"NUL byte", "{\"meshes\": [], \0 \"instances\": []}"s, {"NUL"}},
      {"deep nesting",
       with_tri(inst + R"(, "sky": )" + std::string(200, '[') + std::string(200, ']')),
       {"sky", "nested deeper than 64"}},
      {"too many lights",
       [&] {
         std::string l = R"({"position": [0, 1, 0]})";
         for (size_t i = 0; i < kMaxLights; ++i) l += R"(, {"position": [0, 1, 0]})";
         return with_tri(inst + R"(, "lights": [)" + l + "]");
       }(),
       {"lights", "too many lights", std::to_string(kMaxLights)}},
  };
  for (const Case& c : cases)
    expect_error(
        std::string(c.what) + " (" + scene_path + ")", [&] { parse_scene(c.json, scene_path); },
        [&] {
          std::vector<std::string> parts = c.expect;
          parts.push_back(scene_path);
          return parts;
        }());
}

TEST_CASE("scene: absurd array sizes are refused while parsing, quickly") {
  // Ten million instances would take about 7 GB and over a minute to build; the parser stops
  // at the limit instead of filling memory first.
  std::string text = R"({"meshes": [], "instances": [)";
  text.reserve(text.size() + 20000002);
  for (int i = 0; i < 10000000; ++i) text += i ? ",0" : "0";
  text += "]}";
  auto start = std::chrono::steady_clock::now();
  expect_error("10^7 instances", [&] { parse_scene(text, "huge.json"); },
               {"huge.json", "instances", std::to_string(kMaxInstances)});
  double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  MESSAGE("refusing 10^7 instances took " << s << " s (reported, not asserted: speed is for benchmarks)");
}

TEST_CASE("scene: parsing is linear: 300,000 instance objects parse, and a 100,000-key object is checked") {
  // The callback parser of nlohmann 3.11.2 rescanned the parent array at every object end and
  // the duplicate-key check scanned the keys so far: both quadratic (400k instances took 35 s).
  // Only the results are checked here; the time is reported, not asserted.
  TempDir dir("clrt_test_scene");
  dir.write("tri.obj", kTriangle);
  std::string scene_path = dir.path() + "/scene.json";
  const size_t n = 300000;
  std::string text = R"({"meshes": [{"name": "tri", "file": "tri.obj"}], "instances": [)";
  text.reserve(text.size() + n * 16);
  for (size_t i = 0; i < n; ++i) text += i ? R"(,{"mesh":"tri"})" : R"({"mesh":"tri"})";
  text += "]}";
  auto start = std::chrono::steady_clock::now();
  SceneDesc s = parse_scene(text, scene_path);
  double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  MESSAGE("parsing 300,000 instances took " << secs << " s (reported, not asserted)");
  CHECK(s.instances.size() == n);
  CHECK(s.instances.back().mesh == 0);

  // One instance object with 100,000 distinct keys, then a repeat of one of them: refused at
  // the repeat, which the message names with its place.
  std::string keys = R"({"meshes": [{"name": "tri", "file": "tri.obj"}], "instances": [{"mesh": "tri")";
  for (int i = 0; i < 100000; ++i) keys += ",\"k" + std::to_string(i) + "\": 0";
  std::string dup = keys + R"(, "k31337": 1}]})";
  start = std::chrono::steady_clock::now();
  expect_error("100,000 keys and a duplicate", [&] { parse_scene(dup, scene_path); },
               {scene_path, "instances[0].k31337", "duplicate key"});
  secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  MESSAGE("refusing a duplicate after 100,000 keys took " << secs << " s (reported, not asserted)");
  // Without the repeat the same object gets past parsing, to the unknown-key check (so the
  // error above is the duplicate, not the size).
  expect_error("100,000 distinct keys", [&] { parse_scene(keys + "}]}", scene_path); },
               {scene_path, "instances[0]", "unknown key 'k0'"});
}

TEST_CASE("obj: bad files are refused with one line naming the file, the line and the problem") {
  // What tinyobjloader 2.0.0rc10 does with each on its own is noted; load_obj's validating pass
  // catches them before it.
  TempDir dir("clrt_test_scene");
  struct Case {
    const char* what;
    std::string text;
    std::vector<std::string> expect;
  };
  std::mt19937 rng(12345);
  std::string garbage(4096, '\0');
  for (char& c : garbage) c = char(rng() & 0xFF);
  std::string high_garbage(4096, '\0');  // no NUL or control bytes: nothing tinyobjloader knows
  for (char& c : high_garbage) c = char(0x80 | (rng() & 0x7F));
  std::string utf16 = "\xFF\xFE";
  for (char c : kTriangle) utf16 += std::string{c, '\0'};
  std::string utf16_no_bom = utf16.substr(2);
  std::string mega_face = kSquare + "f";
  while (mega_face.size() < (1u << 20)) mega_face += " 1 2 3 4";
  const std::vector<Case> cases = {
      // tinyobjloader: drops the 2-corner face with a warning only.
      {"truncated face", kTriangle + "f 2 4", {":6", "2 corners"}},
      // tinyobjloader: reads "v 0 1" as (0, 1, 0).
      {"truncated vertex", "v 0 0 0\nv 1 0 0\nv 0 1", {":3", "vertex 3", "2 coordinates"}},
      {"truncated keyword", kTriangle + "f", {":6", "'f' line without values"}},
      // tinyobjloader: ignores every line it does not know and returns an empty mesh.
      {"binary garbage", garbage, {"binary"}},
      {"binary garbage without control bytes", high_garbage, {"no faces"}},
      // tinyobjloader: sees no keywords and returns an empty mesh.
      {"UTF-16 with byte-order mark", utf16, {"UTF-16"}},
      {"UTF-16 without byte-order mark", utf16_no_bom, {":1", "NUL byte"}},
      // tinyobjloader: ear-clips a 2^18-gon for many minutes.
      {"megabyte face line", mega_face, {":5", "more than 4096 corners"}},
      // tinyobjloader: keeps index 8 with a warning only.
      {"triangle index past the end", kSquare + "f 1 2 9\n", {":5", "vertex 9", "only 4 vertices"}},
      // tinyobjloader: drops the whole quad with a warning only.
      {"quad index past the end", kSquare + "f 1 2 3 9\n", {":5", "vertex 9"}},
      // tinyobjloader: ear-clips with the missing corner at (0, 0).
      {"pentagon index past the end", kSquare + "f 1 2 9 3 4\n", {":5", "vertex 9"}},
      // tinyobjloader: returns vertex index -3 for a triangle, drops a quad.
      {"relative index before the first vertex",
       kSquare + "f -1 -2 -7\n",
       {":5", "vertex -7", "before the first"}},
      {"relative quad index before the first vertex", kSquare + "f -1 -2 -3 -5\n", {":5", "vertex -5"}},
      // tinyobjloader: refuses it ("zero value for face index").
      {"index 0", kSquare + "f 0 1 2\n", {":5", "vertex 0"}},
      // tinyobjloader: atoi wraps 2^32 + 1 to 1, a valid index.
      {"index 2^32 + 1", kSquare + "f 1 2 4294967297\n", {":5", "4294967297"}},
      // tinyobjloader: atoi truncates to 99999999999 mod 2^32.
      {"index 99999999999", kSquare + "f 1 2 99999999999\n", {":5", "99999999999"}},
      // tinyobjloader: atoi reads 1.
      {"fractional index", kSquare + "f 1.5 2 3\n", {":5", "bad vertex index '1.5'"}},
      {"four-part corner", "vt 0 0\nvn 0 0 1\n" + kSquare + "f 1/1/1/1 2/1/1 3/1/1\n", {":7", "1/1/1/1"}},
      // tinyobjloader: accepts forward references for triangles but drops quads whose later
      // vertices come after a group change; refused for a predictable meaning.
      {"forward reference", "v 0 0 0\nv 1 0 0\nf 1 2 3\nv 0 1 0\n", {":3", "vertex 3", "only 2 vertices"}},
      // tinyobjloader: keeps the index; the loader used to drop all normals silently.
      {"normal index past the end", kSquare + "vn 0 0 1\nf 1//1 2//1 3//2\n", {":6", "normal 2"}},
      {"texture coordinate index past the end",
       kSquare + "vt 0 0\nf 1/1 2/1 3/3\n",
       {":6", "texture coordinate 3"}},
      {"normal index without normals", kSquare + "f 1//1 2//1 3//1\n", {":5", "no normals"}},
      // Points and lines: an error rather than an empty mesh, which would render nothing.
      // tinyobjloader: returns the points and lines, no triangles.
      {"points only", kSquare + "p 1 2 3 4\n", {"no faces", "4 vertices", "1 point/line element"}},
      {"lines only", kSquare + "l 1 2\nl 3 4\n", {"no faces", "2 point/line elements"}},
      {"vertices only", kSquare, {"no faces", "4 vertices"}},
      {"empty file", "", {"is empty"}},
      // tinyobjloader: reads nan and inf as 0.
      {"NaN vertex",
       "v 0 0 0\nv 1 nan 0\nv 0 1 0\nf 1 2 3\n",
       {":2", "vertex 2", "mesh 'bad'", "not finite", "nan"}},
      {"inf vertex",
       "v 0 0 0\nv 1 0 0\nv 0 -inf 0\nf 1 2 3\n",
       {":3", "vertex 3", "mesh 'bad'", "not finite"}},
      // tinyobjloader: reads 1e39 as float infinity.
      {"vertex past float",
       "v 0 0 0\nv 1e39 0 0\nv 0 1 0\nf 1 2 3\n",
       {":2", "mesh 'bad'", "single precision"}},
      // tinyobjloader: reads words and hex as 0.
      {"word as coordinate",
       "v 0 0 0\nv one 0 0\nv 0 1 0\nf 1 2 3\n",
       {":2", "'one' is not a decimal number"}},
      {"hex coordinate", "v 0 0 0\nv 0x1 0 0\nv 0 1 0\nf 1 2 3\n", {":2", "'0x1'"}},
      {"control byte", kSquare + "f 1 2 3\x01\n", {":5", "control byte 0x01"}},
  };
  for (const Case& c : cases) {
    std::string path = dir.write("bad.obj", c.text);
    std::vector<std::string> parts = c.expect;
    for (std::string& p : parts)
      if (p[0] == ':') p = path + p;
    parts.push_back(path);
    auto start = std::chrono::steady_clock::now();
    expect_error(
        std::string(c.what) + " (" + path + ")", [&] { load_obj(path, "bad"); }, parts);
    double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    CHECK_MESSAGE(s < 1, std::string(c.what) << ": took " << s << " s");
  }
}

TEST_CASE("obj: missing files, directories and textures are refused naming the file") {
  TempDir dir("clrt_test_scene");
  std::string missing = dir.path() + "/missing.obj";
  expect_error("missing OBJ", [&] { load_obj(missing, "m"); }, {missing, "No such file"});
  std::filesystem::create_directories(dir.path() + "/d.obj");
  expect_error("directory as OBJ", [&] { load_obj(dir.path() + "/d.obj", "m"); },
               {dir.path() + "/d.obj", "directory"});
  expect_error("device as OBJ", [&] { load_obj("/dev/zero", "m"); }, {"/dev/zero", "not a regular file"});
  // A texture that cannot be read is an error (the mesh keeps its resolved path for use); a
  // missing MTL file is not, see the next test.
  dir.write("t.mtl", "newmtl m\nmap_Kd gone.png\n");
  std::string obj = dir.write("t.obj", "mtllib t.mtl\n" + kSquare + "usemtl m\nf 1 2 3\n");
  expect_error("missing texture", [&] { load_obj(obj, "m"); },
               {obj, "material 'm'", "gone.png", "No such file"});
}

TEST_CASE("obj: legal oddities are accepted and read right") {
  TempDir dir("clrt_test_scene");
  auto load = [&](const std::string& text) { return load_obj(dir.write("ok.obj", text), "ok"); };
  {
    // Negative indices count back from the last vertex defined so far.
    Mesh m = load(kSquare + "f -4 -3 -2\nv 2 0 0\nv 2 1 0\nf -3 -2 -1\n");
    CHECK(m.indices == std::vector<uint32_t>{0, 1, 2, 3, 4, 5});
  }
  {
    // A UTF-8 byte-order mark is skipped; tinyobjloader alone loses the first vertex to it.
    Mesh m = load("\xEF\xBB\xBFv 5 6 7\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    REQUIRE(m.positions.size() == 3);
    CHECK(m.positions[0].x == 5);
  }
  {
    Mesh m = load("v 0 0 0\r\nv 1 0 0\r\nv 0 1 0\r\nf 1 2 3\r\n");
    CHECK_MESSAGE(m.triangle_count() == 1, "CRLF line ends");
    m = load("v 0 0 0\rv 1 0 0\rv 0 1 0\rf 1 2 3\r");
    CHECK_MESSAGE(m.triangle_count() == 1, "CR line ends");
    m = load("v\t0 0 0\nv 1\t0 0\nv 0 1 0\nf\t1\t2 3\n");
    CHECK_MESSAGE(m.triangle_count() == 1, "tabs between fields");
  }
  {
    // A missing mtllib file is accepted: clrt takes nothing from materials but the texture.
    Mesh m = load("mtllib gone.mtl\n" + kSquare + "usemtl m\nf 1 2 3 4\n");
    CHECK(m.triangle_count() == 2);
    CHECK(m.diffuse_texture.empty());
  }
  {
    dir.write("tex.png", "not really a PNG, but readable");
    dir.write("m.mtl", "newmtl m\nmap_Kd tex.png\n");
    Mesh m = load("mtllib m.mtl\n" + kSquare + "usemtl m\nf 1 2 3\n");
    CHECK(m.diffuse_texture == dir.path() + "/tex.png");
  }
  {
    // A megabyte comment is harmless; so are extra values after a vertex's three coordinates.
    Mesh m = load("#" + std::string(1 << 20, 'x') + "\nv 0 0 0 1\nv 1 0 0 0.5 0.5 0.5\nv 0 1 0\nf 1 2 3\n");
    CHECK(m.triangle_count() == 1);
  }
  {
    Mesh m = load(kSquare + "vt 0 0\nvt 1 0\nvt 0 1\nvn 0 0 1\nf 1/1/1 2/2/1 3/3/1\nf 2/2/1 4/1/1 3/3/1\n");
    CHECK(m.triangle_count() == 2);
    CHECK(m.corner_normals.size() == 6);
    CHECK(m.corner_uvs.size() == 12);
    m = load(kSquare + "vn 0 0 1\nf 1//1 2//1 3//1\nf 2 4 3\n");
    CHECK_MESSAGE(m.corner_normals.empty(), "normals on only some corners are dropped");
  }
  {
    Mesh m = load(kSquare + "v 0.5 1.5 0\nf 1 2 4 5 3\n");
    CHECK_MESSAGE(m.triangle_count() == 3, "a pentagon is three triangles");
  }
}

TEST_CASE("obj: the real meshes pass the validating pass unchanged") {
  Mesh ground = load_obj(std::string(CLRT_ASSET_DIR) + "/ground.obj", "ground");
  CHECK(ground.triangle_count() == 2);
  Mesh dragon = load_obj(test::cached_mesh("dragon_11k.obj"), "dragon");
  CHECK(dragon.triangle_count() == 11102);
  CHECK(dragon.positions.size() == 5203);
  CHECK(!dragon.corner_normals.empty());
}

TEST_CASE("read_file: size caps and the pipe rule, checked without opening a FIFO") {
  TempDir dir("clrt_test_scene");
  std::string small = dir.write("ten.txt", "0123456789");
  CHECK(read_file(small, 10) == "0123456789");
  expect_error("over the cap", [&] { read_file(small, 9, Pipes::accepted, "an MTL file"); },
               {small, "limit for an MTL file", "10 bytes"});
  // Refused by stat before any open: with Pipes::refused nothing blocks on a FIFO nobody writes.
  std::string fifo = dir.path() + "/fifo";
  REQUIRE(mkfifo(fifo.c_str(), 0600) == 0);
  expect_error("FIFO refused", [&] { read_file(fifo, SIZE_MAX, Pipes::refused); }, {fifo, "FIFO"});
  expect_error("FIFO refused", [&] { check_readable(fifo, Pipes::refused); }, {fifo, "FIFO"});
  CHECK_NOTHROW(check_readable(fifo, Pipes::accepted));
  expect_error("directory", [&] { read_file(dir.path()); }, {dir.path(), "is a directory, not a regular file"});
  expect_error("device", [&] { read_file("/dev/zero", 1 << 20); }, {"/dev/zero", "is a character device"});
  // A pipe that is accepted is read to its end, and its length is capped as it streams.
  // (The writer gives up after 10 s, so a failing read_file leaves no process behind.)
  FILE* p = popen(("timeout 10 sh -c 'printf 0123456789 > \"$0\"' " + clrt::test::quote(fifo) + " &").c_str(), "r");
  REQUIRE(p != nullptr);
  expect_error("pipe over the cap", [&] { read_file(fifo, 4); }, {fifo, "limit"});
  pclose(p);
}
